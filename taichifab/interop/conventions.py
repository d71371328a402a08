"""What the exported decks and the importer agree on (numpy-free constants).

Units of a deck: mm, ms, kg, kN, GPa (density kg/mm^3, velocity mm/ms = m/s, energy J).
"""

MM = 1e3         # deck length units (mm) per m
MS = 1e3         # deck time units (ms) per s
KG_MM3 = 1e-9    # kg/mm^3 per kg/m^3
GPA = 1e-9       # GPa per Pa

# LS-DYNA reads a nodal thickness of 0 as "the section's thickness": a yarn's edge nodes (an
# elliptical or lenticular section ends at zero thickness) are written at this fraction of the
# element's thickest node instead (its mass grows by less than 0.1 %), and read back as 0
THICKNESS_FLOOR = 1e-3
