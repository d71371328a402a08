"""Bending hinges between neighbouring quads (numpy only): topology and rest state.

A hinge is an interior edge shared by two quads. Its energy W = k (1 - cos(theta - theta0)),
with theta the signed angle between the two quads' normals about the edge, is the discrete
bending energy of a rotation-free shell (Grinspun et al., "Discrete shells", 2003; Onate's
rotation-free shell family); for small angles W = k (theta - theta0)^2 / 2 with
k = D L / d: D = E t^3 / 12 the plate bending stiffness per width for the modulus that bends
across this edge, L the edge length, d the distance between the two quad centres. The rest angle
theta0 keeps the crimp stress-free.
"""

from dataclasses import dataclass

import numpy as np


@dataclass
class HingeReference:
    """H hinges. quads (H, 2) the two quads; edge (H, 2) the shared nodes (in quad 0's order);
    stiffness (H,) k, N m; rest_angle (H,) theta0, rad."""

    quads: np.ndarray
    edge: np.ndarray
    stiffness: np.ndarray
    rest_angle: np.ndarray


def _normals(x):
    n = np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 1])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def signed_angle(n1, n2, edge_dir):
    """Angle from n1 to n2 about edge_dir, rad (the kernel's definition)."""
    return np.arctan2(np.sum(np.cross(n1, n2) * edge_dir, axis=1), np.sum(n1 * n2, axis=1))


def build_hinges(node_position: np.ndarray, conn: np.ndarray, quad_axis: np.ndarray,
                 quad_moduli: np.ndarray, node_thickness: np.ndarray, same_group: np.ndarray | None = None,
                 scale: float = 1.0, quad_bending_t3: np.ndarray | None = None) -> HingeReference:
    """Hinges over every edge shared by two quads (of the same group, when groups are given).

    quad_moduli: (E, 2) modulus along material axis 1 and 2, Pa: an edge across axis 1 (the
    quads line up along axis 1) bends with E1, an edge along axis 1 with E2. node_thickness:
    (N,) m; the hinge thickness is the mean of its two edge nodes. quad_bending_t3: (E,) m^3 or
    None: where finite, an edge across axis 1 (a yarn bending along its length) takes t^3 as the
    mean of its two quads' values instead (the section's own mean t^3 over the strip, so the
    hinges of a strip sum to the section's E I). scale multiplies k.
    """
    e = len(conn)
    edges = np.stack([conn[:, [0, 1]], conn[:, [1, 2]], conn[:, [2, 3]], conn[:, [3, 0]]], axis=1)  # (E, 4, 2)
    key = np.sort(edges, axis=2).reshape(-1, 2)
    owner = np.repeat(np.arange(e), 4)
    order = np.lexsort((key[:, 1], key[:, 0]))
    key, owner_sorted = key[order], owner[order]
    same = np.all(key[1:] == key[:-1], axis=1)
    first = np.flatnonzero(same)
    qa, qb = owner_sorted[first], owner_sorted[first + 1]
    if same_group is not None:
        keep = same_group[qa] == same_group[qb]
        first, qa, qb = first[keep], qa[keep], qb[keep]
    edge_nodes = edges.reshape(-1, 2)[order][first]  # as ordered in one of the quads
    x = node_position
    xa, xb = x[conn[qa]], x[conn[qb]]
    ca, cb = xa.mean(axis=1), xb.mean(axis=1)
    edge_vec = x[edge_nodes[:, 1]] - x[edge_nodes[:, 0]]
    length = np.linalg.norm(edge_vec, axis=1)
    d = np.linalg.norm(cb - ca, axis=1)
    axis3 = np.column_stack([quad_axis[qa], np.zeros(len(qa))])
    across_axis1 = np.abs(np.sum(axis3 * (edge_vec / length[:, None]), axis=1)) < 0.5
    modulus = np.where(across_axis1, quad_moduli[qa, 0], quad_moduli[qa, 1])
    t3 = node_thickness[edge_nodes].mean(axis=1) ** 3
    if quad_bending_t3 is not None:
        strip_t3 = 0.5 * (quad_bending_t3[qa] + quad_bending_t3[qb])
        use = across_axis1 & np.isfinite(strip_t3)
        t3[use] = strip_t3[use]
    stiffness = scale * modulus * t3 / 12.0 * length / d
    rest = signed_angle(_normals(xa), _normals(xb), edge_vec / length[:, None])
    return HingeReference(quads=np.column_stack([qa, qb]).astype(np.int32), edge=edge_nodes.astype(np.int32),
                          stiffness=stiffness, rest_angle=rest)


