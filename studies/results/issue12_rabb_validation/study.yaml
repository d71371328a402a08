# The shipped studies/rabb_validation.yaml at the tolerance its two searches were run to (5 m/s,
# no residual points): 2 and 4 S706 plies, 101.6 mm circular clamp, the .22 FSP, standard fidelity.
# Its store holds the markers of the two `taichifab limit` searches (issue15_full/rabb_2ply_standard
# and issue12_4ply/rabb_4ply_standard: the same run keys), so the study reads every run and fires
# none:
#   taichifab study studies/results/issue12_rabb_validation/study.yaml \
#       --out studies/results/issue12_rabb_validation --workers 1 --threads 2
name: rabb_validation
description: "Rabb validation: V_bl of 2 and 4 S706 plies against the .22 FSP (prediction), to 5 m/s"
axes:
  configs: [rabb_2ply.yaml, rabb_4ply.yaml]
compute: {kind: limit, tol_m_s: 5, residual_points: 0}
labels: ["2 plies", "4 plies"]
