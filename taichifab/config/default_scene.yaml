# The embedded default scene: one ply of Kevlar S706 (macro membrane) clamped on a 50.8 mm
# circular aperture, struck at the centre by the 5.56 mm, 0.692 g steel sphere at a velocity
# that perforates. Small enough to finish in about a minute on a 2-core laptop.
name: default_single_ply_macro
description: single S706 ply, macro membrane, 50.8 mm circular clamp, rigid 5.56 mm sphere
target:
  model: macro
  plies: 1
  size_mm: 177.8
  element_size_mm: 0.4
  fabric: {$ref: fabric/kevlar_s706}
  membrane_material: matched
  clamp: {kind: circular, diameter_mm: 50.8}
projectile:
  $ref: projectile/sphere_5_56mm
  velocity_m_s: 300
  rigid: true
contact:
  friction: 0.2
solver:
  end_time_us: 150
  precision: f32
