"""Rotation-free bending: hinge forces between neighbouring quads (see hinge_reference.py).

W = k (1 - cos(theta - theta0)) = k (1 - c cos theta0 - s sin theta0) with c = n1 . n2 and
s = (n1 x n2) . e_hat; the forces are the exact gradient (through each quad's diagonal normal
N = (x2 - x0) x (x3 - x1) and the edge direction), so bending is conservative and frame invariant.
Each hinge reads its quads' current diagonals, which the quad kernel keeps at the same step
(membrane.py), and the positions of its edge's two nodes. It writes its forces into 8 slots (the
corners of its two quads, the edge term folded into the first quad's corners); a node-centric
gather adds them to node_force_int after the membrane assembly: no atomics, deterministic.
"""

from ..backend import ti
from ..fixed_point import add_energy, add_part


@ti.func
def _normal_gradient(g_n, big_n):
    """Gradient with respect to N = |N| n of f(n), from g_n = df/dn."""
    length = big_n.norm()
    n = big_n / length
    return (g_n - n.dot(g_n) * n) / length


@ti.func
def _quad_forces(g_big_n, d1, d2):
    """Forces -df/dx on the 4 corners of a quad, given g_big_n = -df/dN for its normal
    N = d1 x d2, d1 = x2 - x0, d2 = x3 - x1: on x2 d2 x g (x0: minus that), on x3 g x d1
    (x1: minus that)."""
    g2 = d2.cross(g_big_n)
    g3 = g_big_n.cross(d1)
    return -g2, -g3, g2, g3


@ti.func
def _x(model, state, i_n, positions: ti.template()):
    x = ti.Vector([0.0, 0.0, 0.0])
    if ti.static(positions):
        x = state.node_pos[i_n]
    else:
        x = model.node_ref[i_n] + state.node_disp[i_n]
    return x


@ti.kernel
def hinge_forces(model: ti.template(), state: ti.template(), quads: ti.template(), hinges: ti.template(),
                 erosion: ti.template(), positions: ti.template(), want_energy: ti.i32):
    """Bending forces and energy of every live hinge; first, the hinges' share of the stable step.
    The quad kernel of this step has kept its quads' diagonals (quads.diagonals; quad_diagonals
    does the same for a hinge block driven alone); the edge from the node positions (positions: from
state.node_pos, kept with self contact, else X + u)."""
    for _ in range(1):
        # the quads' atomic-min is done (their block runs first): their critical step is 2 / omega_m;
        # with the hinges' highest frequency omega_b the system's is at most 2 / sqrt(omega_m^2 + omega_b^2)
        half = 0.5 * hinges.frequency * state.dt_stable[None]
        state.dt_stable[None] = state.dt_stable[None] / ti.sqrt(1.0 + half * half)
    for i_h in range(hinges.count):
        qa = hinges.quads[i_h][0]
        qb = hinges.quads[i_h][1]
        live = hinges.alive[i_h] != 0
        if ti.static(erosion):
            if live and (state.quad_alive[qa] == 0 or state.quad_alive[qb] == 0):
                hinges.alive[i_h] = ti.i8(0)  # its stored energy leaves with the eroded element
                add_energy(state, "eroded_energy", hinges.energy[i_h])
                live = False
        if live:
            # the quads' current diagonals, kept by the quad kernel at this step (membrane.py)
            dga = quads.diagonals[qa]
            dgb = quads.diagonals[qb]
            da1 = ti.Vector([dga[0, 0], dga[0, 1], dga[0, 2]])
            da2 = ti.Vector([dga[1, 0], dga[1, 1], dga[1, 2]])
            db1 = ti.Vector([dgb[0, 0], dgb[0, 1], dgb[0, 2]])
            db2 = ti.Vector([dgb[1, 0], dgb[1, 1], dgb[1, 2]])
            big_na = da1.cross(da2)
            big_nb = db1.cross(db2)
            n1 = big_na.normalized()
            n2 = big_nb.normalized()
            i0 = hinges.edge[i_h][0]
            i1 = hinges.edge[i_h][1]
            ev = _x(model, state, i1, positions) - _x(model, state, i0, positions)
            elen = ev.norm()
            ehat = ev / elen
            c = n1.dot(n2)
            cr = n1.cross(n2)
            s = cr.dot(ehat)
            k = hinges.stiffness[i_h]
            c0 = hinges.cos_rest[i_h]
            s0 = hinges.sin_rest[i_h]
            energy = k * (1.0 - c * c0 - s * s0)
            hinges.energy[i_h] = ti.f64(energy)
            if want_energy:
                add_part(state, "part_internal", quads.ply[qa], ti.f64(energy))
            # dW/dn1, dW/dn2, dW/de_hat
            g_n1 = -k * (c0 * n2 + s0 * n2.cross(ehat))
            g_n2 = -k * (c0 * n1 + s0 * ehat.cross(n1))
            g_e = -k * s0 * cr
            a0, a1, a2, a3 = _quad_forces(-_normal_gradient(g_n1, big_na), da1, da2)
            b0, b1, b2, b3 = _quad_forces(-_normal_gradient(g_n2, big_nb), db1, db2)
            g_edge = (g_e - ehat.dot(g_e) * ehat) / elen  # dW/dx1 = g_edge, dW/dx0 = -g_edge
            fa = ti.Matrix.rows([a0, a1, a2, a3])
            la = hinges.edge_local[i_h]
            for r in ti.static(range(3)):
                fa[la[0], r] += g_edge[r]
                fa[la[1], r] += -g_edge[r]
            base = 8 * i_h
            for c in ti.static(range(4)):
                hinges.slot_force[base + c] = ti.Vector([fa[c, 0], fa[c, 1], fa[c, 2]])
            hinges.slot_force[base + 4] = b0
            hinges.slot_force[base + 5] = b1
            hinges.slot_force[base + 6] = b2
            hinges.slot_force[base + 7] = b3


