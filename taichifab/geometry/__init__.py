"""Geometry generation in numpy only: meshes, clamps, ply stacks, projectile shapes.

Nothing here imports Taichi, so every function is testable on its own.
"""

from .mesh import BoundaryKind, FabricMesh  # noqa: F401
