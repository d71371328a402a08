"""Solver and contact settings of a built scene, converted to SI units (numpy/Python only)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SolverSettings:
    """How the model is integrated (from the scene's solver: block, plus target.meso.bending_scale).

    arch: 'cpu' or 'cuda'; precision: 'f32' or 'f64'; force_assembly: 'gather' or 'scatter';
    hourglass_coefficient: -; hourglass_out_of_plane: 'membrane' or 'twist'; time_step_safety: fraction of the stable time step, -;
    fixed_time_step: s (None: the computed stable step); bending_scale: factor on the yarns'
    bending stiffness, -; end_time: s; output_interval: s; energy_error_limit: fraction of the
    initial energy; early_stop: stop once the outcome is decided.
    """

    arch: str
    precision: str
    force_assembly: str
    hourglass_coefficient: float
    time_step_safety: float
    fixed_time_step: float | None
    bending_scale: float
    end_time: float
    output_interval: float
    energy_error_limit: float
    early_stop: bool
    hourglass_out_of_plane: str = "membrane"


@dataclass
class ContactSettings:
    """The contact (from the scene's contact: block).

    friction: Coulomb coefficient, -; penalty_scale: k = scale m / dt^2, -; candidates_per_node:
    capacity of each node's candidate list (None: estimated from the mesh); search_margin: m
    (None: from the mesh); penetration_limit: the largest penetration aimed at, a fraction of the
    contact thickness, that bounds the time step (None: no bound); edge_contact: a meshed
    projectile's edges against the fabric's edges too (contact.edges); damping: the
    pairs' viscous damping, a fraction of critical (contact.penalty.damped_normal_force); step_bound:
    'projectile' or 'pairs', what the penetration bound on the step reads (timestep.py). Who may touch whom is the
    contact identity (contact.identity), made in build.finalize once the projectile's faces are
    numbered.
    """

    friction: float
    penalty_scale: float
    candidates_per_node: int | None
    search_margin: float | None
    penetration_limit: float | None = None
    edge_contact: bool = False
    damping: float = 0.0
    step_bound: str = "projectile"


def solver_settings(scene) -> SolverSettings:
    """The solver settings of ``scene`` (config.schema.Scene), us -> s."""
    sv = scene.solver
    return SolverSettings(
        arch=sv.arch, precision=sv.precision, force_assembly=sv.force_assembly,
        hourglass_coefficient=sv.hourglass_coefficient, time_step_safety=sv.time_step_safety,
        fixed_time_step=None if sv.time_step_us is None else sv.time_step_us * 1e-6,
        bending_scale=scene.target.meso.bending_scale, end_time=sv.end_time_us * 1e-6,
        output_interval=sv.output_interval_us * 1e-6, energy_error_limit=sv.energy_error_limit,
        early_stop=sv.early_stop, hourglass_out_of_plane=sv.hourglass_out_of_plane)


def contact_settings(scene) -> ContactSettings:
    """The contact settings of ``scene``, mm -> m."""
    c = scene.contact
    return ContactSettings(
        friction=c.friction, penalty_scale=c.penalty_scale, candidates_per_node=c.candidates_per_node,
        search_margin=None if c.search_margin_mm is None else c.search_margin_mm * 1e-3,
        penetration_limit=c.penetration_limit, edge_contact=c.edge_contact, damping=c.damping,
        step_bound=c.step_bound)
