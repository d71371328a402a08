"""Reductions over the state read at output cadence (not every step)."""

from .backend import ti
from .fixed_point import FORCE_UNIT_N, MASS_MOMENT_UNIT, MOMENTUM_UNIT, from_fixed, to_fixed
from .geometry.mesh import BoundaryKind
from .runloop.outcome import FOOTPRINT_MARGIN_M, OUTRUN_ABS_M_S, OUTRUN_REL


@ti.kernel
def fabric_probe(model: ti.template(), state: ti.template(), erosion: ti.template(), attached: ti.template(),
                 load_path: ti.template(), plies: ti.i32, radius: ti.f64, front_extent: ti.f64, rear_extent: ti.f64,
                 out: ti.template()):
    """The footprint test of runloop.outcome (its rules and thresholds; Clearance.measure is the
    same test on the host), on the device, so a sample reads a few counts instead of node arrays.

    A live fabric node is *in the way* when it is inside the projectile's footprint (radius +
    FOOTPRINT_MARGIN_M about the shot line through its centre), ahead of its rear and not
    outrunning it along +z (faster than it by OUTRUN_ABS_M_S + OUTRUN_REL x its speed); it is
    *ahead* when it is on a load path (``load_path`` 1), under the projectile (radius) and ahead
    of its nose. attached / load_path (fabric nodes, i8): connected to the clamp through live
    elements / and on an intact yarn (host connectivity, refreshed after each erosion).
    out[0] = nodes in the way, attached or not; out[1] = largest |u_z| of a live free node, m;
    out[2 + k] = attached nodes of ply k in the way; out[2 + plies + k] = nodes of ply k ahead.
    """
    for k in range(2 + 2 * plies):
        out[k] = 0.0
    centre = state.projectile_pos[None]
    v_proj = state.projectile_vel[None][2]
    v_out = v_proj + OUTRUN_ABS_M_S + OUTRUN_REL * ti.abs(v_proj)
    reach = radius + FOOTPRINT_MARGIN_M
    for i_n in range(model.fabric_node_count):
        live = model.node_boundary[i_n] != BoundaryKind.FIXED
        if ti.static(erosion):
            live = live and state.node_alive[i_n] != 0
        if live:
            x = ti.cast(model.node_ref[i_n] + state.node_disp[i_n], ti.f64)
            dx = x[0] - centre[0]
            dy = x[1] - centre[1]
            lateral2 = dx * dx + dy * dy
            ply = model.node_ply[i_n]
            if (lateral2 < reach * reach and x[2] > centre[2] - rear_extent
                    and ti.f64(state.node_vel[i_n][2]) < v_out):
                out[0] += 1.0
                if attached[i_n] != 0:
                    out[2 + ply] += 1.0
            if load_path[i_n] != 0 and lateral2 < radius * radius and x[2] > centre[2] + front_extent:
                out[2 + plies + ply] += 1.0
            ti.atomic_max(out[1], ti.f64(ti.abs(state.node_disp[i_n][2])))


WAVE_FRONT_FRACTION = 0.05
"""The transverse wave front of a ply is the farthest its out-of-plane displacement reaches this
fraction of the ply's largest (a kink travelling outwards; 5 % keeps the front off the noise)."""

WAVE_FRONT_FLOOR_M = 1.0e-6
"""m. No front while a ply's largest deflection is below this (before the wave starts)."""


@ti.kernel
def wave_front_probe(model: ti.template(), state: ti.template(), erosion: ti.template(), attached: ti.template(),
                     plies: ti.i32, shot_xy: ti.template(), out: ti.template()):
    """The transverse wave front of each ply: out[k] = the largest |u_z| of ply k's live free nodes,
    m; out[plies + k] = the largest in-plane distance, in the current (laboratory) positions, from
    ply k's shot-line node's reference position (shot_xy, m) of a node deflected by at least
    WAVE_FRONT_FRACTION of that (0 below WAVE_FRONT_FLOOR_M), m: what a high-speed camera sees.
    Only nodes still attached to the clamp count (``attached``, i8, as fabric_probe's): a broken
    yarn's flying piece is not the wave."""
    for k in range(2 * plies):
        out[k] = 0.0
    for i_n in range(model.fabric_node_count):
        live = model.node_boundary[i_n] != BoundaryKind.FIXED and attached[i_n] != 0
        if ti.static(erosion):
            live = live and state.node_alive[i_n] != 0
        if live:
            ti.atomic_max(out[model.node_ply[i_n]], ti.f64(ti.abs(state.node_disp[i_n][2])))
    for i_n in range(model.fabric_node_count):
        k = model.node_ply[i_n]
        live = model.node_boundary[i_n] != BoundaryKind.FIXED and attached[i_n] != 0
        if ti.static(erosion):
            live = live and state.node_alive[i_n] != 0
        peak = out[k]
        if live and peak >= WAVE_FRONT_FLOOR_M and ti.f64(ti.abs(state.node_disp[i_n][2])) >= WAVE_FRONT_FRACTION * peak:
            x = ti.cast(model.node_ref[i_n] + state.node_disp[i_n], ti.f64)
            dx = x[0] - shot_xy[k][0]
            dy = x[1] - shot_xy[k][1]
            ti.atomic_max(out[plies + k], ti.sqrt(dx * dx + dy * dy))


