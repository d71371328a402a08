"""Run outcome: every perforation / rebound / end-of-run rule and its thresholds (numpy only).

Perforated = for :data:`CONTACT_FREE_WINDOW_S`, no live fabric still attached to the clamp has
been in the projectile's way (inside its footprint, ahead of its rear, not outrunning it; see
:class:`Clearance`), so it no longer touches anything that can stop it; debris it pushes along
(yarn pieces broken free on all sides) does not count. Residual velocity = the projectile's
velocity along its initial velocity direction then (the shot line: +z at normal incidence; at
an obliquity the same direction, so an unobstructed shot keeps its impact speed), m/s. A stopped
projectile has a residual velocity <= 0. "In contact" is the projectile's own contact with the
fabric (state.projectile_contacts), never the fabric's contact with itself, so a meso or
multi-ply rebound is decided while yarns and plies still touch each other.

Rebounded = moving back (against the initial velocity) and out of contact for :data:`CONTACT_FREE_WINDOW_S`; at the end
time, also moving back faster than :data:`REBOUND_SPEED_M_S` while still touching the fabric
that springs back with it. In contact at end = the end time came while the projectile still
moves into the fabric (the run was too short to tell); resting = in contact, not moving on.

A ply is perforated (its time in :func:`perforation_times`) at the first output sample, after the
first contact, at which none of its load paths lies ahead of the nose under the projectile
(:meth:`Clearance.measure`): attached fabric of unbroken yarns (:func:`broken_yarns_per_ply`), or
of the membrane.

The "in the projectile's way" test runs in two places with the constants of this module: the
Taichi kernel ``probes.fabric_probe`` counts candidate nodes at every output sample (cheap, on
the device; it cannot tell attached fabric from debris), and :class:`Clearance` repeats it on the
host with the clamp connectivity, only while the kernel finds any.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from ..geometry.mesh import BoundaryKind

CONTACT_FREE_WINDOW_S = 2.0e-6
"""s. How long the projectile must have been clear before the impact counts as over: no attached
fabric in its way (perforated), or no contact while moving back (rebounded). A window rather
than one sample so that a projectile that loses touch with the fabric only for a moment (the
fabric catching up with it, a contact bounce) is not decided; four samples at the default
solver.output_interval_us of 0.5 us."""

REBOUND_SPEED_M_S = 1.0
"""m/s. At the end time, a projectile moving back (-z) faster than this while still touching the
springing-back fabric counts as rebounded rather than resting."""

OUTRUN_ABS_M_S = 5.0
"""m/s. Fabric counts as outrunning the projectile (flung debris, which cannot stop it) only when
faster along +z than the projectile by OUTRUN_ABS_M_S + OUTRUN_REL x its speed; fabric carried on
a flat nose moves at the projectile's speed, give or take the contact's bounce, and still counts."""

OUTRUN_REL = 0.05
"""Fraction of the projectile's speed added to :data:`OUTRUN_ABS_M_S` (see there)."""

FOOTPRINT_MARGIN_M = 1.0e-3
"""m. The footprint in which fabric is "in the projectile's way" reaches this far beyond the
projectile's radius about the shot line through its centre: fabric sliding off the side of the
nose is still held against it."""


class Outcome(str, Enum):
    PERFORATED = "perforated"
    REBOUNDED = "rebounded"
    IN_CONTACT_AT_END = "in_contact_at_end"  # end time reached while still pushing the fabric
    RESTING = "resting"  # end time reached in contact, hardly moving


