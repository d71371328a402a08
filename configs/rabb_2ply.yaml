# Multi-ply validation after Rabb: 2 plies, .22 FSP, 190-430 m/s. A prediction: nothing here is
# tuned to it (calibrate on the single ply, then predict).
name: rabb_2ply
description: "Rabb: 2 S706 plies, 101.6 mm circular clamp, .22 FSP 1.1 g (prediction)"
fidelity: standard
fidelities:
  quick: {target.size_mm: 16, target.clamp.diameter_mm: 14, target.multiscale.cross_width_mm: 9, target.meso.elements_across: 2, target.meso.elements_per_span: 3, target.element_size_mm: 0.6, projectile.velocities_m_s: [400], solver.end_time_us: 20}
  standard: {target.meso.elements_across: 2, target.meso.elements_per_span: 3, target.element_size_mm: 0.5}
  reference: {target.meso.elements_across: 6, target.meso.elements_per_span: 7, target.element_size_mm: 0.3}
target:
  model: multiscale
  plies: 2
  size_mm: 105
  fabric: {$ref: fabric/kevlar_s706}
  clamp: {kind: circular, diameter_mm: 101.6}
  meso: {elements_across: 2, elements_per_span: 3, failure: fibre_stress_gauge, strength_scale: 1.10}  # calibrated on yu_single_ply (limit search with the defaults of 2026-12-25; README, "Calibration"); 2 x 3 to 6 x 7: docs/failure.md
projectile:
  $ref: projectile/fsp_22
  velocity_m_s: 300
  velocities_m_s: [190, 230, 270, 310, 350, 390, 430]
contact: {friction: 0.2}
solver: {end_time_us: 250, precision: f32}
checks:
  - {name: "energy balance closes", quantity: energy_balance_error, op: "<", value: 0.05}