@ti.kernel
def quad_diagonals(model: ti.template(), state: ti.template(), quads: ti.template()):
    """Each quad's current diagonals into quads.diagonals, as the quad kernel keeps them: for a
    hinge block driven without that kernel (tests, the patch check)."""
    for i_e in range(quads.count):
        conn = quads.conn[i_e]
        x0 = model.node_ref[conn[0]] + state.node_disp[conn[0]]
        x1 = model.node_ref[conn[1]] + state.node_disp[conn[1]]
        x2 = model.node_ref[conn[2]] + state.node_disp[conn[2]]
        x3 = model.node_ref[conn[3]] + state.node_disp[conn[3]]
        quads.diagonals[i_e] = ti.Matrix.rows([x2 - x0, x3 - x1])


@ti.kernel
def gather_hinge_forces(model: ti.template(), state: ti.template(), hinges: ti.template()):
    """Add the hinge slot forces around each node to node_force_int."""
    for i_n in range(model.fabric_node_count):
        f = ti.Vector([0.0, 0.0, 0.0])
        for k in range(hinges.node_start[i_n], hinges.node_start[i_n + 1]):
            code = hinges.node_slot[k]
            if hinges.alive[code >> 3]:
                f += hinges.slot_force[code]
        state.node_force_int[i_n] += f


@ti.data_oriented
class Hinges:
    """The bending block: hinges between neighbouring quads of the quad block ``quad_block``.

    quads (H, 2) the two quads of a hinge, edge (H, 2) node ids, edge_local (H, 2) their corner
    index in the first quad, stiffness (H,) N m, cos_rest/sin_rest (H,) of the rest angle, alive
    (H,), energy (H,) J at the last step, slot_force (8H, 3) N, node_start (N+1,) / node_slot
    (8H,) the node-to-slot incidence for the gather. reference: the numpy HingeReference.
    frequency: the hinges' highest natural frequency, rad/s (hinge_reference.bending_frequency,
    at the reference geometry): it lowers the stable step of the quads, whose block runs first."""

    kind = "bending_hinge"

    def __init__(self, ref, conn, node_count, quad_block=None, frequency: float = 0.0):
        from .. import backend
        import numpy as np

        self.reference = ref
        self.quad_block = quad_block
        self.count = len(ref.stiffness)
        self.frequency = float(frequency)
        h = max(self.count, 1)
        real = backend.real
        self.quads = ti.Vector.field(2, ti.i32, shape=h)
        self.edge = ti.Vector.field(2, ti.i32, shape=h)
        self.stiffness = ti.field(real, shape=h)
        self.cos_rest = ti.field(real, shape=h)
        self.sin_rest = ti.field(real, shape=h)
        self.alive = ti.field(ti.i8, shape=h)
        self.energy = ti.field(ti.f64, shape=h)
        self.edge_local = ti.Vector.field(2, ti.i32, shape=h)
        self.slot_force = ti.Vector.field(3, real, shape=8 * h)
        self.node_start = ti.field(ti.i32, shape=node_count + 1)
        self.node_slot = ti.field(ti.i32, shape=8 * h)
        if self.count:
            corners = np.concatenate([conn[ref.quads[:, 0]], conn[ref.quads[:, 1]]], axis=1)  # (H, 8)
            local = np.stack([np.argmax(conn[ref.quads[:, 0]] == ref.edge[:, [j]], axis=1) for j in (0, 1)], axis=1)
            nodes = corners.ravel()
            order = np.argsort(nodes, kind="stable")
            start = np.concatenate([[0], np.cumsum(np.bincount(nodes, minlength=node_count))])
            backend.load(self.edge_local, local)
            backend.load(self.node_start, start)
            backend.load(self.node_slot, np.arange(nodes.size)[order])
            backend.load(self.quads, ref.quads)
            backend.load(self.edge, ref.edge)
            backend.load(self.stiffness, ref.stiffness)
            backend.load(self.cos_rest, np.cos(ref.rest_angle))
            backend.load(self.sin_rest, np.sin(ref.rest_angle))
        self.alive.fill(1)

    def forces(self, model, state, features, want_energy: int, launches) -> None:
        """Hinge forces and energy at x^n, added to node_force_int after the quad assembly."""
        if not self.count:
            return
        hinge_forces(model, state, self.quad_block, self, features.has_erosion, features.has_self_contact,
                     want_energy)
        gather_hinge_forces(model, state, self)
        launches["hinge_forces"] += 1

    def before_update(self, model, state, features, want_energy: int, launches) -> None:
        """Nothing before the central-difference update."""

    def after_update(self, model, state, features, want_energy: int, launches) -> None:
        """Nothing: the hinges' nodes are the quads'."""

    @staticmethod
    def kernels() -> dict:
        return dict(hinge_forces=hinge_forces, gather_hinge_forces=gather_hinge_forces, quad_diagonals=quad_diagonals)