@dataclass
class OutcomeTracker:
    """Watches the projectile at output cadence and decides when the impact is over.

    window: how long no attached fabric may have been in the way (perforation), or the contact
    been absent while moving back (rebound), s; moving_back: speed back (against the initial
    velocity) above which a projectile still touching the springing-back fabric at the end time
    counts as rebounded, m/s. decision_time s and residual_velocity m/s (along the initial
    velocity direction) are set once decided.
    """

    window: float = CONTACT_FREE_WINDOW_S
    moving_back: float = REBOUND_SPEED_M_S
    last_contact_time: float = 0.0
    last_blocked_time: float = 0.0
    touched: bool = False
    decided: Outcome | None = None
    decision_time: float | None = None
    residual_velocity: float | None = None
    notes: list[str] = field(default_factory=list)

    def update(self, time: float, in_contact: bool, velocity_along: float,
               blocking_nodes: int) -> Outcome | None:
        """Feed one output sample (time s; in_contact: the projectile touched the fabric since the
        previous sample; velocity_along m/s along the initial velocity direction; blocking_nodes:
        attached fabric nodes in the way); return the outcome once it is decided."""
        if self.decided is not None:
            return self.decided
        if blocking_nodes > 0:
            self.last_blocked_time = time
        if in_contact:
            self.last_contact_time = time
            self.touched = True
        if not self.touched:
            return None
        if (blocking_nodes == 0 and velocity_along > 0.0 and time - self.last_blocked_time >= self.window):
            return self._decide(Outcome.PERFORATED, time, velocity_along)
        if velocity_along < 0.0 and not in_contact and time - self.last_contact_time >= self.window:
            return self._decide(Outcome.REBOUNDED, time, velocity_along)
        return None

    def finish(self, time: float, in_contact: bool, velocity_along: float, blocking_nodes: int) -> Outcome:
        """Classify at the end time when no earlier decision was made."""
        if self.decided is not None:
            return self.decided
        if velocity_along > 0.0 and blocking_nodes == 0 and self.touched:
            self.notes.append("perforation decided at the end time, before the contact-free window closed")
            return self._decide(Outcome.PERFORATED, time, velocity_along)
        if velocity_along < 0.0 and (not in_contact or velocity_along < -self.moving_back):
            return self._decide(Outcome.REBOUNDED, time, velocity_along)
        if velocity_along <= 0.0:
            return self._decide(Outcome.RESTING, time, velocity_along)
        self.notes.append("end time reached while the projectile still moves into the fabric: "
                          "raise solver.end_time_us for a final answer")
        return self._decide(Outcome.IN_CONTACT_AT_END, time, velocity_along)

    def _decide(self, outcome: Outcome, time: float, velocity_along: float) -> Outcome:
        self.decided = outcome
        self.decision_time = time
        self.residual_velocity = velocity_along
        return outcome


