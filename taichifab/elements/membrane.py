"""Quadrilateral membrane (and yarn) elements: one-point with hourglass control, or 2 x 2 Gauss.

Total-Lagrangian on the reference frame of each element: the deformation gradient at a point,
F = [e1 e2] + sum_a u_a (x) dN_a/dX, gives the stretched material axes p = F e1, q = F e2; the
fabric law of materials.py gives the nominal stresses, and the nodal forces are
f_a = -V (P_a dN_a/dX1 + P_b dN_a/dX2) with P_a = dW/dp, P_b = dW/dq.

One-point: the centre only, with Flanagan-Belytschko stiffness hourglass control, the mode
amplitude q_h = sum_a gamma_a u_a on an elastic spring (energy 1/2 k |q_h|^2, counted as
hourglass energy). Fully integrated: four Gauss points, no hourglass modes, no control.
Stable step: L = A / (longest edge), dt = L / c (LS-DYNA shell estimate), of the current shape
and of the reference one, the shorter; reduced by the safety factor in the integrator. An
element whose failure measure (failure.py; by default the maximum principal stress) reaches its
limit at any point is flagged here and contributes no force from this step on.
"""

from collections import Counter

import numpy as np

from .. import backend
from ..backend import ti
from ..fixed_point import add_part
from ..failure import failure_limit, failure_measure
from ..materials.table import MaterialTable
from .assembly import gather_forces
from .hinge import _normal_gradient, _quad_forces
from .quad_reference import QuadPlan, node_element_incidence
from .yarn_gauge import GaugePlan, YarnGauge


@ti.func
def fibre_point(mats: ti.template(), i_m, p, q):
    """At one point: dW/dp, dW/dq (Pa), the energy density W (J/m^3), and the failure measure of
    the material's criterion (failure.failure_measure: Pa, or - for a strain criterion); the
    stresses from the law of the material table ``mats`` (chosen at compile time)."""
    la = p.norm()
    lb = q.norm()
    gam = p.dot(q) / (la * lb)
    sig_a, sig_b, tau, w = mats.point_stress(mats, i_m, la - 1.0, lb - 1.0, gam)
    pa = sig_a * p / la + tau * (q / (la * lb) - gam * p / (la * la))
    pb = sig_b * q / lb + tau * (p / (la * lb) - gam * q / (lb * lb))
    measure = failure_measure(mats.failure_kind[i_m], mats.fibre_axes[i_m], sig_a, sig_b, tau, la - 1.0, lb - 1.0)
    return pa, pb, w, measure


@ti.func
def corner_positions(model, conn, u0, u1, u2, u3):
    """The current positions x = X + u of a quad's four corners, m."""
    return (model.node_ref[conn[0]] + u0, model.node_ref[conn[1]] + u1, model.node_ref[conn[2]] + u2,
            model.node_ref[conn[3]] + u3)


@ti.func
def report_stable_step(state, quads: ti.template(), i_e, conn, x0, x1, x2, x3, i_m):
    """atomic-min the element's L / c into state.dt_stable: L the shorter of the current shape's
    (x0..x3) and the reference shape's (quads.length) characteristic lengths, A / longest edge for
    a quad, 2 A / longest edge (the smallest altitude, LS-DYNA's choice) for a triangle (corner 3
    = corner 2). The current shape's L follows a quad squeezed or sheared (its shear stiffness
    grows as the yarn is compressed across); the reference one bounds a quad stretched along
    both axes, whose stiffness (nominal stresses, reference gradients) does not soften with the
    stretch while its current L grows (a yarn quad at 1.3 x 1.3: current L / c 1.21 x its critical
    step; tests/test_membrane_element.py). Both are below the exact critical length of the
    element (a lumped constant-strain triangle: 0.816 h for an equilateral one against 2A/L =
    0.866 h, so the 0.9 safety factor keeps it stable)."""
    area = 0.5 * (x2 - x0).cross(x3 - x1).norm()
    edge = ti.max((x1 - x0).norm(), (x2 - x1).norm(), (x3 - x2).norm(), (x0 - x3).norm())
    if conn[2] == conn[3]:
        area *= 2.0
    length = ti.min(area / edge, quads.length[i_e])
    ti.atomic_min(state.dt_stable[None], length / quads.materials.wave_speed[i_m])


