"""Hexahedra of an elastic projectile: fully integrated (2 x 2 x 2 Gauss, the default) or one-point
with Flanagan-Belytschko stiffness hourglass control (projectile.formulation).

Total Lagrangian, St Venant-Kirchhoff at the centre: F = I + sum_a (u_a - u_0) B_a^T (the
uniform gradient of hex_reference; subtracting u_0 keeps a pure translation exactly strain free
in f32), E = (F^T F - I)/2, S = lambda tr(E) I + 2 mu E, P = F S, f_a = -V P B_a. Frame
invariant and exactly conservative (the forces are the gradient of W = V (lambda/2 tr(E)^2 +
mu E:E)), which is all an elastic steel projectile needs (strains stay small).
Fully integrated: the same law at each of the eight Gauss points (hex_reference.hex_gauss_points),
weighted by det J; no hourglass mode, so no hourglass control and no hourglass energy (the
one-point element's modes took 10-90 % of a conical or oblique projectile's small internal energy,
docs/hard_cases.md). Eight times the element work, on a few hundred elements beside the fabric's
10^4-10^5 (+7.6 % of a step on a 14 mm meso patch). The critical step of the whole FSP and cone
meshes is about 5 % below the one-point element's and above L / c with a margin
(tests/test_projectiles.py), so the same step rule serves both.
One-point hourglass: four mode amplitudes q_k = sum_a gamma_ka u_a (3-vectors) on springs of stiffness k
(energy 1/2 k sum_k |q_k|^2, counted as hourglass energy); gamma is orthogonal to all linear
fields, so rigid motions (rotations included) and constant strains excite nothing.
Stable step: V / A_max over the P-wave speed sqrt((lambda + 2 mu) / rho), from the reference
shape (a steel projectile's strains are small), reduced by the safety factor in the integrator.
"""

import numpy as np

from .. import backend
from ..backend import ti
from ..fixed_point import FORCE_UNIT_N, add_part, to_fixed
from ..materials.table import MaterialTable
from .hex_reference import HexGaussPoints, HexReference, hourglass_stiffness, lame


@ti.data_oriented
class Hexahedra:
    """Fields of the solid elements (H = count), nodes numbered in the model's node arrays.

    The block of an elastic meshed projectile. conn (H, 8) node ids; B (H, 8x3) uniform
    gradients, 1/m; gamma (H, 4x8) hourglass vectors; volume (H,) m^3; hg_stiffness (H,) N/m.
    materials: a MaterialTable of law 'elastic_solid' (one row: the projectile's steel);
    wave_speed m/s; min_step s (smallest L / c, from the reference shape); formulation 'full' or
    'one_point'; with 'full', gauss_B (H, 8) of 8x3 Gauss-point gradients, 1/m, and gauss_weight
    (H, 8) m^3, loaded from ``gauss`` (hex_reference.HexGaussPoints of the same elements).
    """

    kind = "hexahedron"

    def __init__(self, conn: np.ndarray, ref: HexReference, solid, hourglass_coefficient: float,
                 formulation: str = "full", gauss: HexGaussPoints | None = None):
        real = backend.real
        self.count = len(conn)
        self.reference = ref
        self.formulation = formulation
        self.materials = MaterialTable([solid])
        lam, mu = lame(solid.E, solid.nu)
        self.wave_speed = float(np.sqrt((lam + 2.0 * mu) / solid.density))
        self.min_step = float(ref.length.min() / self.wave_speed)
        h = self.count
        self.conn = ti.Vector.field(8, ti.i32, shape=h)
        self.B = ti.Matrix.field(8, 3, real, shape=h)
        self.gamma = ti.Matrix.field(4, 8, real, shape=h)
        self.volume = ti.field(real, shape=h)
        self.hg_stiffness = ti.field(real, shape=h)
        backend.load(self.conn, conn.astype(np.int32))
        backend.load(self.B, ref.B)
        backend.load(self.gamma, ref.gamma)
        backend.load(self.volume, ref.volume)
        backend.load(self.hg_stiffness, hourglass_stiffness(hourglass_coefficient, lam + 2.0 * mu, ref))
        if formulation == "full":
            if gauss is None:
                raise ValueError("fully integrated hexahedra need their Gauss points (hex_gauss_points)")
            self.gauss_B = ti.Matrix.field(8, 3, real, shape=(h, 8))
            self.gauss_weight = ti.field(real, shape=(h, 8))
            backend.load(self.gauss_B, gauss.B)
            backend.load(self.gauss_weight, gauss.weight)
        elif formulation != "one_point":
            raise ValueError(f"hexahedron formulation {formulation!r}: allowed 'full', 'one_point'")

    def forces(self, model, state, features, want_energy: int, launches) -> None:
        """Internal forces, energies and the stable step of the solid elements at x^n."""
        if self.formulation == "full":
            hex_forces_full(model, state, self, want_energy)
            launches["hex_forces_full"] += 1
        else:
            hex_forces(model, state, self, want_energy)
            launches["hex_forces"] += 1

    def before_update(self, model, state, features, want_energy: int, launches) -> None:
        """On energy steps: the projectile's centre of mass, velocity and contact force."""
        if want_energy:
            from ..probes import solid_resultants

            solid_resultants(model, state)

    def after_update(self, model, state, features, want_energy: int, launches) -> None:
        """Nothing: the central-difference update moves the solid's nodes."""

    @staticmethod
    def kernels() -> dict:
        return dict(hex_forces=hex_forces, hex_forces_full=hex_forces_full)


