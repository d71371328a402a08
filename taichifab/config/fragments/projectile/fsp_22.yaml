# The .22 calibre fragment-simulating projectile (17 grain, 1.1 g): chisel nose, elastic steel.
shape: fsp
caliber: ".22"
mass_g: 1.1
rigid: false
material: {$ref: material/steel}
