# Issue 18's re-calibration: the single ply's V50 with Weibull yarn strength (m = 12 over one
# pitch) at strength_scale 1.20, the factor the probe placed it at (recalibration_probe.yaml: the
# Recht-Ipson limit estimate of seeds 1 and 2 at 100 m/s moves 7.4 and 8.3 m/s from 1.05 to 1.20,
# and 1.05 gave V50 75.1 m/s), 5 velocities x 3 seeds about the experiment's 83 m/s.
name: v50_single_ply_standard_1.20
description: "V50 of the Yu et al. single ply at standard fidelity, Weibull m = 12 over one pitch, strength_scale 1.20, 5 x 3 shots"
base: yu_single_ply.yaml
set:
  - "target.meso.strength_statistics={distribution: weibull, modulus: 12}"
  - "target.meso.strength_scale=1.20"
compute: {kind: v50, velocities: 5, replicates: 3, bracket_m_s: [79, 88]}
