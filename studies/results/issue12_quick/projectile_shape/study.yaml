# The shipped studies/projectile_shape.yaml with tol_m_s 50 and no residual points: what the slow test
# test_a_shipped_study_runs_end_to_end_at_quick_fidelity runs, with its store kept here.
#   taichifab study studies/results/issue12_quick/projectile_shape/study.yaml --set fidelity=quick \
#       --out studies/results/issue12_quick/projectile_shape --workers 1 --threads 1
name: projectile_shape
description: ten plies against six 1.1 g projectiles (RCC, conical, spherical x .22,
  .30), each at its own V_bl
base: tenply_rcc_22.yaml
axes:
  projectile:
  - shape: rcc
    aim: offset
  - shape: conical
    aim: yarn_gap
  - shape: spherical
    aim: offset
  projectile.caliber:
  - '.22'
  - '.30'
compute:
  kind: at_limit
  tol_m_s: 50
  residual_points: 0
  images: true
labels:
- RCC .22
- RCC .30
- conical .22
- conical .30
- spherical .22
- spherical .30
