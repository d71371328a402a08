"""Explicit central-difference time integration: the order of one step.

One step at time t^n (positions x^n, velocities v^{n-1/2}), each element block and contact
handler launching its own kernels:
  element blocks' forces and stable step at x^n (quads: forces -> erosion -> gather; bending
  hinges; solid (projectile) hexahedra) -> contact handlers (single surface: broad phase rebuilt
  when nodes moved half its margin, a meshed projectile's faces are segments in it; analytic
  projectile) -> blocks before the update (the elastic projectile's resultants) ->
  v^{n+1/2} = v^{n-1/2} + a^n (dt^{n-1/2} + dt^{n+1/2}) / 2,  x^{n+1} = x^n + dt^{n+1/2} v^{n+1/2}
  -> blocks after the update (the rigid meshed projectile, rigid_body.py) -> contact travel ->
  analytic projectile and clock.
dt^{n+1/2} = safety * min_e(L_e / c_e) at x^n (or the fixed step), at most the contact's penetration
bound L / |v_projectile| (timestep.py; with contact.step_bound pairs also the bound of the fastest
closing pairs, the step growing back at most 10 % a step), the quads' part lowered by the
bending hinges' highest frequency to 2 / sqrt(omega_m^2 + omega_b^2) (elements/hinge.py). In the deterministic mode
(solver.deterministic) the shared sums go to integer accumulators (fixed_point.py): the forces
are settled after the contact handlers, the energy accounts after each energy step. Energies are evaluated at
t^n: kinetic with v^n = v^{n-1/2} + a^n dt^{n-1/2} / 2; work of contact forces over
[t^{n-1/2}, t^{n+1/2}] as f^n . (v^{n-1/2} dt^{n-1/2} + v^{n+1/2} dt^{n+1/2}) / 2
(Belytschko, Liu & Moran, ch. 6); the frictional work is the same sum over the single-surface
contact's friction forces alone, with its sign changed (the dissipation).
"""


from collections import Counter

from .backend import ti
from .contact.analytic import AnalyticContact
from .contact.surface import SurfaceContact
from .fixed_point import (FORCE_UNIT_N, add_energy, add_part, from_fixed, set_part, settle_energies,
                          settle_forces)
from .geometry.mesh import BoundaryKind
from .model import Model, block_types
from .state import State
from .timestep import (HUGE_TIME_STEP, free_time_step, gather_projectile_node_speed, planned_time_step,
                       set_contact_step)


@ti.kernel
def update_nodes(model: ti.template(), state: ti.template(), fixed: ti.template(),
                 contact: ti.template(), prescribed: ti.template(), erosion: ti.template(),
                 scatter: ti.template(), positions: ti.template(), want_energy: ti.i32):
    """Central-difference update of every live node; kinetic energy, contact and frictional work."""
    dt_new = planned_time_step(model, state, fixed)
    dt_old = state.dt_prev[None]
    dt_avg = 0.5 * (dt_old + dt_new)
    for i_n in range(model.moving_node_count):
        live = True
        if ti.static(erosion):
            live = state.node_alive[i_n] != 0
        if live:
            bc = model.node_boundary[i_n]
            v_old = state.node_vel[i_n]
            f = state.node_force_int[i_n]
            if ti.static(contact):
                f += state.node_force_contact[i_n]
            m = model.node_mass[i_n]
            v_new = v_old + f / m * dt_avg
            v_now = v_old + f / m * (0.5 * dt_old)
            if bc == BoundaryKind.FIXED:
                v_new = ti.Vector([0.0, 0.0, 0.0])
                v_now = v_new
            if ti.static(prescribed):
                if bc == BoundaryKind.PRESCRIBED:
                    v_new = model.node_prescribed_velocity[i_n]
                    v_now = v_new
                    # the reaction that holds the velocity does work: -(f) . v dt
                    add_energy(state, "external_work", -ti.f64(f.dot(v_new)) * ti.f64(dt_avg))
            if ti.static(contact):
                fc = state.node_force_contact[i_n]
                if fc.norm_sqr() > 0.0:
                    add_energy(state, "contact_work", ti.f64(fc.dot(0.5 * (v_old * dt_old + v_new * dt_new))))
            if ti.static(state.surface_friction):
                # the frictional work, taken as the contact work is: exactly the friction
                # forces' share of it (a sticking pair, at rest before and after, adds nothing).
                # Zeroed where it is read: a node no contact touched stays at zero, and the
                # contact touches no dead node.
                ff = state.node_force_friction[i_n]
                if ff.norm_sqr() > 0.0:
                    add_energy(state, "friction_work", -ti.f64(ff.dot(0.5 * (v_old * dt_old + v_new * dt_new))))
                    state.node_force_friction[i_n] = ti.Vector([0.0, 0.0, 0.0])
            if want_energy:
                i_p = model.node_ply[i_n]
                add_part(state, "part_kinetic", i_p, 0.5 * ti.f64(m) * ti.f64(v_now.norm_sqr()))
                add_part(state, "part_momentum", i_p, ti.f64(m) * ti.cast(v_now, ti.f64))
            state.node_vel[i_n] = v_new
            u_new = state.node_disp[i_n] + v_new * dt_new
            state.node_disp[i_n] = u_new
            if ti.static(positions):
                state.node_pos[i_n] = model.node_ref[i_n] + u_new
        if ti.static(scatter):
            state.node_force_int[i_n] = ti.Vector([0.0, 0.0, 0.0])
        if ti.static(contact):
            state.node_force_contact[i_n] = ti.Vector([0.0, 0.0, 0.0])  # contact kernels accumulate


