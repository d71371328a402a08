"""Hexahedral projectile meshes (numpy only): FSP, RCC, conical and spherical noses, the sphere.

Bodies of revolution (and the chisel-nosed FSP) are a butterfly mesh of the disc (a square core
and a ring of quads out to the circle) swept from the rear face to the nose: every column of
nodes at (x, y) runs from z_rear(x, y) to z_front(x, y), so the nose shape is the top surface and
no element degenerates at a rim. The sphere is a cubed sphere (concentric cube shells mapped to
concentric spheres). The axis is z, the nose points to +z, the rear face sits at z = 0 (sphere:
centre at the origin).

Mass: the geometry is fixed and the density is set so the mesh has exactly the target mass (the
reference projectile study's convention); volumes and inertia come from 2 x 2 x 2 Gauss
quadrature of the trilinear hexahedra, exact for their volume.

Default dimensions (documented choices, all parameters):
- .22 FSP (17 grain, 1.10 g): diameter 5.46 mm (the MIL-DTL-46593 range is 5.46-5.59 mm),
  length 6.35 mm, two bevels at 35 degrees to the flat end face leaving a 1.27 mm land across
  the diameter (a land of 0.05 in is the common drawing value).
- RCC: length = diameter, 0.2 mm edge fillets front and rear.
- conical: a 45 degree half-angle cone on a cylinder, overall length = 1.5 diameters.
- spherical: a hemisphere on a cylinder, overall length = 1.5 diameters.
- calibres: .22 = 5.58 mm, .30 = 7.62 mm; all the study projectiles 1.1 g.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

GAUSS = 1.0 / math.sqrt(3.0)
# VTK hexahedron corner order: bottom face counter-clockwise, then the top face
HEX_CORNERS = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                        [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], dtype=float)
HEX_FACES = np.array([[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]])


@dataclass
class HexMesh:
    """nodes (N, 3) m; hexes (H, 8) node ids in VTK order."""

    nodes: np.ndarray
    hexes: np.ndarray

    def _gauss(self):
        """det J (H, 8) and the Gauss points' positions (H, 8, 3)."""
        x = self.nodes[self.hexes]  # (H, 8, 3)
        dets, points = [], []
        for gp in HEX_CORNERS * GAUSS:
            n = 0.125 * np.prod(1.0 + HEX_CORNERS * gp, axis=1)  # (8,)
            dn = np.empty((8, 3))
            for d in range(3):
                other = [k for k in range(3) if k != d]
                dn[:, d] = 0.125 * HEX_CORNERS[:, d] * np.prod(1.0 + HEX_CORNERS[:, other] * gp[other], axis=1)
            jac = np.einsum("hai,aj->hij", x, dn)
            dets.append(np.linalg.det(jac))
            points.append(np.einsum("a,hai->hi", n, x))
        return np.stack(dets, axis=1), np.stack(points, axis=1)

    def element_volumes(self) -> np.ndarray:
        """Volume of each hexahedron, m^3 (its Jacobians must all be positive)."""
        det, _ = self._gauss()
        return det.sum(axis=1)

    def min_jacobian(self) -> float:
        det, _ = self._gauss()
        return float(det.min())

    def volume(self) -> float:
        return float(self.element_volumes().sum())

    def mass_properties(self, density: float):
        """(mass kg, centre of mass (3,) m, inertia tensor about it (3, 3) kg m^2)."""
        det, pts = self._gauss()
        w = density * det  # mass weight of each Gauss point
        mass = float(w.sum())
        centre = np.einsum("hg,hgi->i", w, pts) / mass
        r = pts - centre
        r2 = np.sum(r * r, axis=2)
        inertia = (np.einsum("hg,hg->", w, r2) * np.eye(3) - np.einsum("hg,hgi,hgj->ij", w, r, r))
        return mass, centre, inertia

    def boundary_faces(self) -> np.ndarray:
        """(F, 4) node ids of the faces used by one element only, outward normals."""
        faces = self.hexes[:, HEX_FACES].reshape(-1, 4)
        key = np.sort(faces, axis=1)
        _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
        return faces[counts[inverse.ravel()] == 1]

    def is_watertight(self) -> bool:
        """Every edge of the boundary surface is shared by exactly two boundary faces."""
        faces = self.boundary_faces()
        edges = np.sort(np.stack([faces, np.roll(faces, -1, axis=1)], axis=2).reshape(-1, 2), axis=1)
        _, counts = np.unique(edges, axis=0, return_counts=True)
        return bool(np.all(counts == 2))


