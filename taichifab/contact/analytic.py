"""Contact of fabric nodes with an analytic rigid projectile (sphere, flat-nosed cylinder).

Penalty: a node closer to the surface than its half thickness is pushed out with
k = s m / dt^2 (LS-DYNA soft-constraint stiffness, SOFT=1): with s <= 0.5 the contact spring
never lowers the element time step (the node's own mass carries it). Friction: elastic-slip
Coulomb with the same stiffness, a tangential trial force capped at mu * normal force; the
history is rotated into the current tangent plane each step. The projectile receives the
opposite of every nodal force.
"""

from ..backend import ti
from ..fixed_point import FORCE_UNIT_N, add_energy, to_fixed
from ..geometry.mesh import BoundaryKind
from ..geometry.projectile import AnalyticShape
from ..timestep import planned_time_step


@ti.func
def sphere_distance(r, radius):
    """Signed distance from the sphere surface (m) and outward unit normal at offset r."""
    d = r.norm()
    n = ti.Vector([0.0, 0.0, -1.0], ti.f64)
    if d > 0.0:
        n = r / d
    return d - radius, n


@ti.func
def cylinder_distance(r, radius, half_length, fillet):
    """Signed distance (m) and outward normal of a cylinder along z with filleted edges."""
    rho = ti.sqrt(r[0] * r[0] + r[1] * r[1])
    er = ti.Vector([1.0, 0.0, 0.0], ti.f64)
    if rho > 0.0:
        er = ti.Vector([r[0] / rho, r[1] / rho, 0.0], ti.f64)
    sz = 1.0 if r[2] >= 0.0 else -1.0
    ez = ti.Vector([0.0, 0.0, sz], ti.f64)
    qx = rho - (radius - fillet)
    qy = ti.abs(r[2]) - (half_length - fillet)
    d = ti.f64(0.0)
    n = ez
    if qx > 0.0 and qy > 0.0:
        length = ti.sqrt(qx * qx + qy * qy)
        d = length - fillet
        n = (qx * er + qy * ez) / length
    elif qx > qy:
        d = qx - fillet
        n = er
    else:
        d = qy - fillet
        n = ez
    return d, n


@ti.kernel
def analytic_contact(model: ti.template(), state: ti.template(), shape: ti.template(),
                     friction: ti.template(), erosion: ti.template(), radius: ti.f64,
                     half_length: ti.f64, fillet: ti.f64, mu: ti.f64, penalty_scale: ti.f64):
    """Penalty and friction forces between every live fabric node and the rigid projectile."""
    centre = state.projectile_pos[None]
    v_proj = state.projectile_vel[None]
    dt = state.dt_prev[None]
    if dt <= 0.0:
        dt = planned_time_step(model, state, False)  # the first step
    reach = radius + half_length + 1e-3  # m; a cheap cull before the distance function
    for i_n in range(model.node_count):
        fc = ti.Vector([0.0, 0.0, 0.0], ti.f64)
        live = model.node_boundary[i_n] != BoundaryKind.FIXED
        if ti.static(erosion):
            live = live and state.node_alive[i_n] != 0
        if live:
            x = model.node_ref[i_n] + state.node_disp[i_n]
            r = ti.cast(x, ti.f64) - centre
            if r.norm_sqr() < reach * reach:
                d = ti.f64(0.0)
                nrm = ti.Vector([0.0, 0.0, 1.0], ti.f64)
                if ti.static(shape == AnalyticShape.SPHERE):
                    d, nrm = sphere_distance(r, radius)
                else:
                    d, nrm = cylinder_distance(r, radius, half_length, fillet)
                gap = d - model.node_half_thickness[i_n]
                if gap < 0.0:
                    m = model.node_mass[i_n]
                    k = penalty_scale * m / (dt * dt)
                    fn = -k * gap
                    f64c = fn * nrm
                    if ti.static(friction):
                        v_rel = ti.cast(state.node_vel[i_n], ti.f64) - v_proj
                        v_t = v_rel - v_rel.dot(nrm) * nrm
                        ft = ti.cast(state.node_friction[i_n], ti.f64)
                        ft_mag = ft.norm()
                        ft = ft - ft.dot(nrm) * nrm
                        ft_in_plane = ft.norm()
                        if ft_in_plane > 0.0:
                            ft = ft * (ft_mag / ft_in_plane)
                        trial = ft - k * dt * v_t
                        trial_mag = trial.norm()
                        limit = mu * fn
                        if trial_mag > limit:
                            add_energy(state, "friction_work", limit * (trial_mag - limit) / k)
                            trial = trial * (limit / trial_mag)
                        state.node_friction[i_n] = ti.cast(trial, state.node_friction.dtype)
                        f64c += trial
                    fc = f64c
                    if ti.static(state.deterministic):
                        ti.atomic_add(state.fixed.projectile_force[None], to_fixed(-f64c, FORCE_UNIT_N))
                    else:
                        state.projectile_force[None] += -f64c
                    state.contact_nodes[None] += 1
                    state.projectile_contacts[None] += 1
                elif ti.static(friction):
                    state.node_friction[i_n] = ti.Vector([0.0, 0.0, 0.0])
        if fc.norm_sqr() > 0.0:
            state.node_force_contact[i_n] += ti.cast(fc, state.node_force_contact.dtype)


class AnalyticContact:
    """The contact handler of an analytic rigid projectile (the closed-form surface of
    geometry.projectile.RigidShape): penalty and friction on every live fabric node, the opposite
    force accumulated on the projectile (which advance_clock moves)."""

    kind = "analytic_projectile"

    def __init__(self, model):
        shape = model.projectile_shape
        self.shape_args = (float(shape.radius), float(shape.half_length), float(shape.fillet))
        self.friction = float(model.contact.friction)
        self.penalty_scale = float(model.contact.penalty_scale)

    def forces(self, model, state, features, launches) -> None:
        """Contact forces at x^n into node_force_contact and projectile_force."""
        analytic_contact(model, state, features.analytic_shape, features.has_friction, features.has_erosion,
                         *self.shape_args, self.friction, self.penalty_scale)
        launches["analytic_contact"] += 1

    def after_update(self, model, state, features, launches) -> None:
        """Nothing: the projectile's motion is the clock kernel's."""

    @staticmethod
    def kernels() -> dict:
        return dict(analytic_contact=analytic_contact)
