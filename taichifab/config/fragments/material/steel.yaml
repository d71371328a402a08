# Elastic steel for projectiles; density adjusted so the projectile has exactly its target mass.
E_GPa: 210
nu: 0.3
density_kg_m3: null