def disc_mesh(radius: float, n_core: int, n_ring: int):
    """Butterfly quad mesh of a disc: (nodes (M, 2), quads (Q, 4) counter-clockwise)."""
    a = 0.5 * radius
    g = np.linspace(-a, a, n_core + 1)
    X, Y = np.meshgrid(g, g, indexing="xy")
    nodes = [np.column_stack([X.ravel(), Y.ravel()])]
    i, j = np.meshgrid(np.arange(n_core), np.arange(n_core), indexing="xy")
    n0 = (j * (n_core + 1) + i).ravel()
    quads = [np.column_stack([n0, n0 + 1, n0 + n_core + 2, n0 + n_core + 1])]
    # the square's perimeter, counter-clockwise from (-a, -a)
    idx = lambda ii, jj: jj * (n_core + 1) + ii  # noqa: E731
    perim = ([idx(k, 0) for k in range(n_core)] + [idx(n_core, k) for k in range(n_core)]
             + [idx(n_core - k, n_core) for k in range(n_core)] + [idx(0, n_core - k) for k in range(n_core)])
    perim = np.array(perim)
    square = nodes[0][perim]
    angle = np.arctan2(square[:, 1], square[:, 0])
    circle = radius * np.column_stack([np.cos(angle), np.sin(angle)])
    previous = perim
    count = nodes[0].shape[0]
    for layer in range(1, n_ring + 1):
        t = layer / n_ring
        ring = (1.0 - t) * square + t * circle
        ids = count + np.arange(len(perim))
        nodes.append(ring)
        count += len(perim)
        nxt = np.roll(np.arange(len(perim)), -1)
        quads.append(np.column_stack([previous, ids, ids[nxt], previous[nxt]]))  # counter-clockwise
        previous = ids
    return np.concatenate(nodes), np.concatenate(quads).astype(np.int64)


def sweep(section_nodes: np.ndarray, section_quads: np.ndarray, z_rear, z_front, n_axial: int) -> HexMesh:
    """Sweep a 2-D quad mesh along z: node columns from z_rear(x, y) to z_front(x, y)."""
    xy = section_nodes
    lo = z_rear(xy[:, 0], xy[:, 1])
    hi = z_front(xy[:, 0], xy[:, 1])
    if np.any(hi <= lo):
        raise ValueError("the front surface must lie ahead of the rear surface everywhere")
    m = len(xy)
    levels = []
    for k in range(n_axial + 1):
        s = k / n_axial
        levels.append(np.column_stack([xy, lo + s * (hi - lo)]))
    nodes = np.concatenate(levels)
    hexes = []
    for k in range(n_axial):
        b = section_quads + k * m
        hexes.append(np.concatenate([b, b + m], axis=1))
    return HexMesh(nodes, np.concatenate(hexes).astype(np.int64))


def _radius(x, y):
    return np.hypot(x, y)


def rcc_mesh(diameter: float, length: float, fillet: float, n_core: int = 4, n_ring: int = 3, n_axial: int = 8):
    r = 0.5 * diameter

    def drop(x, y):
        rho = np.minimum(_radius(x, y), r)
        inner = r - fillet
        over = np.clip(rho - inner, 0.0, fillet)
        return fillet - np.sqrt(np.maximum(fillet * fillet - over * over, 0.0)) if fillet > 0 else 0.0 * rho

    nodes, quads = disc_mesh(r, n_core, n_ring)
    return sweep(nodes, quads, lambda x, y: drop(x, y), lambda x, y: length - drop(x, y), n_axial)


def conical_mesh(diameter: float, length: float, half_angle_deg: float = 45.0, n_core: int = 4, n_ring: int = 3,
                 n_axial: int = 10):
    r = 0.5 * diameter
    nose = r / math.tan(math.radians(half_angle_deg))
    body = length - nose
    if body <= 0:
        raise ValueError("the cone is longer than the projectile")
    nodes, quads = disc_mesh(r, n_core, n_ring)
    return sweep(nodes, quads, lambda x, y: 0.0 * x,
                 lambda x, y: body + np.maximum(r - _radius(x, y), 0.0) * (nose / r), n_axial)


def spherical_mesh(diameter: float, length: float, n_core: int = 4, n_ring: int = 3, n_axial: int = 10):
    r = 0.5 * diameter
    body = length - r
    if body <= 0:
        raise ValueError("the hemisphere is longer than the projectile")
    nodes, quads = disc_mesh(r, n_core, n_ring)
    return sweep(nodes, quads, lambda x, y: 0.0 * x,
                 lambda x, y: body + np.sqrt(np.maximum(r * r - _radius(x, y) ** 2, 0.0)), n_axial)


