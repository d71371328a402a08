"""The feature record of a built scene (numpy/Python only): which physics it needs, fixed
before any kernel compiles (see taichifab.features.Features)."""

from __future__ import annotations

from ..elements.kinds import element_kinds
from ..features import Features
from .materials import target_has_yarns
from .projectile import PlacedProjectile


def scene_features(scene, materials: list, projectile: PlacedProjectile) -> Features:
    """The features of ``scene`` (config.schema.Scene) with its target ``materials`` and placed
    ``projectile``: erosion when a material has a strength; self-contact for yarns, several plies
    or a meshed projectile; bending hinges for yarn-level targets with target.meso.bending_scale > 0."""
    tgt, solver = scene.target, scene.solver
    yarns = target_has_yarns(tgt)
    bending = yarns and tgt.meso.bending_scale > 0.0
    return Features(
        has_erosion=any(mat.strength is not None for mat in materials),
        has_contact=True,
        has_self_contact=yarns or tgt.plies > 1 or projectile.meshed,
        has_friction=scene.contact.friction > 0.0,
        has_prescribed=False,
        has_bending=bending,
        projectile_kind=projectile.kind,
        analytic_shape=None if projectile.meshed else projectile.body.kind,
        element_kinds=element_kinds(True, bending, projectile.kind),
        force_assembly=solver.force_assembly,
        fixed_time_step=solver.time_step_us is not None,
        precision=solver.precision,
        quad_formulation=tgt.meso.formulation if yarns else "one_point",
        deterministic=solver.deterministic,
        removes_free_debris=solver.free_debris == "remove" and any(mat.strength is not None for mat in materials),
    )
