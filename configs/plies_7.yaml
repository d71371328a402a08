# Ply-count study: 7 plies, 52 mm square clamped on four edges, .22 FSP at the centre, about
# ten velocities for V0 / V100 / V50. A prediction.
name: plies_7
description: "ply-count study: 7 S706 plies, four edges clamped, .22 FSP at the centre (prediction)"
fidelity: standard
fidelities:
  quick: {target.size_mm: 16, target.multiscale.cross_width_mm: 9, target.meso.elements_across: 2, target.meso.elements_per_span: 3, target.element_size_mm: 0.6, projectile.velocities_m_s: [500], solver.end_time_us: 20}
  standard: {target.meso.elements_across: 2, target.meso.elements_per_span: 3, target.element_size_mm: 0.5}
  reference: {target.meso.elements_across: 6, target.meso.elements_per_span: 7, target.element_size_mm: 0.3}
target:
  model: multiscale
  plies: 7
  size_mm: 52
  fabric: {$ref: fabric/kevlar_s706}
  clamp: {kind: four_edges}
  meso: {elements_across: 2, elements_per_span: 3, failure: fibre_stress_gauge, strength_scale: 1.10}  # calibrated on yu_single_ply (limit search with the defaults of 2026-12-25; README, "Calibration"); 2 x 3 to 6 x 7: docs/failure.md
projectile:
  $ref: projectile/fsp_22
  velocity_m_s: 300
  velocities_m_s: [150, 200, 250, 300, 350, 400, 450, 500, 550, 600]
contact: {friction: 0.2}
solver: {end_time_us: 250, precision: f32}
output: {profile_times_us: [5, 10, 20, 40, 80]}  # the last ply's warp and weft cross-sections
checks:
  - {name: "energy balance closes", quantity: energy_balance_error, op: "<", value: 0.05}
