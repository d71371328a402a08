"""Reductions over the state read at output cadence (not every step)."""

from .backend import ti
from .geometry.mesh import BoundaryKind


@ti.kernel
def fabric_extent(model: ti.template(), state: ti.template(), erosion: ti.template(),
                  out: ti.template()):
    """out[0] = largest z of any live fabric node (m); out[1] = largest |u_z| of a free node (m)."""
    out[0] = -1e30
    out[1] = 0.0
    for i_n in range(model.node_count):
        live = True
        if ti.static(erosion):
            live = state.node_alive[i_n] != 0
        if live:
            z = model.node_ref[i_n][2] + state.node_disp[i_n][2]
            ti.atomic_max(out[0], ti.f64(z))
            if model.node_boundary[i_n] != BoundaryKind.FIXED:
                ti.atomic_max(out[1], ti.f64(ti.abs(state.node_disp[i_n][2])))