@ti.func
def keep_diagonals(state, quads: ti.template(), i_e, conn, x0, x1, x2, x3):
    """Store the quad's current diagonals x2 - x0, x3 - x1 (m) for the bending hinges (hinge.py),
    when its block keeps them: the hinges then read two vectors a quad, not its four corners.
    With the node positions kept (self contact: state.node_pos, the same sums X + u) they are
    taken from those, so the hinges see the bits they saw when they read the corners themselves."""
    if ti.static(quads.keeps_diagonals):
        if ti.static(quads.diagonals_from_positions):
            quads.diagonals[i_e] = ti.Matrix.rows([state.node_pos[conn[2]] - state.node_pos[conn[0]],
                                                   state.node_pos[conn[3]] - state.node_pos[conn[1]]])
        else:
            quads.diagonals[i_e] = ti.Matrix.rows([x2 - x0, x3 - x1])


@ti.func
def finish_element(model, state, quads: ti.template(), i_e, conn, f0, f1, f2, f3, strain_energy, hg_energy, worst,
                   mean, i_m, erosion: ti.template(), scatter: ti.template(), want_energy):
    """Failure flag, energy accounts and force output shared by both formulations. worst, mean:
    the largest and the mean failure measure over the element's points. An element on a yarn
    station of the fibre_stress_gauge criterion (quads.gauge) stores its mean and fails when its
    station broke at the last step; any other element fails when worst reaches its limit. An
    element of a free piece the host removes (state.quad_removal) fails whatever its measure."""
    failing = 0
    if ti.static(erosion):
        state.quad_measure[i_e] = ti.cast(worst, ti.f32)
        limit = failure_limit(quads.materials, i_m)
        if ti.static(quads.has_strength_factor):
            limit *= quads.strength_factor[i_e]
        reached = worst >= limit
        on_gauge = 0
        if ti.static(quads.has_gauge):
            if quads.gauge.quad_station[i_e] >= 0:
                on_gauge = 1
                quads.gauge.quad_measure[i_e] = mean
                reached = quads.gauge.quad_pending[i_e] != 0
        if limit > 0.0 and on_gauge == 0:  # a gauge station's peak is its gauge stress (yarn_gauge.py)
            state.quad_peak_ratio[i_e] = ti.max(state.quad_peak_ratio[i_e], ti.cast(worst / limit, ti.f32))
        removed = 0
        if ti.static(state.removes_debris):  # a piece of free debris the host removes (runloop/debris.py)
            removed = ti.i32(state.quad_removal[i_e])
        if (limit > 0.0 and reached) or removed != 0:
            failing = 1
            state.quad_failing[i_e] = ti.i8(1)
            # Energy leaving with the element: its energy at t^{n-1/2}, the last instant its
            # force acted (it stops at t^{n-1/2}, not t^n, in central difference):
            # W(x^{n-1/2}) = W(x^n) + sum_a f_a . v_a^{n-1/2} dt^{n-1/2} / 2.
            half_step_work = ti.f64(f0.dot(state.node_vel[conn[0]]) + f1.dot(state.node_vel[conn[1]])
                                    + f2.dot(state.node_vel[conn[2]]) + f3.dot(state.node_vel[conn[3]]))
            state.quad_strain_energy[i_e] = (strain_energy + hg_energy
                                             + half_step_work * 0.5 * ti.f64(state.dt_prev[None]))
    if want_energy and failing == 0:  # a failing element's energy goes to the eroded account
        i_p = quads.ply[i_e]
        add_part(state, "part_internal", i_p, strain_energy)
        add_part(state, "part_hourglass", i_p, hg_energy)
    if ti.static(scatter):
        if failing == 0:  # a failing element stops contributing force at once
            state.node_force_int[conn[0]] += f0
            state.node_force_int[conn[1]] += f1
            state.node_force_int[conn[2]] += f2
            state.node_force_int[conn[3]] += f3
    else:
        state.quad_force[4 * i_e + 0] = f0
        state.quad_force[4 * i_e + 1] = f1
        state.quad_force[4 * i_e + 2] = f2
        state.quad_force[4 * i_e + 3] = f3