@ti.kernel
def solid_resultants(model: ti.template(), state: ti.template()):
    """Centre of mass (m), velocity at t^n (m/s) and contact force (N) of an elastic projectile,
    written to projectile_pos, projectile_vel and projectile_force_last (call after the forces)."""
    for _ in range(1):
        state.projectile_pos[None] = ti.Vector([0.0, 0.0, 0.0], ti.f64)
        state.projectile_vel[None] = ti.Vector([0.0, 0.0, 0.0], ti.f64)
        state.projectile_force_last[None] = ti.Vector([0.0, 0.0, 0.0], ti.f64)
    half = 0.5 * state.dt_prev[None]
    for i_n in range(model.fabric_node_count, model.node_count):
        m = ti.f64(model.node_mass[i_n])
        f = state.node_force_int[i_n] + state.node_force_contact[i_n]
        v = state.node_vel[i_n] + f / model.node_mass[i_n] * half
        moment = m * ti.cast(model.node_ref[i_n] + state.node_disp[i_n], ti.f64)
        momentum = m * ti.cast(v, ti.f64)
        force = ti.cast(state.node_force_contact[i_n], ti.f64)
        if ti.static(state.deterministic):
            ti.atomic_add(state.fixed.solid_moment[None], to_fixed(moment, MASS_MOMENT_UNIT))
            ti.atomic_add(state.fixed.solid_momentum[None], to_fixed(momentum, MOMENTUM_UNIT))
            ti.atomic_add(state.fixed.solid_force[None], to_fixed(force, FORCE_UNIT_N))
        else:
            state.projectile_pos[None] += moment
            state.projectile_vel[None] += momentum
            state.projectile_force_last[None] += force
    for _ in range(1):
        if ti.static(state.deterministic):
            state.projectile_pos[None] = from_fixed(state.fixed.solid_moment[None], MASS_MOMENT_UNIT)
            state.projectile_vel[None] = from_fixed(state.fixed.solid_momentum[None], MOMENTUM_UNIT)
            state.projectile_force_last[None] = from_fixed(state.fixed.solid_force[None], FORCE_UNIT_N)
            state.fixed.solid_moment[None] = ti.Vector([0, 0, 0], ti.i64)
            state.fixed.solid_momentum[None] = ti.Vector([0, 0, 0], ti.i64)
            state.fixed.solid_force[None] = ti.Vector([0, 0, 0], ti.i64)
        state.projectile_pos[None] /= model.projectile_mass
        state.projectile_vel[None] /= model.projectile_mass


@ti.kernel
def sample_scalars(model: ti.template(), state: ti.template(), impact_node: ti.template(),
                   plies: ti.i32, parts: ti.i32, out: ti.template()):
    """Every scalar an output sample reads, gathered into ``out`` (f64) so the host copies it once
    (each scalar read from Python is a kernel launch of its own); then the contact counters the
    sample consumes are reset. The layout is runloop.recorder.SampleLayout's: the eroded element
    count, the deepest contact overlap ratio since the last sample, the energy accounts, the counters, the time step, the projectile's position, velocity
    and contact force, the shot-line displacement of each ply, and kinetic, internal, hourglass
    energy and momentum of each part (plies, parts: their counts)."""
    for _ in range(1):
        out[0] = ti.f64(state.eroded_count[None])
        out[1] = state.sample_overlap_ratio[None]
        out[2] = state.contact_work[None]
        out[3] = state.friction_work[None]
        out[4] = state.eroded_energy[None]
        out[5] = state.external_work[None]
        out[6] = ti.f64(state.contact_nodes[None])
        out[7] = ti.f64(state.projectile_contacts[None])
        out[8] = ti.f64(state.dt[None])
        for k in ti.static(range(3)):
            out[9 + k] = state.projectile_pos[None][k]
            out[12 + k] = state.projectile_vel[None][k]
            out[15 + k] = state.projectile_force_last[None][k]
        state.contact_nodes[None] = 0
        state.projectile_contacts[None] = 0
        state.sample_overlap_ratio[None] = 0.0
    for k in range(plies):
        out[18 + k] = ti.f64(state.node_disp[impact_node[k]][2])
    base = 18 + plies
    for i_p in range(parts):
        out[base + i_p] = state.part_kinetic[i_p]
        out[base + parts + i_p] = state.part_internal[i_p]
        out[base + 2 * parts + i_p] = state.part_hourglass[i_p]
        for k in ti.static(range(3)):
            out[base + 3 * parts + 3 * i_p + k] = state.part_momentum[i_p][k]