def hinge_plan(mesh, materials: list, quad_material: np.ndarray, bending_thickness: np.ndarray,
               scale: float) -> HingeReference:
    """The bending hinges of a FabricMesh: over the edges shared by two quads of one yarn (of
    one ply when the mesh has no yarns); the membrane elements of a multi-scale ply carry none.
    materials: MembraneProps (Pa); bending_thickness (N,) m; scale multiplies every stiffness."""
    moduli = np.array([[materials[m].E11, materials[m].E22] for m in quad_material])
    group = mesh.quad_yarn if mesh.quad_yarn is not None else mesh.quad_ply
    same_group = group.astype(np.int64) * 1000 + mesh.quad_ply
    if mesh.quad_yarn is not None:
        membrane = mesh.quad_yarn < 0
        same_group[membrane] = -1 - np.flatnonzero(membrane)
    return build_hinges(mesh.node_position, mesh.quad_conn, mesh.quad_axis, moduli, bending_thickness,
                        same_group=same_group, scale=scale, quad_bending_t3=mesh.quad_bending_t3)


def angle_gradients(ref: HingeReference, conn: np.ndarray, position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(nodes (H, 8), g (H, 8, 3)): the nodes of each hinge (its two quads' corners) and the
    gradient of its angle theta with respect to each, rad/m, at ``position`` (N, 3) m: central
    differences of the kernel's definition (diagonal normals, signed about the edge; an edge node
    appears twice, each entry its share)."""
    nodes = np.concatenate([conn[ref.quads[:, 0]], conn[ref.quads[:, 1]]], axis=1)
    x0 = position[nodes]
    edge = position[ref.edge[:, 1]] - position[ref.edge[:, 0]]
    length = np.linalg.norm(edge, axis=1)
    edge_dir = edge / length[:, None]
    step = 1e-6 * length  # m: central differences, far above f64 rounding of the angle
    g = np.zeros(x0.shape)
    for a in range(8):
        for c in range(3):
            plus, minus = x0.copy(), x0.copy()
            plus[:, a, c] += step
            minus[:, a, c] -= step
            g[:, a, c] = (signed_angle(_normals(plus[:, :4]), _normals(plus[:, 4:]), edge_dir)
                          - signed_angle(_normals(minus[:, :4]), _normals(minus[:, 4:]), edge_dir)) / (2 * step)
    return nodes, g


def bending_frequency(ref: HingeReference, conn: np.ndarray, position: np.ndarray, mass: np.ndarray,
                      iterations: int = 100) -> float:
    """Highest natural frequency of the hinges alone, rad/s, at ``position`` (N, 3) m with the
    lumped ``mass`` (N,) kg: the largest eigenvalue of M^-1/2 K M^-1/2, K = sum_h k_h g_h g_h^T
    (the hinge stiffness at its rest angle, W = k (theta - theta0)^2 / 2), by power iteration
    (a Rayleigh quotient: from below, within a few per cent after 100 iterations on the meshes
    here). Hinges sharing nodes add: it is above every single hinge's k |g|^2 / m. Zero without hinges."""
    if len(ref.stiffness) == 0:
        return 0.0
    nodes, g = angle_gradients(ref, conn, position)
    n = len(mass)
    inv_sqrt_m = np.where(mass > 0, 1.0 / np.sqrt(np.where(mass > 0, mass, 1.0)), 0.0)
    flat = nodes.ravel()

    def apply(v):  # M^-1/2 K M^-1/2 v, v (N, 3)
        y = (v * inv_sqrt_m[:, None])[nodes]  # (H, 8, 3)
        s = ref.stiffness * np.einsum("hac,hac->h", g, y)
        contrib = (s[:, None, None] * g).reshape(-1, 3)
        out = np.stack([np.bincount(flat, weights=contrib[:, c], minlength=n) for c in range(3)], axis=1)
        return out * inv_sqrt_m[:, None]

    v = np.random.default_rng(0).standard_normal((n, 3))
    v /= np.linalg.norm(v)
    lam = 0.0
    for _ in range(iterations):
        w = apply(v)
        lam = float(np.sum(w * v))
        norm = np.linalg.norm(w)
        if norm == 0.0:
            return 0.0
        v = w / norm
    return float(np.sqrt(max(lam, 0.0)))