@ti.kernel
def membrane_forces(model: ti.template(), state: ti.template(), quads: ti.template(), erosion: ti.template(),
                    scatter: ti.template(), want_energy: ti.i32):
    """One-point elements: forces, energies, stable step and failure flags of every live quad."""
    for i_e in range(quads.count):
        if state.quad_alive[i_e]:
            conn = quads.conn[i_e]
            b = quads.dndx[i_e]
            g = quads.gamma[i_e]
            frame = quads.frame[i_e]
            u0 = state.node_disp[conn[0]]
            u1 = state.node_disp[conn[1]]
            u2 = state.node_disp[conn[2]]
            u3 = state.node_disp[conn[3]]
            p = ti.Vector([frame[0, 0], frame[1, 0], frame[2, 0]])
            q = ti.Vector([frame[0, 1], frame[1, 1], frame[2, 1]])
            p += u0 * b[0, 0] + u1 * b[1, 0] + u2 * b[2, 0] + u3 * b[3, 0]
            q += u0 * b[0, 1] + u1 * b[1, 1] + u2 * b[2, 1] + u3 * b[3, 1]
            qh = u0 * g[0] + u1 * g[1] + u2 * g[2] + u3 * g[3]
            i_m = quads.material[i_e]
            pa, pb, w, s1 = fibre_point(quads.materials, i_m, p, q)
            vol = quads.volume[i_e]
            k_hg = quads.hg_stiffness[i_e]
            x0, x1, x2, x3 = corner_positions(model, conn, u0, u1, u2, u3)
            report_stable_step(state, quads, i_e, conn, x0, x1, x2, x3, i_m)
            keep_diagonals(state, quads, i_e, conn, x0, x1, x2, x3)
            f0 = -vol * (pa * b[0, 0] + pb * b[0, 1]) - k_hg * g[0] * qh
            f1 = -vol * (pa * b[1, 0] + pb * b[1, 1]) - k_hg * g[1] * qh
            f2 = -vol * (pa * b[2, 0] + pb * b[2, 1]) - k_hg * g[2] * qh
            f3 = -vol * (pa * b[3, 0] + pb * b[3, 1]) - k_hg * g[3] * qh
            hg_energy = 0.5 * k_hg * qh.norm_sqr()
            if ti.static(quads.has_twist_hg):
                # W = k |q|^2 / 2 - (k - k_w) (q . n)^2 / 2, n the current diagonal normal: the part
                # of q along n (the out-of-plane mode) on the twist spring k_w; the exact gradient,
                # through q and through n (hinge.py's normal gradient), so it stays conservative
                d1 = x2 - x0
                d2 = x3 - x1
                big_n = d1.cross(d2)
                n = big_n.normalized()
                q_n = qh.dot(n)
                soften = k_hg - quads.hg_twist_stiffness[i_e]
                a0, a1, a2, a3 = _quad_forces(-_normal_gradient(-soften * q_n * qh, big_n), d1, d2)
                along = soften * q_n * n
                f0 += g[0] * along + a0
                f1 += g[1] * along + a1
                f2 += g[2] * along + a2
                f3 += g[3] * along + a3
                hg_energy -= 0.5 * soften * q_n * q_n
            finish_element(model, state, quads, i_e, conn, f0, f1, f2, f3, ti.f64(vol * w),
                           ti.f64(hg_energy), s1, s1, i_m, erosion, scatter, want_energy)