class Clearance:
    """Which fabric can still stop the projectile, per ply: the host side of the footprint test.

    Connectivity through live elements only (contact does not hold fabric together), from
    scipy's connected components; recomputed only when an element has eroded since.
    """

    def __init__(self, mesh, fabric_node_count: int, ply_count: int):
        self.mesh = mesh
        self.node_count = fabric_node_count
        self.ply_count = ply_count
        self._components_alive: int | None = None  # live element count the connectivity is of
        self._attached = np.ones(fabric_node_count, dtype=bool)  # connected to the clamp
        self._load_path = np.ones(fabric_node_count, dtype=bool)  # attached, on an intact yarn
        self._label = np.zeros(fabric_node_count, dtype=np.int64)  # connected component of each node
        self._has_clamp = False
        self._quad_alive: np.ndarray | None = None  # the live elements the connectivity is of

    def measure(self, quad_alive: np.ndarray, node_alive: np.ndarray, node_x: np.ndarray, node_vz: np.ndarray,
                centre: np.ndarray, v_proj: float, shape) -> tuple[np.ndarray, np.ndarray]:
        """(in_way, ahead): node counts per ply (int64, (plies,)).

        quad_alive (E,) bool; node_alive (N,) bool, node_x (N, 3) current positions, m, and
        node_vz (N,) velocities along +z, m/s, of the fabric nodes; centre (3,) m and v_proj m/s
        (along +z) of the projectile; shape: its radius, front_extent, rear_extent, m.
        in_way: live attached nodes in the footprint (radius + FOOTPRINT_MARGIN_M), ahead of the
        projectile's rear and not outrunning it; ahead: live nodes on a load path (attached, of
        an unbroken yarn or the membrane) under the projectile (radius) ahead of its nose.
        """
        self._update_connectivity(quad_alive)
        mesh = self.mesh
        v_out = v_proj + OUTRUN_ABS_M_S + OUTRUN_REL * abs(v_proj)
        reach = shape.radius + FOOTPRINT_MARGIN_M
        live = node_alive & (mesh.node_boundary != BoundaryKind.FIXED)
        lateral = np.hypot(node_x[:, 0] - centre[0], node_x[:, 1] - centre[1])
        in_way = (live & self._attached & (lateral < reach) & (node_x[:, 2] > centre[2] - shape.rear_extent)
                  & (node_vz < v_out))
        # a ply is pierced once none of its load paths lies ahead of the nose under the projectile:
        # attached fabric of unbroken yarns (a broken yarn's tail, though still attached at its
        # clamped end, carries no tension across the nose), or of the membrane
        ahead = (live & self._load_path & (lateral < shape.radius)
                 & (node_x[:, 2] > centre[2] + shape.front_extent))
        return (np.bincount(mesh.node_ply[in_way], minlength=self.ply_count),
                np.bincount(mesh.node_ply[ahead], minlength=self.ply_count))

    def connectivity(self, quad_alive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(attached, load_path) (N,) bool of the live elements ``quad_alive`` (E,) bool: the
        masks the device footprint test (probes.fabric_probe) reads."""
        self._update_connectivity(quad_alive)
        return self._attached, self._load_path

    def free_pieces(self, quad_alive: np.ndarray | None = None) -> list[np.ndarray]:
        """The live elements of each piece of fabric cut free of the clamp (no live element joins it
        to a clamped node), (n_i,) element ids each, in the order of their lowest element; none for a
        mesh without clamped nodes (nothing holds it, so nothing is cut free of it). quad_alive
        None: the live elements of the last connectivity taken (the recorder takes it at every
        sample after an erosion, so the device is not read again)."""
        if quad_alive is not None:
            self._update_connectivity(quad_alive)
        quad_alive = self._quad_alive
        if not self._has_clamp or quad_alive is None:
            return []
        live = np.flatnonzero(quad_alive)
        first_node = self.mesh.quad_conn[live, 0]
        free = ~self._attached[first_node]
        if not free.any():
            return []
        quads, labels = live[free], self._label[first_node[free]]
        order = np.argsort(labels, kind="stable")
        quads, labels = quads[order], labels[order]
        cuts = np.flatnonzero(np.diff(labels)) + 1
        pieces = np.split(quads, cuts)
        return sorted(pieces, key=lambda q: int(q.min()))

    def _update_connectivity(self, quad_alive: np.ndarray) -> None:
        """Nodes connected to a clamped node through live elements, and those of them on a load path."""
        n_alive = int(quad_alive.sum())
        if self._components_alive == n_alive:
            return
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        mesh, nf = self.mesh, self.node_count
        conn = mesh.quad_conn[quad_alive]
        rows = np.repeat(conn, 4, axis=1).ravel()
        cols = np.tile(conn, (1, 4)).ravel()
        graph = coo_matrix((np.ones(rows.size, dtype=np.int8), (rows, cols)), shape=(nf, nf))
        _, label = connected_components(graph, directed=False)
        fixed = mesh.node_boundary[:nf] == BoundaryKind.FIXED
        self._label, self._has_clamp = label, bool(fixed.any())
        self._quad_alive = quad_alive.copy()
        self._attached = np.isin(label, np.unique(label[fixed])) if fixed.any() else np.ones(nf, bool)
        self._load_path = self._attached & on_intact_yarn(mesh, quad_alive, nf)
        self._components_alive = n_alive


def perforation_times(time_s: np.ndarray, contact_nodes: np.ndarray, ahead_per_ply: np.ndarray,
                      velocity_along: np.ndarray | None = None) -> list[float]:
    """Perforation time of each ply, s (NaN: not perforated): the first output sample from the
    first contact on at which no load path of the ply lies ahead of the nose while the
    projectile still moves into the target.

    time_s (n,) s; contact_nodes (n,) contacts since the previous sample; ahead_per_ply (n, plies)
    :meth:`Clearance.measure`'s ahead counts (0 where nothing was in the way at all);
    velocity_along (n,) m/s, the projectile's velocity along its initial direction (None: not
    checked). A projectile that has stopped or turned back has nothing ahead of its nose because
    it moves away from the fabric, not because it went through: such samples do not count (the
    .22 FSP stopped by `rabb_2ply` at 180 m/s had its second ply "pierced" at 138 us, as it
    turned).
    """
    touched = contact_nodes > 0
    first_touch = int(np.argmax(touched)) if touched.any() else len(time_s)
    moving_in = np.ones(len(time_s), dtype=bool) if velocity_along is None else np.asarray(velocity_along) > 0.0
    times = []
    for k in range(ahead_per_ply.shape[1]):
        clear = np.flatnonzero((ahead_per_ply[first_touch:, k] == 0) & moving_in[first_touch:])
        times.append(float(time_s[first_touch + clear[0]]) if clear.size else float("nan"))
    return times


def broken_yarns_per_ply(mesh, quad_alive: np.ndarray, plies: int) -> list:
    """Ids of the broken yarns of each ply (weave.broken_yarns: every element across the width
    eroded at some station; yarn ids count within a ply); an empty list for a model without yarns."""
    if mesh.quad_yarn is None:
        return []
    from ..geometry.weave import broken_yarns_of_ply

    return [broken_yarns_of_ply(mesh, quad_alive, k) for k in range(plies)]


def on_intact_yarn(mesh, quad_alive: np.ndarray, node_count: int) -> np.ndarray:
    """Nodes on a live element of a yarn not broken anywhere, or on a live membrane element;
    every node of a model without yarns."""
    if mesh.quad_yarn is None:
        return np.ones(node_count, dtype=bool)
    intact = quad_alive.copy()
    for k, broken in enumerate(broken_yarns_per_ply(mesh, quad_alive, int(mesh.quad_ply.max()) + 1)):
        if broken.size:
            intact &= ~((mesh.quad_ply == k) & np.isin(mesh.quad_yarn, broken))
    out = np.zeros(node_count, dtype=bool)
    out[mesh.quad_conn[intact].ravel()] = True
    return out
