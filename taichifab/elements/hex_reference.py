"""Reference data of one-point hexahedra (numpy only, testable without Taichi).

For each trilinear hexahedron (VTK corner order, :mod:`taichifab.geometry.projectile_mesh`):
the Flanagan-Belytschko uniform gradient B_a = (1/V) int dN_a/dX dV (exact for the element's
volume: sum_a B_a X_a^T = I, sum_a B_a = 0), the volume, the four hourglass vectors gamma_alpha
(orthogonal to every linear field: sum_a gamma_alpha_a = 0 and sum_a gamma_alpha_a X_a = 0, so rigid
motions and constant strains excite no hourglass force), the characteristic length V / A_max for
the stable step, and lumped nodal masses (V rho / 8 per corner).
Reference: Flanagan & Belytschko, IJNME 17 (1981) 679-706; Belytschko, Liu & Moran ch. 8.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry.projectile_mesh import HEX_CORNERS, HEX_FACES

GAUSS = 1.0 / math.sqrt(3.0)
# hourglass base vectors: the products xi eta, eta zeta, zeta xi, xi eta zeta at the corners
HOURGLASS_BASE = np.stack([HEX_CORNERS[:, 0] * HEX_CORNERS[:, 1], HEX_CORNERS[:, 1] * HEX_CORNERS[:, 2],
                           HEX_CORNERS[:, 2] * HEX_CORNERS[:, 0],
                           HEX_CORNERS[:, 0] * HEX_CORNERS[:, 1] * HEX_CORNERS[:, 2]])  # (4, 8)


@dataclass
class HexReference:
    """H hexahedra: B (H, 8, 3) 1/m; gamma (H, 4, 8) -; volume (H,) m^3; length (H,) V / A_max, m."""

    B: np.ndarray
    gamma: np.ndarray
    volume: np.ndarray
    length: np.ndarray


def _shape_gradients(point: np.ndarray) -> np.ndarray:
    """dN_a / dxi_j (8, 3) of the trilinear hexahedron at a natural point (3,)."""
    dn = np.empty((8, 3))
    for d in range(3):
        other = [k for k in range(3) if k != d]
        dn[:, d] = 0.125 * HEX_CORNERS[:, d] * np.prod(1.0 + HEX_CORNERS[:, other] * point[other], axis=1)
    return dn


def hex_reference(nodes: np.ndarray, hexes: np.ndarray) -> HexReference:
    """Reference data of hexahedra ``hexes`` (H, 8) over ``nodes`` (N, 3), m."""
    x = nodes[hexes]  # (H, 8, 3)
    gauss = hex_gauss_points(nodes, hexes)  # int dN_a/dX dV by 2 x 2 x 2 Gauss (exact for the trilinear map)
    volume = gauss.weight.sum(axis=1)
    integral = np.einsum("hg,hgai->hai", gauss.weight, gauss.B)
    B = integral / volume[:, None, None]
    h_dot_x = np.einsum("ka,hai->hki", HOURGLASS_BASE, x)  # (H, 4, 3)
    gamma = 0.125 * (HOURGLASS_BASE[None] - np.einsum("hki,hai->hka", h_dot_x, B))
    faces = x[:, HEX_FACES]  # (H, 6, 4, 3)
    area = 0.5 * np.linalg.norm(np.cross(faces[:, :, 2] - faces[:, :, 0], faces[:, :, 3] - faces[:, :, 1]), axis=2)
    return HexReference(B=B, gamma=gamma, volume=volume, length=volume / area.max(axis=1))


@dataclass
class HexGaussPoints:
    """The 2 x 2 x 2 Gauss points of H hexahedra (fully integrated): B (H, 8, 8, 3) the shape-function
    gradients dN_a/dX at each point (point, node, axis), 1/m; weight (H, 8) the volume each point
    stands for (det J, the Gauss weights being 1), m^3 (they sum to the element's volume)."""

    B: np.ndarray
    weight: np.ndarray


def hex_gauss_points(nodes: np.ndarray, hexes: np.ndarray) -> HexGaussPoints:
    """Gauss-point gradients and weights of hexahedra ``hexes`` (H, 8) over ``nodes`` (N, 3), m.

    At each point sum_a B_a = 0 and sum_a B_a X_a^T = I (the trilinear map is reproduced exactly),
    so a rigid translation is strain free and a linear field has its exact gradient."""
    x = nodes[hexes]
    B = np.empty((len(hexes), 8, 8, 3))
    weight = np.empty((len(hexes), 8))
    for g, gp in enumerate(HEX_CORNERS * GAUSS):
        dn = _shape_gradients(gp)
        jac = np.einsum("hai,aj->hij", x, dn)
        det = np.linalg.det(jac)
        if np.any(det <= 0.0):
            raise ValueError("hexahedron with a non-positive Jacobian (inverted or wrongly ordered nodes)")
        B[:, g] = np.einsum("aj,hji->hai", dn, np.linalg.inv(jac))
        weight[:, g] = det
    return HexGaussPoints(B=B, weight=weight)


def lumped_hex_mass(node_count: int, hexes: np.ndarray, element_mass: np.ndarray) -> np.ndarray:
    """Nodal masses (N,), kg: each element's mass in eight equal parts."""
    mass = np.zeros(node_count)
    np.add.at(mass, hexes.ravel(), np.repeat(element_mass / 8.0, 8))
    return mass


def hourglass_stiffness(coefficient: float, modulus: float, ref: HexReference) -> np.ndarray:
    """Flanagan-Belytschko stiffness hourglass constant per element, N/m.

    k = coefficient * M * V * (sum_ai B_ai^2) / 3 with M = lambda + 2 mu the P-wave modulus: for a
    cube of side L this is 0.5 coefficient M L, so with the default 0.05 the hourglass modes are
    a few percent as stiff as the element's physical modes.
    """
    return coefficient * modulus * ref.volume * np.sum(ref.B * ref.B, axis=(1, 2)) / 3.0


def lame(E: float, nu: float) -> tuple[float, float]:
    """(lambda, mu) from Young's modulus (Pa) and Poisson's ratio."""
    return E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), E / (2.0 * (1.0 + nu))


def svk_forces(u: np.ndarray, B: np.ndarray, volume: float, lam: float, mu: float):
    """Reference one-point St Venant-Kirchhoff internal forces (8, 3), N, and strain energy, J.

    For tests of the Taichi kernel: F = I + sum_a u_a B_a^T, E = (F^T F - I) / 2,
    S = lambda tr(E) I + 2 mu E, force on node a = -V P B_a with P = F S.
    """
    F = np.eye(3) + np.einsum("ai,aj->ij", u, B)
    E = 0.5 * (F.T @ F - np.eye(3))
    S = lam * np.trace(E) * np.eye(3) + 2.0 * mu * E
    P = F @ S
    energy = volume * (0.5 * lam * np.trace(E) ** 2 + mu * np.sum(E * E))
    return -volume * (B @ P.T), energy


def svk_forces_full(u: np.ndarray, B: np.ndarray, weight: np.ndarray, lam: float, mu: float):
    """Reference fully integrated St Venant-Kirchhoff forces (8, 3), N, and strain energy, J, of one
    hexahedron: the one-point formula at each Gauss point (``B`` (8, 8, 3), ``weight`` (8,))."""
    force = np.zeros((8, 3))
    energy = 0.0
    for Bg, wg in zip(B, weight):
        f, w = svk_forces(u, Bg, wg, lam, mu)
        force += f
        energy += w
    return force, energy
