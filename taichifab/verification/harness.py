"""Harness helpers that several verification families share: the default fabric, its yarn
section, and small models without a projectile (prescribed-velocity nodes) or of a projectile alone.
"""

from __future__ import annotations

import numpy as np


def _default_fabric():
    from ..config import load_config

    return load_config().scene.target.fabric


def _yarn_spec(elements_across: int = 2):
    from ..homogenise import weave_spec

    return weave_spec(_default_fabric(), elements_across=elements_across)


def default_penalty_scale() -> float:
    """contact.penalty_scale's default in the schema (the harnesses run the solver's default), -."""
    from ..config.schema import Contact

    return float(Contact.model_fields["penalty_scale"].default)


def _prescribed_model(mesh, material, arch: str, precision: str, self_contact: bool = False,
                      friction: float = 0.0, bending: bool = False):
    """Model, state and integrator of a mesh with prescribed-velocity nodes, no projectile."""
    from .. import backend
    from ..features import Features

    backend.init(arch, precision)
    from ..integrator import Integrator
    from ..model import build_model
    from ..state import State

    features = Features.of(has_self_contact=self_contact, has_friction=friction > 0.0, has_prescribed=True,
                           has_bending=bending, precision=precision)
    model = build_model(mesh, [material], features, hourglass_coefficient=0.05)
    state = State(model)
    surface = None
    if self_contact:
        from ..contact.identity import contact_identity
        from ..contact.surface import SurfaceContact

        surface = SurfaceContact(model, contact_identity(mesh), None, default_penalty_scale(), friction)
    return model, state, Integrator(model, state, surface)


def solid_model(solid, arch: str = "cpu", precision: str = "f64", wall=None, penalty_scale: float | None = None,
                time_step_safety: float = 0.9, fixed_time_step: float | None = None,
                penetration_limit: float | None = None, step_bound: str = "projectile"):
    """(model, state, integrator) of a projectile alone, or against ``wall`` (a FabricMesh);
    ``penalty_scale`` None: the solver's default; ``penetration_limit`` and ``step_bound`` the
    contact's bound on the step (contact.penetration_limit, contact.step_bound; None: no bound)."""
    if penalty_scale is None:
        penalty_scale = default_penalty_scale()
    from .. import backend
    from ..features import Features
    from ..geometry.mesh import FabricMesh
    from ..homogenise import MembraneProps

    backend.init(arch, precision)
    from ..integrator import Integrator
    from ..model import ContactParams, build_model
    from ..state import State

    mesh = wall if wall is not None else FabricMesh(
        node_position=np.zeros((0, 3)), node_ply=np.zeros(0, np.int32), node_boundary=np.zeros(0, np.int8),
        quad_conn=np.zeros((0, 4), np.int32), quad_ply=np.zeros(0, np.int32), quad_axis=np.zeros((0, 2)))
    material = MembraneProps(density=7850.0, thickness=0.2e-3, E11=210e9, E22=210e9, G12=80e9, nu12=0.3,
                             strength=None, label="wall")
    kind = "mesh_rigid" if solid.rigid else "mesh_elastic"
    features = Features.of(has_contact=wall is not None, has_self_contact=wall is not None, projectile_kind=kind,
                           fixed_time_step=fixed_time_step is not None, precision=precision)
    model = build_model(mesh, [material], features, hourglass_coefficient=0.05, solid=solid,
                        contact=ContactParams(0.0, penalty_scale, penetration_limit, step_bound),
                        time_step_safety=time_step_safety,
                        fixed_time_step=fixed_time_step)
    state = State(model)
    surface = None
    if wall is not None:
        from ..contact.identity import contact_identity
        from ..contact.surface import SurfaceContact

        from ..timestep import pair_step_fraction

        pairs = pair_step_fraction(penalty_scale, penetration_limit) if model.step_growth_limit > 0.0 else 0.0
        surface = SurfaceContact(model, contact_identity(mesh, model.solid_faces, model.node_count), None,
                                 penalty_scale, 0.0, pair_step_fraction=pairs)
    return model, state, Integrator(model, state, surface)
