# Projectile-shape study: 10 plies, 52 mm square clamped on four edges, spherical nose at .22 calibre,
# 1.1 g (density set from the geometry), 150-550 m/s. A prediction.
name: tenply_spherical_22
description: "projectile study: 10 S706 plies, four edges clamped, spherical .22 1.1 g (prediction)"
fidelity: standard
fidelities:
  quick: {target.size_mm: 18, target.multiscale.cross_width_mm: 12, target.meso.elements_across: 2, target.meso.elements_per_span: 3, target.element_size_mm: 0.6, projectile.velocities_m_s: [550], solver.end_time_us: 20}
  standard: {target.meso.elements_across: 2, target.meso.elements_per_span: 3, target.element_size_mm: 0.5}
  reference: {target.meso.elements_across: 6, target.meso.elements_per_span: 7, target.element_size_mm: 0.3}
target:
  model: multiscale
  plies: 10
  size_mm: 52
  fabric: {$ref: fabric/kevlar_s706}
  clamp: {kind: four_edges}
  meso: {elements_across: 2, elements_per_span: 3, failure: fibre_stress_gauge, strength_scale: 1.10}  # calibrated on yu_single_ply (limit search with the defaults of 2026-12-25; README, "Calibration"); 2 x 3 to 6 x 7: docs/failure.md
projectile:
  shape: spherical
  caliber: ".22"
  mass_g: 1.1
  rigid: false
  velocity_m_s: 300
  material: {$ref: material/steel}
  velocities_m_s: [150, 200, 250, 300, 350, 400, 450, 500, 550]
contact: {friction: 0.2}
solver: {end_time_us: 250, precision: f32}
checks:
  - {name: "energy balance closes", quantity: energy_balance_error, op: "<", value: 0.05}
