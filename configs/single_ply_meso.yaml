# One S706 ply resolved yarn by yarn (meso), 50.8 mm circular clamp, the 5.56 mm sphere.
# Coarse fidelity (2 elements across a yarn, 3 per yarn pitch: about 60 k elements, a minute or
# two on a 2-core CPU). The reference fidelity is 6 across and 7 per pitch (about 0.4 M
# elements): set target.meso.elements_across=6 and target.meso.elements_per_span=7 on a GPU.
name: single_ply_meso
description: single S706 ply, yarn-level, 50.8 mm circular clamp, rigid 5.56 mm sphere
target:
  model: meso
  plies: 1
  size_mm: 177.8
  fabric: {$ref: fabric/kevlar_s706}
  clamp: {kind: circular, diameter_mm: 50.8}
  meso:
    elements_across: 2
    elements_per_span: 3
    formulation: one_point  # the cheaper element, for a quick demonstration (the default is full)
projectile:
  $ref: projectile/sphere_5_56mm
  velocity_m_s: 250
contact: {friction: 0.2}
solver: {end_time_us: 150, precision: f32}
