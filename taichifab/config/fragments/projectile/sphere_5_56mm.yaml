# The 5.56 mm, 0.692 g stainless-steel sphere of the single-ply experiment (Yu et al.).
shape: sphere
diameter_mm: 5.56
mass_g: 0.692
material: {$ref: material/steel}