@ti.kernel
def membrane_forces_full(model: ti.template(), state: ti.template(), quads: ti.template(), erosion: ti.template(),
                         scatter: ti.template(), want_energy: ti.i32):
    """Fully integrated (2 x 2 Gauss) elements: no hourglass modes, so no hourglass control;
    the element fails when any Gauss point reaches the strength."""
    for i_e in range(quads.count):
        if state.quad_alive[i_e]:
            conn = quads.conn[i_e]
            frame = quads.frame[i_e]
            e1 = ti.Vector([frame[0, 0], frame[1, 0], frame[2, 0]])
            e2 = ti.Vector([frame[0, 1], frame[1, 1], frame[2, 1]])
            u0 = state.node_disp[conn[0]]
            u1 = state.node_disp[conn[1]]
            u2 = state.node_disp[conn[2]]
            u3 = state.node_disp[conn[3]]
            i_m = quads.material[i_e]
            thickness = quads.volume[i_e] / quads.area[i_e]
            f0 = ti.Vector([0.0, 0.0, 0.0])
            f1 = ti.Vector([0.0, 0.0, 0.0])
            f2 = ti.Vector([0.0, 0.0, 0.0])
            f3 = ti.Vector([0.0, 0.0, 0.0])
            strain_energy = ti.f64(0.0)
            worst = -1e30
            weighted = 0.0  # the measure integrated over the element, for the gauge criterion's mean
            for gp in ti.static(range(4)):
                b = quads.dndx_gauss[i_e, gp]
                p = e1 + u0 * b[0, 0] + u1 * b[1, 0] + u2 * b[2, 0] + u3 * b[3, 0]
                q = e2 + u0 * b[0, 1] + u1 * b[1, 1] + u2 * b[2, 1] + u3 * b[3, 1]
                pa, pb, w, s1 = fibre_point(quads.materials, i_m, p, q)
                vol = quads.weight_gauss[i_e, gp] * thickness
                f0 += -vol * (pa * b[0, 0] + pb * b[0, 1])
                f1 += -vol * (pa * b[1, 0] + pb * b[1, 1])
                f2 += -vol * (pa * b[2, 0] + pb * b[2, 1])
                f3 += -vol * (pa * b[3, 0] + pb * b[3, 1])
                strain_energy += ti.f64(vol * w)
                worst = ti.max(worst, s1)
                weighted += quads.weight_gauss[i_e, gp] * s1
            x0, x1, x2, x3 = corner_positions(model, conn, u0, u1, u2, u3)
            report_stable_step(state, quads, i_e, conn, x0, x1, x2, x3, i_m)
            keep_diagonals(state, quads, i_e, conn, x0, x1, x2, x3)
            finish_element(model, state, quads, i_e, conn, f0, f1, f2, f3, strain_energy, ti.f64(0.0), worst,
                           weighted / quads.area[i_e], i_m, erosion, scatter, want_energy)


