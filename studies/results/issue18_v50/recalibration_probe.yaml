# The re-calibration's first step (issue 18): how far the single ply's limit under Weibull yarn
# strength moves with the mean-strength factor. Four strength seeds at 100 m/s (above the limit)
# at strength_scale 1.20, read beside the same seeds at 1.05 (residual_spread_standard.yaml):
# each residual gives a Recht-Ipson limit estimate, and the move between the two factors places
# the V50 campaign that fixes the factor.
name: recalibration_probe
description: "yu_single_ply at 100 m/s, standard fidelity, Weibull m = 12, strength_scale 1.20, four seeds"
base: yu_single_ply.yaml
set:
  - "target.meso.strength_statistics={distribution: weibull, modulus: 12}"
  - "target.meso.strength_scale=1.20"
axes:
  target.meso.strength_statistics.seed: [1, 2, 3, 4]
compute: {kind: velocities, velocities_m_s: [100]}
