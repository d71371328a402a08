"""A built scene -> the Taichi model, state and contact of a run: the only module of the
builder that touches Taichi."""

from __future__ import annotations

from dataclasses import dataclass

from ..geometry.projectile import RigidShape, SolidProjectile
from .scene import BuiltScene


@dataclass
class Simulation:
    """What a run steps: model (model.Model), state (state.State, the projectile placed and moving),
    surface (contact.surface.SurfaceContact, None without self-contact), arch ('cpu' or 'cuda')."""

    model: object
    state: object
    surface: object
    arch: str


def finalize(built: BuiltScene, arch: str | None = None, threads: int | None = None) -> Simulation:
    """Start Taichi (``arch``, default built.solver.arch, at the scene's precision; ``threads``: CPU
    threads, None for all) and build the model, the state and the contact of ``built``."""
    arch = arch or built.solver.arch
    from .. import backend

    backend.init(arch, built.solver.precision, threads=threads)
    model = _model(built)
    from ..state import State

    state = State(model)
    state.set_projectile(built.projectile_start, built.projectile_velocity)
    if model.solid is not None:
        state.set_solid_velocity(model, built.projectile_velocity)
    return Simulation(model, state, _surface(built, model), arch)


def _model(built: BuiltScene):
    """The static model.Model of ``built`` (Taichi initialised)."""
    from ..model import ContactParams, build_model

    sv, body = built.solver, built.projectile
    return build_model(
        built.mesh, built.materials, built.features, quad_material=built.quad_material,
        hourglass_coefficient=sv.hourglass_coefficient,
        projectile=body if isinstance(body, RigidShape) else None,
        solid=body if isinstance(body, SolidProjectile) else None,
        contact=ContactParams(built.contact.friction, built.contact.penalty_scale,
                              built.contact.penetration_limit, built.contact.step_bound),
        time_step_safety=sv.time_step_safety, fixed_time_step=sv.fixed_time_step, bending_scale=sv.bending_scale,
        hourglass_out_of_plane=sv.hourglass_out_of_plane,
        quad_strength_factor=built.strength.quad_factor if built.strength is not None else None)


def _surface(built: BuiltScene, model):
    """The single-surface contact of ``built`` (None without self-contact)."""
    if not built.features.has_self_contact:
        return None
    from ..contact.identity import contact_identity
    from ..contact.surface import SurfaceContact
    from ..timestep import pair_step_fraction

    c = built.contact
    identity = contact_identity(built.mesh, model.solid_faces, model.node_count)
    pair_step = (pair_step_fraction(c.penalty_scale, c.penetration_limit)
                 if model.step_growth_limit > 0.0 and model.fixed_time_step == 0.0 else 0.0)
    return SurfaceContact(model, identity, c.candidates_per_node, c.penalty_scale, c.friction, c.search_margin,
                          edges=c.edge_contact, damping=c.damping, pair_step_fraction=pair_step)
