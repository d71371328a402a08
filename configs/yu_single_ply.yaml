# The single-ply calibration experiment (Yu et al.; docs/verification.md, section 4), multiscale ply.
# 14 velocities spread over the experiment's 38-447 m/s. The experiment: stopped below about
# 83 m/s, absorbed energy peaking between 83 and 147 m/s, perforated above about 147 m/s.
name: yu_single_ply
description: "Yu et al. single ply: S706, 50.8 mm circular clamp, 5.56 mm 0.692 g sphere (multiscale)"
fidelity: standard
fidelities:
  quick: {target.size_mm: 24, target.clamp.diameter_mm: 22, target.multiscale.cross_width_mm: 9, target.meso.elements_across: 2, target.meso.elements_per_span: 3, target.element_size_mm: 0.5, projectile.velocities_m_s: [200], solver.end_time_us: 70}
  standard: {target.meso.elements_across: 2, target.meso.elements_per_span: 3, target.element_size_mm: 0.5}
  reference: {target.meso.elements_across: 6, target.meso.elements_per_span: 7, target.element_size_mm: 0.3, solver.precision: f32}
target:
  model: multiscale
  plies: 1
  size_mm: 177.8
  fabric: {$ref: fabric/kevlar_s706}
  clamp: {kind: circular, diameter_mm: 50.8}
  meso: {elements_across: 2, elements_per_span: 3, failure: fibre_stress_gauge, strength_scale: 1.10}  # calibrated on yu_single_ply (limit search with the defaults of 2026-12-25; README, "Calibration"); 2 x 3 to 6 x 7: docs/failure.md
projectile:
  $ref: projectile/sphere_5_56mm
  velocity_m_s: 100
  rigid: true
  velocities_m_s: [38, 60, 83, 100, 115, 130, 147, 170, 200, 245, 290, 340, 395, 447]
contact: {friction: 0.2}
solver: {end_time_us: 200, precision: f32}
output: {profile_times_us: [10, 25, 50, 100]}  # warp and weft cross-sections
checks:
  - {name: "stopped below the ballistic limit (experiment: no perforation below about 83 m/s)", quantity: perforated, op: "==", value: false, velocity_m_s: 60}
  # the calibration point itself is a knife edge (stopped by a few m/s): checked with a margin, reported in the README
  - {name: "at the ballistic limit at 83 m/s (the calibration point of target.meso.strength_scale: within 10 m/s of stopping)", quantity: residual_velocity_m_s, op: "<", value: 10, velocity_m_s: 83}
  - {name: "perforated above about 147 m/s (experiment)", quantity: perforated, op: "==", value: true, velocity_m_s: 200}
  - {name: "energy balance closes", quantity: energy_balance_error, op: "<", value: 0.05}
