"""A meshed projectile moved as one rigid body with six degrees of freedom.

The body carries mass M, centre of mass c, rotation R (body to world), angular momentum L
(world) and the inertia tensor I_b about c in the body frame (from 2 x 2 x 2 Gauss quadrature
of the hexahedra: the geometry's own inertia, not the lumped nodes'). Each step, with the
contact forces f_a on its surface nodes at t^n:
  F = sum f_a, tau = sum (x_a - c) x f_a,
  v^{n+1/2} = v^{n-1/2} + F/M (dt^{n-1/2} + dt^{n+1/2})/2, L likewise with tau,
  omega^{n+1/2} = R^n I_b^-1 R^nT L^{n+1/2}, R^{n+1} = exp(dt^{n+1/2} [omega]) R^n (Rodrigues),
  c^{n+1} = c^n + dt^{n+1/2} v^{n+1/2},
and every node is put at x_a = c + R r_a with velocity v + omega x (x_a - c), so the contact
sees the surface where the body is. Torque-free, L is constant and R stays a rotation to round-off;
the kinetic energy M v^2/2 + omega.L/2 is exact for spin about a principal axis and oscillates
at O(dt^2) otherwise. The body state is f64 whatever the field precision.
"""

import numpy as np

from . import backend
from .backend import ti
from .fixed_point import FORCE_UNIT_N, TORQUE_UNIT_N_M, add_energy, add_part, from_fixed, set_part, to_fixed
from .timestep import planned_time_step


@ti.data_oriented
class RigidBody:
    """Constants and state of the rigid projectile.

    Constants: mass kg; inertia_body (3x3) kg m^2 and its inverse; body_offset (S, 3) node
    position minus the centre of mass at t = 0, m (S = the body's node count, numbered from
    model.fabric_node_count). State (f64): rotation (3x3), angular_momentum (3,) kg m^2/s,
    omega (3,) rad/s at the last half step, force, torque (3,) accumulated this step.
    """

    kind = "rigid_body"

    def __init__(self, mass: float, inertia: np.ndarray, node_offset: np.ndarray):
        self.mass = float(mass)
        self.count = len(node_offset)
        self.inertia_np = np.asarray(inertia, dtype=np.float64)
        self.inertia_inv = ti.Matrix.field(3, 3, ti.f64, shape=())
        self.inertia_inv[None] = np.linalg.inv(self.inertia_np).tolist()
        self.body_offset = ti.Vector.field(3, ti.f64, shape=self.count)
        backend.load(self.body_offset, node_offset)
        self.rotation = ti.Matrix.field(3, 3, ti.f64, shape=())
        self.rotation[None] = np.eye(3).tolist()
        self.angular_momentum = ti.Vector.field(3, ti.f64, shape=())
        self.omega = ti.Vector.field(3, ti.f64, shape=())
        self.force = ti.Vector.field(3, ti.f64, shape=())
        self.torque = ti.Vector.field(3, ti.f64, shape=())

    def forces(self, model, state, features, want_energy: int, launches) -> None:
        """Nothing: a rigid body has no internal forces and sets no element step."""

    def before_update(self, model, state, features, want_energy: int, launches) -> None:
        """Nothing: the body is advanced after the nodes (after_update)."""

    def after_update(self, model, state, features, want_energy: int, launches) -> None:
        """Advance the body one step from the contact forces on its nodes and place the nodes."""
        rigid_body_step(model, state, self, features.fixed_time_step, features.has_self_contact, want_energy)
        launches["rigid_body_step"] += 1

    @staticmethod
    def kernels() -> dict:
        return dict(rigid_body_step=rigid_body_step)

    def set_angular_velocity(self, omega) -> None:
        """Initial angular velocity (world, rad/s) with the body at its initial orientation."""
        w = np.asarray(omega, dtype=np.float64)
        self.omega[None] = w.tolist()
        self.angular_momentum[None] = (self.inertia_np @ w).tolist()

    def rotational_energy(self) -> float:
        return 0.5 * float(np.dot(self.omega[None].to_numpy(), self.angular_momentum[None].to_numpy()))


@ti.func
def rotation_from_vector(theta):
    """exp([theta]x): the rotation by |theta| about theta (Rodrigues), f64."""
    angle = theta.norm()
    R = ti.Matrix.identity(ti.f64, 3)
    if angle > 1e-300:
        k = theta / angle
        K = ti.Matrix([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]], ti.f64)
        R += ti.sin(angle) * K + (1.0 - ti.cos(angle)) * (K @ K)
    return R


