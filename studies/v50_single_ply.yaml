# V50 of the single-ply calibration scene (yu_single_ply) with Weibull yarn strengths: shots of
# their own strength seed, placed where the perforation probability is least known, fitted by
# probit (and logit) with the 95 % profile-likelihood interval of V50 (docs/v50.md).
#   taichifab study studies/v50_single_ply.yaml --workers 2 [--set fidelity=quick]
name: v50_single_ply
description: "V50 of the Yu et al. single ply (5.56 mm sphere), Weibull yarn strength m = 12 over one yarn pitch"
base: yu_single_ply.yaml
# strength_scale 1.20: the stochastic model's calibration (its V50 83.6 m/s [81.5, 86.2] at standard
# fidelity; docs/strength_statistics.md, "The calibration with the statistics on"), made with the
# contact's defaults before the recalibration of 2026-12-25, which are kept here with it (the
# pairs' step bound moves the single ply's limit by about 3 m/s: docs/failure.md); the scene's
# 1.10 is the deterministic model's, with today's defaults.
set:
  - "target.meso.strength_statistics={distribution: weibull, modulus: 12}"
  - "target.meso.strength_scale=1.20"
  - "contact.step_bound=projectile"
  - "solver.free_debris=keep"
compute: {kind: v50, velocities: 6, replicates: 4, bracket_m_s: [78, 90]}