def fsp_mesh(diameter: float = 5.46e-3, length: float = 6.35e-3, bevel_deg: float = 35.0, land: float = 1.27e-3,
             n_core: int = 4, n_ring: int = 3, n_axial: int = 10):
    """The chisel-nosed fragment-simulating projectile: the land across the diameter along y."""
    r = 0.5 * diameter
    slope = math.tan(math.radians(bevel_deg))
    if (r - 0.5 * land) * slope >= length:
        raise ValueError("the bevels cut through the whole projectile")
    nodes, quads = disc_mesh(r, n_core, n_ring)
    return sweep(nodes, quads, lambda x, y: 0.0 * x,
                 lambda x, y: length - np.maximum(np.abs(x) - 0.5 * land, 0.0) * slope, n_axial)


def sphere_mesh(diameter: float, n: int = 4) -> HexMesh:
    """Cubed sphere: each concentric cube shell of a (2n)^3 grid mapped onto a sphere."""
    r = 0.5 * diameter
    g = np.linspace(-1.0, 1.0, 2 * n + 1)
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    p = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    shell = np.max(np.abs(p), axis=1)
    q = np.where(shell[:, None] > 0, p / np.where(shell > 0, shell, 1.0)[:, None], 0.0)  # on the unit cube
    x, y, z = q.T  # cube-to-sphere map that spreads the nodes evenly over the sphere
    s = np.column_stack([x * np.sqrt(1 - y * y / 2 - z * z / 2 + y * y * z * z / 3),
                         y * np.sqrt(1 - z * z / 2 - x * x / 2 + z * z * x * x / 3),
                         z * np.sqrt(1 - x * x / 2 - y * y / 2 + x * x * y * y / 3)])
    # the inner half stays a cube of half-size r / (2 sqrt 3) (a well-shaped core); the outer
    # shells blend linearly into spheres, the outermost being the sphere of radius r
    blend = np.clip(2.0 * shell - 1.0, 0.0, 1.0)[:, None]
    nodes = r * shell[:, None] * ((1.0 - blend) * q / math.sqrt(3.0) + blend * s)
    m = 2 * n + 1
    idx = lambda i, j, k: (i * m + j) * m + k  # noqa: E731
    i, j, k = np.meshgrid(np.arange(2 * n), np.arange(2 * n), np.arange(2 * n), indexing="ij")
    i, j, k = i.ravel(), j.ravel(), k.ravel()
    hexes = np.column_stack([idx(i, j, k), idx(i + 1, j, k), idx(i + 1, j + 1, k), idx(i, j + 1, k),
                             idx(i, j, k + 1), idx(i + 1, j, k + 1), idx(i + 1, j + 1, k + 1), idx(i, j + 1, k + 1)])
    return HexMesh(nodes, hexes.astype(np.int64))


def calibrated_density(mesh: HexMesh, mass: float) -> float:
    """Density (kg/m^3) that gives the mesh exactly ``mass`` (kg)."""
    return mass / mesh.volume()


CALIBER_M = {".22": 5.58e-3, ".30": 7.62e-3}
STUDY_MASS_KG = 1.1e-3


def standard_projectiles(refine: int = 1) -> dict:
    """The seven projectiles of the reference studies: name -> (HexMesh, target mass kg).

    refine multiplies the element counts (1 = the cheap default, a few hundred hexahedra).
    """
    n_core, n_ring, n_axial = 4 * refine, 3 * refine, 10 * refine
    out = {"sphere": (sphere_mesh(5.56e-3, n=4 * refine), 0.692e-3),
           "fsp_.22": (fsp_mesh(n_core=n_core, n_ring=n_ring, n_axial=n_axial), STUDY_MASS_KG)}
    for cal, d in CALIBER_M.items():
        out[f"rcc_{cal}"] = (rcc_mesh(d, d, 0.2e-3, n_core, n_ring, n_axial), STUDY_MASS_KG)
        out[f"conical_{cal}"] = (conical_mesh(d, 1.5 * d, 45.0, n_core, n_ring, n_axial), STUDY_MASS_KG)
        out[f"spherical_{cal}"] = (spherical_mesh(d, 1.5 * d, n_core, n_ring, n_axial), STUDY_MASS_KG)
    return out
