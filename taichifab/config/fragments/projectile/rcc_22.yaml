# Right circular cylinder, .22 calibre, 1.1 g, length = diameter, small edge fillet.
shape: rcc
caliber: ".22"
mass_g: 1.1
edge_fillet_mm: 0.2
material: {$ref: material/steel}