@ti.func
def _next_step(model: ti.template(), state: ti.template(), fixed: ti.template()):
    """dt^{n+1/2}, s, in f64 (timestep.planned_time_step, as the integrator takes it)."""
    return ti.f64(planned_time_step(model, state, fixed))


@ti.kernel
def rigid_body_step(model: ti.template(), state: ti.template(), body: ti.template(), fixed: ti.template(),
                    positions: ti.template(), want_energy: ti.i32):
    """Sum the contact forces on the body, advance it one step and place its nodes."""
    first = model.fabric_node_count
    for _ in range(1):
        body.force[None] = ti.Vector([0.0, 0.0, 0.0], ti.f64)
        body.torque[None] = ti.Vector([0.0, 0.0, 0.0], ti.f64)
    for i in range(body.count):
        i_n = first + i
        f = ti.cast(state.node_force_contact[i_n], ti.f64)
        r = ti.cast(model.node_ref[i_n] + state.node_disp[i_n], ti.f64) - state.projectile_pos[None]
        if ti.static(state.surface_friction):
            # the frictional work on the body's nodes, as the integrator takes it on the others:
            # the friction force times the node's rigid-body velocity before the step, here, and
            # after it, when the nodes are placed
            ff = state.node_force_friction[i_n]
            dt_old = ti.f64(state.dt_prev[None])
            add_energy(state, "friction_work", -0.5 * ti.f64(ff.dot(state.node_vel[i_n])) * dt_old)
        if ti.static(state.deterministic):
            ti.atomic_add(state.fixed.body_force[None], to_fixed(f, FORCE_UNIT_N))
            ti.atomic_add(state.fixed.body_torque[None], to_fixed(r.cross(f), TORQUE_UNIT_N_M))
        else:
            body.force[None] += f
            body.torque[None] += r.cross(f)
        state.node_force_contact[i_n] = ti.Vector([0.0, 0.0, 0.0])
    for _ in range(1):
        if ti.static(state.deterministic):
            body.force[None] = from_fixed(state.fixed.body_force[None], FORCE_UNIT_N)
            body.torque[None] = from_fixed(state.fixed.body_torque[None], TORQUE_UNIT_N_M)
            state.fixed.body_force[None] = ti.Vector([0, 0, 0], ti.i64)
            state.fixed.body_torque[None] = ti.Vector([0, 0, 0], ti.i64)
        dt_new = _next_step(model, state, fixed)
        dt_old = ti.f64(state.dt_prev[None])
        F = body.force[None]
        tau = body.torque[None]
        R = body.rotation[None]
        inv_world = R @ body.inertia_inv[None] @ R.transpose()
        v_old = state.projectile_vel[None]
        w_old = body.omega[None]
        L_old = body.angular_momentum[None]
        if want_energy:
            v_now = v_old + F / body.mass * (0.5 * dt_old)
            L_now = L_old + tau * (0.5 * dt_old)
            w_now = inv_world @ L_now
            add_part(state, "part_kinetic", model.projectile_part,
                     0.5 * body.mass * v_now.norm_sqr() + 0.5 * w_now.dot(L_now))
            set_part(state, "part_momentum", model.projectile_part, body.mass * v_now)
        v_new = v_old + F / body.mass * (0.5 * (dt_old + dt_new))
        L_new = L_old + tau * (0.5 * (dt_old + dt_new))
        w_new = inv_world @ L_new
        add_energy(state, "contact_work", F.dot(0.5 * (v_old * dt_old + v_new * dt_new))
                   + tau.dot(0.5 * (w_old * dt_old + w_new * dt_new)))
        state.projectile_force_last[None] = F
        state.projectile_vel[None] = v_new
        state.projectile_pos[None] += v_new * dt_new
        body.angular_momentum[None] = L_new
        body.omega[None] = w_new
        body.rotation[None] = rotation_from_vector(w_new * dt_new) @ R
    for i in range(body.count):
        i_n = first + i
        R = body.rotation[None]
        r = R @ body.body_offset[i]
        x = state.projectile_pos[None] + r
        state.node_disp[i_n] = ti.cast(x - ti.cast(model.node_ref[i_n], ti.f64), state.node_disp.dtype)
        state.node_vel[i_n] = ti.cast(state.projectile_vel[None] + body.omega[None].cross(r), state.node_vel.dtype)
        if ti.static(state.surface_friction):
            ff = state.node_force_friction[i_n]
            add_energy(state, "friction_work",
                       -0.5 * ti.f64(ff.dot(state.node_vel[i_n])) * _next_step(model, state, fixed))
            state.node_force_friction[i_n] = ti.Vector([0.0, 0.0, 0.0])
        if ti.static(positions):
            state.node_pos[i_n] = ti.cast(x, state.node_pos.dtype)
