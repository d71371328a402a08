"""Free debris: pieces of fabric cut free of the clamp, removed once nothing else is within their
contact reach (solver.free_debris: remove; numpy only).

A piece of fabric whose live elements no longer join it to a clamped node (outcome.Clearance's
connectivity) flies on its own. Inside the fabric it still matters: a cut yarn woven between
crossing yarns is held by contact and friction, and a piece pushed by the nose carries load. Out
of contact it can only fly away, and a long one can go unstable: its compressed yarn elements
buckle with a growth rate near the time step's, and the central difference pumps energy into
them (docs/failure.md: the .22 FSP near its limit, 3 % of the balance late in the run). So a free
piece is removed at the first output sample at which it is clear:

- **Clear** means no live node of anything else (the rest of the fabric, other pieces, a meshed
  projectile's nodes) lies within :func:`contact_reach` of any of the piece's nodes, and its nodes
  are outside the analytic projectile's bounding sphere grown by the same reach. The reach is the
  largest contact thickness of a pair (twice the largest nodal half thickness) plus the longest
  diagonal of any segment (fabric quad or projectile face), times :data:`REACH_FACTOR`: a point
  of a segment is within a diagonal of each of its nodes, so nodes that far apart leave every
  node-to-segment and edge pair of the two beyond its contact thickness, with room for stretch.
- **Removed** means its live elements are flagged (state.quad_removal) and fail at the next step
  through the one erosion kernel: their strain energy and their orphaned nodes' kinetic energy go
  to the eroded account, so the energy balance still closes, and their fail times are set like
  any eroded element's (the damage maps show the piece gone).

The check runs at output samples only, on the host, while free pieces exist: the connectivity is
already recomputed there after each erosion (outcome.Clearance), and the positions are read only
then. A removal happens at most once per piece; the record (pieces, elements, mass, kinetic energy
at removal) goes to the run's summary.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

REACH_FACTOR = 1.5
"""-. How much farther than the contact can reach (a pair's thickness plus a segment's diagonal) a
free piece must be from everything else to be removed: room for stretched elements."""


def longest_diagonal(conn: np.ndarray, positions: np.ndarray) -> float:
    """The longest diagonal of the quads ``conn`` (E, 4) (a triangle's corner 3 = corner 2: its
    longest edge is among them) at ``positions`` (N, 3), m; 0 for none."""
    if len(conn) == 0:
        return 0.0
    x = positions[conn]
    pairs = ((0, 2), (1, 3), (0, 1), (1, 2), (2, 3), (3, 0))
    return float(max(np.linalg.norm(x[:, a] - x[:, b], axis=1).max() for a, b in pairs))


def contact_reach(quad_conn: np.ndarray, solid_faces: np.ndarray, node_ref: np.ndarray,
                  node_half_thickness: np.ndarray) -> float:
    """m: how far apart two bodies' nodes must be for no contact pair between them to act, with
    :data:`REACH_FACTOR`'s room (the module's rule)."""
    faces = np.asarray(solid_faces, dtype=np.int64).reshape(-1, 4)
    diagonal = max(longest_diagonal(np.asarray(quad_conn), node_ref), longest_diagonal(faces, node_ref))
    return REACH_FACTOR * (2.0 * float(np.max(node_half_thickness, initial=0.0)) + diagonal)


@dataclass
class Removed:
    """What was removed so far: pieces, elements, fabric mass, kg, and the pieces' kinetic energy at
    their removal sample, J; first and last removal times, s (NaN: none)."""

    pieces: int = 0
    elements: int = 0
    mass_kg: float = 0.0
    kinetic_J: float = 0.0
    first_time_s: float = float("nan")
    last_time_s: float = float("nan")

    def summary(self) -> dict:
        """The record in microseconds and grams, the times None when nothing was removed (a NaN
        would not be JSON, and a summary holding one is not equal to itself once read back)."""
        none = self.pieces == 0
        return dict(pieces=self.pieces, elements=self.elements, mass_g=self.mass_kg * 1e3,
                    kinetic_J=self.kinetic_J, first_time_us=None if none else self.first_time_s * 1e6,
                    last_time_us=None if none else self.last_time_s * 1e6)


def clear_pieces(pieces: list[np.ndarray], piece_nodes: list[np.ndarray], position: np.ndarray, live: np.ndarray,
                 reach: float, sphere: tuple[np.ndarray, float] | None = None) -> list[int]:
    """Indices of the ``pieces`` that are clear (the module's rule).

    piece_nodes[i] (n_i,) the node ids of piece i; position (N, 3) every node's current position,
    m; live (N,) bool, the nodes still in the model (fabric and projectile); reach m; sphere: the
    analytic projectile's (centre (3,), bounding radius), m, or None for a meshed (its nodes are
    in ``position``) or absent one.
    """
    from scipy.spatial import cKDTree

    clear = []
    for i, nodes in enumerate(piece_nodes):
        x = position[nodes]
        if sphere is not None and np.min(np.linalg.norm(x - sphere[0], axis=1)) <= sphere[1] + reach:
            continue
        lo, hi = x.min(axis=0) - reach, x.max(axis=0) + reach
        others = live.copy()
        others[nodes] = False
        near = np.flatnonzero(others & np.all((position >= lo) & (position <= hi), axis=1))
        if near.size and np.isfinite(cKDTree(x).query(position[near], distance_upper_bound=reach)[0]).any():
            continue
        clear.append(i)
    return clear


class FreeDebris:
    """Finds the free pieces at an output sample and removes the clear ones (the module's rule).

    model, state: the run's; clearance: its outcome.Clearance (the clamp connectivity); shape: the
    projectile's radius, front_extent and rear_extent, m (the analytic one's bounding sphere).
    """

    def __init__(self, model, state, clearance, shape):
        self.model, self.state, self.clearance = model, state, clearance
        self.reach = contact_reach(model.mesh.quad_conn, model.solid_faces, model.node_ref_np,
                                   model.node_half_thickness_np)
        analytic = model.features.projectile_kind == "analytic_rigid"
        self._bounding_radius = (float(np.hypot(shape.radius, max(shape.front_extent, shape.rear_extent)))
                                 if analytic else None)
        self.removed = Removed()
        self._eroded_seen = 0  # elements eroded at the last look
        self._pieces_seen = False  # free pieces were found at the last look

    def observe(self, t: float, eroded_count: int) -> int:
        """At the output sample at time t, s, with ``eroded_count`` elements eroded so far: flag the
        clear free pieces' live elements for removal at the next step; returns how many pieces
        were flagged. Nothing is read from the device until an element has eroded, nor while no
        free piece was found and nothing eroded since; the live elements are the connectivity's
        the recorder refreshed at this sample after an erosion (outcome.Clearance)."""
        from .. import backend

        if eroded_count == 0 or (eroded_count == self._eroded_seen and not self._pieces_seen):
            return 0
        self._eroded_seen = eroded_count
        m, s = self.model, self.state
        pieces = self.clearance.free_pieces()  # the connectivity the recorder took at this sample
        self._pieces_seen = bool(pieces)
        if not pieces:
            return 0
        conn = m.mesh.quad_conn
        piece_nodes = [np.unique(conn[q]) for q in pieces]
        position = m.node_ref_np + s.node_disp.to_numpy().astype(np.float64)
        live = s.node_alive.to_numpy().astype(bool)
        sphere = None
        if self._bounding_radius is not None:
            sphere = (np.asarray(s.projectile_pos.to_numpy(), dtype=np.float64), self._bounding_radius)
        clear = clear_pieces(pieces, piece_nodes, position, live, self.reach, sphere)
        if not clear:
            return 0
        flags = s.quad_removal.to_numpy()
        mass = m.node_mass.to_numpy().astype(np.float64)
        velocity = s.node_vel.to_numpy().astype(np.float64)
        for i in clear:
            flags[pieces[i]] = 1
            nodes = piece_nodes[i]
            r = self.removed
            r.pieces += 1
            r.elements += len(pieces[i])
            r.mass_kg += float(mass[nodes].sum())
            r.kinetic_J += float(0.5 * (mass[nodes] * np.einsum("ij,ij->i", velocity[nodes], velocity[nodes])).sum())
            r.first_time_s = t if np.isnan(r.first_time_s) else r.first_time_s
            r.last_time_s = t
        backend.load(s.quad_removal, flags)
        return len(clear)