@ti.func
def _add_node_force(state: ti.template(), i_node, f):
    if ti.static(state.deterministic):  # settle_forces adds it to node_force_int
        ti.atomic_add(state.fixed.solid_internal[i_node], to_fixed(f, FORCE_UNIT_N))
    else:
        state.node_force_int[i_node] += f


@ti.func
def _clear_solid_forces(model: ti.template(), state: ti.template(), hexes: ti.template()):
    for i_n in range(model.fabric_node_count, model.node_count):
        state.node_force_int[i_n] = ti.Vector([0.0, 0.0, 0.0])  # solid nodes carry no fabric force
    for _ in range(1):
        ti.atomic_min(state.dt_stable[None], hexes.min_step)


@ti.kernel
def hex_forces_full(model: ti.template(), state: ti.template(), hexes: ti.template(), want_energy: ti.i32):
    """Fully integrated: internal forces of the solid elements added to node_force_int; strain
    energy; stable step."""
    _clear_solid_forces(model, state, hexes)
    for i_h in range(hexes.count):
        conn = hexes.conn[i_h]
        u0 = state.node_disp[conn[0]]
        du = ti.Matrix.zero(float, 8, 3)  # node displacements relative to node 0 (f32 digits)
        for a in ti.static(range(8)):
            d = state.node_disp[conn[a]] - u0
            for i in ti.static(range(3)):
                du[a, i] = d[i]
        f = ti.Matrix.zero(float, 8, 3)
        w = 0.0
        for g in range(8):
            B = hexes.gauss_B[i_h, g]
            H = du.transpose() @ B  # H_ij = sum_a du_ai B_aj
            P, w_density = hexes.materials.point_stress(hexes.materials, 0, H)
            weight = hexes.gauss_weight[i_h, g]
            f -= weight * (B @ P.transpose())  # f_ai = -w sum_j P_ij B_aj
            w += weight * w_density
        for a in ti.static(range(8)):
            _add_node_force(state, conn[a], ti.Vector([f[a, 0], f[a, 1], f[a, 2]]))
        if want_energy:
            add_part(state, "part_internal", model.projectile_part, ti.f64(w))


@ti.kernel
def hex_forces(model: ti.template(), state: ti.template(), hexes: ti.template(), want_energy: ti.i32):
    """One-point: internal forces of the solid elements added to node_force_int; energies; stable
    step."""
    _clear_solid_forces(model, state, hexes)
    for i_h in range(hexes.count):
        conn = hexes.conn[i_h]
        B = hexes.B[i_h]
        G = hexes.gamma[i_h]
        u0 = state.node_disp[conn[0]]
        H = ti.Matrix.zero(float, 3, 3)
        Q = ti.Matrix.zero(float, 4, 3)  # hourglass mode amplitudes, one row per mode
        for a in ti.static(range(8)):
            du = state.node_disp[conn[a]] - u0
            for i in ti.static(range(3)):
                for j in ti.static(range(3)):
                    H[i, j] += du[i] * B[a, j]
                for k in ti.static(range(4)):
                    Q[k, i] += G[k, a] * du[i]
        P, w_density = hexes.materials.point_stress(hexes.materials, 0, H)
        vol = hexes.volume[i_h]
        k_hg = hexes.hg_stiffness[i_h]
        for a in ti.static(range(8)):
            b = ti.Vector([B[a, 0], B[a, 1], B[a, 2]])
            f = -vol * (P @ b)
            for k in ti.static(range(4)):
                f -= k_hg * G[k, a] * ti.Vector([Q[k, 0], Q[k, 1], Q[k, 2]])
            _add_node_force(state, conn[a], f)
        if want_energy:
            w = ti.f64(vol * w_density)
            add_part(state, "part_internal", model.projectile_part, w)
            add_part(state, "part_hourglass", model.projectile_part, ti.f64(0.5 * k_hg * (Q * Q).sum()))