@ti.data_oriented
class QuadMembranes:
    """The quad block: membrane and yarn quads (E = count), one-point or fully integrated.

    Fields (from a numpy :class:`~taichifab.elements.quad_reference.QuadPlan`):
      conn (E, 4) node ids; frame (E, 3x2) reference axes e1 (material 1), e2; dndx (E, 4x2)
      shape gradients at the centre, 1/m; gamma (E, 4) hourglass vectors; volume (E,) A t, m^3;
      length (E,) the reference shape's characteristic length of the stable step, m;
      hg_stiffness (E,) N/m; material (E,) row of ``materials``; ply (E,) ply index;
      full formulation only: dndx_gauss (E, 4, 4x2) 1/m, weight_gauss (E, 4) m^2, area (E,) m^2;
      gather assembly only: node_elem_start (N+1,), node_elem_code (4E,) node incidence.
    materials: a MaterialTable of a membrane law (its point_stress(table, i_m, eps_a, eps_b,
    gamma); today 'fabric_membrane'). formulation: 'one_point' | 'full'.
    Host copies: plan (the QuadPlan). Per-step quad data (alive, failure flags, corner forces)
    live in state.State, which erosion, contact and the results read too.
    gauge: the yarn stations of the fibre_stress_gauge criterion (yarn_gauge.YarnGauge), or None.
    strength_factor (E,) each quad's strength (or strain at it) over its material's, - (the
    stochastic yarn strength, strength_statistics.py); present when has_strength_factor.
    keeps_diagonals: the kernels store each quad's current diagonals in diagonals (E, 2x3), m, for
    the bending hinges (hinge.py), which read them at the same step; diagonals_from_positions:
    from state.node_pos (kept with self contact) rather than X + u.
    """

    kind = "membrane_quad"

    def __init__(self, plan: QuadPlan, materials: list, formulation: str, scatter: bool, node_count: int,
                 gauge: "GaugePlan | None" = None, keeps_diagonals: bool = False,
                 diagonals_from_positions: bool = False, strength_factor: np.ndarray | None = None):
        real, aos = backend.real, ti.Layout.AOS
        self.keeps_diagonals = keeps_diagonals  # read with ti.static in the kernels
        self.diagonals_from_positions = diagonals_from_positions
        station_factor = None
        if gauge is not None and strength_factor is not None:
            station_factor = strength_factor[gauge.station_quads[gauge.station_start[:-1]]]
        self.gauge = YarnGauge(gauge, station_factor) if gauge is not None else None
        self.has_gauge = gauge is not None  # read with ti.static in the kernels
        e = len(plan.conn)
        self.has_strength_factor = strength_factor is not None  # read with ti.static in the kernels
        if self.has_strength_factor:
            self.strength_factor = ti.field(real, shape=e)
            backend.load(self.strength_factor, np.asarray(strength_factor, dtype=np.float64))
        self.plan = plan
        self.count = e
        self.formulation = formulation
        self.materials = MaterialTable(materials)
        self.conn = ti.Vector.field(4, ti.i32, shape=e, layout=aos)
        self.frame = ti.Matrix.field(3, 2, real, shape=e, layout=aos)
        self.dndx = ti.Matrix.field(4, 2, real, shape=e, layout=aos)
        self.gamma = ti.Vector.field(4, real, shape=e, layout=aos)
        self.volume = ti.field(real, shape=e)
        self.length = ti.field(real, shape=e)
        self.hg_stiffness = ti.field(real, shape=e)
        self.has_twist_hg = plan.hg_twist_stiffness is not None  # read with ti.static in the kernel
        if self.has_twist_hg:
            self.hg_twist_stiffness = ti.field(real, shape=e)
            backend.load(self.hg_twist_stiffness, plan.hg_twist_stiffness)
        self.material = ti.field(ti.i32, shape=e)
        self.ply = ti.field(ti.i32, shape=e)
        if keeps_diagonals:
            self.diagonals = ti.Matrix.field(2, 3, real, shape=max(e, 1), layout=aos)
        backend.load(self.conn, plan.conn.astype(np.int32))
        backend.load(self.frame, plan.ref.frame)
        backend.load(self.dndx, plan.ref.dndx)
        backend.load(self.gamma, plan.ref.gamma)
        backend.load(self.volume, plan.ref.area * plan.thickness)
        backend.load(self.length, plan.ref.length)
        backend.load(self.hg_stiffness, plan.hg_stiffness)
        backend.load(self.material, plan.material.astype(np.int32))
        backend.load(self.ply, plan.ply.astype(np.int32))
        if formulation == "full":
            dndx_g, weight_g = plan.gauss
            self.dndx_gauss = ti.Matrix.field(4, 2, real, shape=(e, 4), layout=aos)
            self.weight_gauss = ti.field(real, shape=(e, 4))
            self.area = ti.field(real, shape=e)
            backend.load(self.dndx_gauss, dndx_g)
            backend.load(self.weight_gauss, weight_g)
            backend.load(self.area, plan.ref.area)
        if not scatter:
            start, code = node_element_incidence(node_count, plan.conn)
            self.node_elem_start = ti.field(ti.i32, shape=node_count + 1)
            self.node_elem_code = ti.field(ti.i32, shape=max(1, code.size))
            backend.load(self.node_elem_start, start)
            backend.load(self.node_elem_code, code if code.size else np.zeros(1, np.int32))

    def forces(self, model, state, features, want_energy: int, launches: Counter) -> None:
        """Element forces, energies and stable step at x^n; then erosion of the elements that
        failed and, with gather assembly, the node-centric sum into node_force_int."""
        from ..erosion import erode_elements

        kernel = membrane_forces_full if self.formulation == "full" else membrane_forces
        kernel(model, state, self, features.has_erosion, features.scatter, want_energy)
        launches["membrane_forces"] += 1
        if features.has_erosion:
            erode_elements(model, state, self)
            launches["erode_elements"] += 1
            if self.gauge is not None:
                self.gauge.flag(state, self, launches)
        if not features.scatter:
            gather_forces(model, state, self)
            launches["gather_forces"] += 1

    def before_update(self, model, state, features, want_energy: int, launches) -> None:
        """Nothing before the central-difference update."""

    def after_update(self, model, state, features, want_energy: int, launches: Counter) -> None:
        """Nothing: the central-difference update moves the quads' nodes."""

    @staticmethod
    def kernels() -> dict:
        from ..erosion import erode_elements

        return dict(membrane_forces=membrane_forces, membrane_forces_full=membrane_forces_full,
                    erode_elements=erode_elements, gather_forces=gather_forces)
