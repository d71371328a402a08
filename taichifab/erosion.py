"""Element erosion: the one kernel that acts on failure flags and does the bookkeeping.

Rule for nodes: a node whose last live element erodes is removed from the
model: its kinetic energy at that moment moves to the eroded-energy account, it keeps its mass
in the books but no longer moves, carries force or takes part in contact. An eroded element's
strain and hourglass energy move to the same account, so the energy balance still closes.
"""

from .backend import ti
from .fixed_point import add_energy


@ti.kernel
def erode_elements(model: ti.template(), state: ti.template(), quads: ti.template()):
    """Delete the quads flagged this step; orphaned nodes leave the model."""
    t = state.time[None]
    for i_e in range(quads.count):
        if state.quad_failing[i_e]:
            state.quad_failing[i_e] = ti.i8(0)
            state.quad_alive[i_e] = ti.i8(0)
            state.quad_fail_time[i_e] = ti.f32(t)
            add_energy(state, "eroded_energy", state.quad_strain_energy[i_e])
            state.eroded_count[None] += 1
            conn = quads.conn[i_e]
            for a in ti.static(range(4)):
                i_n = conn[a]
                if ti.atomic_sub(state.node_live_elems[i_n], 1) == 1:
                    state.node_alive[i_n] = ti.i8(0)
                    v = ti.cast(state.node_vel[i_n], ti.f64)
                    add_energy(state, "eroded_energy", 0.5 * ti.f64(model.node_mass[i_n]) * v.norm_sqr())
