# The shipped studies/ply_count.yaml with tol_m_s 50 and no residual points: what the slow test
# test_a_shipped_study_runs_end_to_end_at_quick_fidelity runs, with its store kept here.
#   taichifab study studies/results/issue12_quick/ply_count/study.yaml --set fidelity=quick \
#       --out studies/results/issue12_quick/ply_count --workers 1 --threads 1
name: ply_count
description: V0 / V100 / V50 against ply count (3, 5, 7, 10 plies), .22 FSP, four
  edges clamped
axes:
  configs:
  - plies_3.yaml
  - plies_5.yaml
  - plies_7.yaml
  - plies_10.yaml
compute:
  kind: limit
  tol_m_s: 50
  residual_points: 0
labels:
- 3 plies
- 5 plies
- 7 plies
- 10 plies