@ti.kernel
def advance_clock(model: ti.template(), state: ti.template(), fixed: ti.template(),
                  projectile: ti.template(), projectile_mass: ti.f64, projectile_part: ti.i32,
                  want_energy: ti.i32):
    """Move the rigid projectile (if any), advance time and reset the per-step reductions."""
    gather_projectile_node_speed(model, state)
    for _ in range(1):
        dt_new = planned_time_step(model, state, fixed)
        dt_old = state.dt_prev[None]
        if ti.static(projectile):
            force = state.projectile_force[None]
            if ti.static(state.deterministic):
                force = from_fixed(state.fixed.projectile_force[None], FORCE_UNIT_N)
                state.fixed.projectile_force[None] = ti.Vector([0, 0, 0], ti.i64)
            v_old = state.projectile_vel[None]
            acc = force / projectile_mass
            v_new = v_old + acc * (0.5 * ti.f64(dt_old + dt_new))
            add_energy(state, "contact_work", force.dot(0.5 * (v_old * ti.f64(dt_old) + v_new * ti.f64(dt_new))))
            if want_energy:
                v_now = v_old + acc * (0.5 * ti.f64(dt_old))
                add_part(state, "part_kinetic", projectile_part, 0.5 * projectile_mass * v_now.norm_sqr())
                set_part(state, "part_momentum", projectile_part, projectile_mass * v_now)
            state.projectile_pos[None] += v_new * ti.f64(dt_new)
            state.projectile_vel[None] = v_new
            state.projectile_force_last[None] = force
            state.projectile_force[None] = ti.Vector([0.0, 0.0, 0.0], ti.f64)
        if ti.static(fixed):
            ti.atomic_max(state.dt_ratio_max[None], dt_new / state.dt_stable[None])
        if ti.static(not fixed and model.contact_step_length > 0.0):
            if dt_new < state.dt_stable[None] * model.time_step_safety:
                state.contact_bound_steps[None] += 1
        if ti.static(model.step_growth_limit > 0.0):  # contact.step_bound: pairs (timestep.py)
            state.dt_free_prev[None] = free_time_step(model, state)
            state.dt_pairs[None] = HUGE_TIME_STEP
        state.time[None] += ti.f64(dt_new)
        state.dt[None] = dt_new
        state.dt_prev[None] = dt_new
        state.dt_stable[None] = HUGE_TIME_STEP
        state.step[None] += 1
        set_contact_step(model, state)


class Integrator:
    """Sequences the kernels of one step for a model and its one long-lived state.

    The step iterates the model's element blocks (model.blocks, in elements.kinds order) and the
    contact handlers (the single surface, when the scene has self-contact, then the analytic
    projectile's); each block and handler launches its own kernels. ``launch_counts`` counts
    kernel launches by name, so tests can prove that absent physics never runs.
    """

    def __init__(self, model: Model, state: State, surface=None):
        self.model = model
        self.state = state
        self.surface = surface  # contact.surface.SurfaceContact, when the scene has self-contact
        self.features = model.features
        self.contacts = ([surface] if surface is not None else []) + (
            [AnalyticContact(model)] if model.features.projectile_kind == "analytic_rigid" else [])
        self.launch_counts: Counter = Counter()

    def step(self, want_energy: bool = False) -> None:
        """One central-difference step: forces at x^n, then the update to x^{n+1}."""
        self.forces(want_energy)
        self.advance(want_energy)

    def forces(self, want_energy: bool = False) -> None:
        """Internal and contact forces at x^n (node_force_int, node_force_contact)."""
        m, s, f = self.model, self.state, self.features
        e = int(want_energy)
        if e:
            s.part_kinetic.fill(0.0)
            s.part_internal.fill(0.0)
            s.part_hourglass.fill(0.0)
            s.part_momentum.fill(0.0)
            if f.deterministic:
                s.fixed.clear_part_sums()
        for block in m.blocks:
            block.forces(m, s, f, e, self.launch_counts)
        for handler in self.contacts:
            handler.forces(m, s, f, self.launch_counts)
        if f.deterministic:
            settle_forces(m, s)
            self.launch_counts["settle_forces"] += 1

    def advance(self, want_energy: bool = False) -> None:
        """Velocities, positions, projectile and clock from the forces of :meth:`forces`."""
        m, s, f = self.model, self.state, self.features
        e = int(want_energy)
        for block in m.blocks:
            block.before_update(m, s, f, e, self.launch_counts)
        update_nodes(m, s, f.fixed_time_step, f.has_contact or f.has_self_contact, f.has_prescribed,
                     f.has_erosion, f.scatter, f.has_self_contact, e)
        self.launch_counts["update_nodes"] += 1
        for block in m.blocks:
            block.after_update(m, s, f, e, self.launch_counts)
        for handler in self.contacts:
            handler.after_update(m, s, f, self.launch_counts)
        advance_clock(m, s, f.fixed_time_step, f.projectile_kind == "analytic_rigid",
                      float(getattr(m, "projectile_mass", 1.0)), m.projectile_part, e)
        self.launch_counts["advance_clock"] += 1
        if e and f.deterministic:
            self.settle_energies()

    def settle_energies(self) -> None:
        """Deterministic mode: copy the integer energy accounts into the State's (what the host reads)."""
        settle_energies(self.state, max(1, self.model.part_count))
        self.launch_counts["settle_energies"] += 1

    def sync(self) -> None:
        if self.features.deterministic:
            self.settle_energies()
        ti.sync()

    @staticmethod
    def compiled_variants() -> dict[str, int]:
        """Number of compiled instantiations of each kernel in this process."""
        kernels = dict(update_nodes=update_nodes, advance_clock=advance_clock)
        for owner in (*block_types().values(), SurfaceContact, AnalyticContact):
            kernels.update(owner.kernels())
        return {name: len(k._primal.compiled_kernels) for name, k in kernels.items()}
