"""Damage mechanisms of each yarn of each ply: broken, pulled out, slipped, damaged, elastic (numpy only).

The source classifies a struck ply into regions by how its yarns failed (DESIGN.md section 5;
docs/damage.md has the rules, their thresholds and why): yarn breakage at the impact point,
pull-out near the clamped edges, slippage, local breakage with slippage, and secondary yarns
that only deform elastically. This module measures each yarn of a yarn-resolved ply from the
final (or any) state and gives each one flag per mechanism and one region label:

- **broken**: every element across the yarn's width eroded at some station (geometry.weave.
  broken_yarns, the rule the outcome uses); the first such station is kept.
- **pulled out**: an end of the yarn that nothing holds (not clamped, not a node it shares with
  the membrane of a multi-scale ply) slid inwards along the yarn's axis by more than
  ``pull_out_pitch_fraction`` of the yarn pitch. An end in the clamp is fixed and cannot be
  pulled out in this model; a yarn end on the membrane moves with it (shared nodes).
- **slipped**: at one of its crossovers the yarn slid along its own axis relative to the crossing
  yarn by more than ``slip_pitch_fraction`` of the pitch. The slide is the change of the
  separation of the two yarns' centreline nodes nearest the crossover along the yarn's tangent
  there (current against reference): a crossover carried along without sliding, however it
  rotates, keeps it.
- **damaged**: some of its elements eroded, but no station was cut through.
- **elastic**: none of these. Its largest failure measure over the run, as a fraction of the
  limit (state.quad_peak_ratio), is kept to show how near failure a secondary yarn came.

The region label takes the first that applies of: ``broken_slipped`` (local breakage with
slippage), ``broken``, ``pulled_out``, ``slipped``, ``damaged``, ``elastic``
(:data:`MECHANISMS`). A yarn is **primary** when its band crosses the projectile's footprint
(its radius about the shot line where the line crosses the ply), secondary otherwise.

Lengths are m, the thresholds fractions of the ply's yarn pitch.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .geometry.mesh import BoundaryKind

MECHANISMS = ("broken_slipped", "broken", "pulled_out", "slipped", "damaged", "elastic")
"""The region labels, in the order of precedence (result.h5 /damage/ply_k/mechanism holds the
index into this tuple)."""

PULL_OUT_PITCH_FRACTION = 0.5
"""Default end draw-in, in yarn pitches, above which a yarn counts as pulled out: its free end
has passed the midpoint to the first crossing yarn, so the outermost crossover no longer grips
it (docs/damage.md)."""

SLIP_PITCH_FRACTION = 0.25
"""Default crossover slide, in yarn pitches, above which a yarn counts as slipped: about the gap
between neighbouring yarns (S706: 0.747 mm pitch, 0.536 mm wide, a gap of 0.28 pitch), so a
crossing yarn has slid by as much as the weave is open there and the opening visibly shifts
(docs/damage.md)."""


@dataclass
class Yarn:
    """One yarn of a ply in the reference state: ply, id (within the ply), axis (2,) its in-plane
    direction, offset m (its centreline's position across the axis), along (2,) m the extent of
    its centreline along the axis, half_width m; nodes, the ids of its nodes; centreline, the
    ids of its centreline nodes sorted along the axis; ends, two arrays of node ids (the rows at
    the start and the end of the axis); quads, its element ids."""

    ply: int
    id: int
    axis: np.ndarray
    offset: float
    along: tuple[float, float]
    half_width: float
    nodes: np.ndarray
    centreline: np.ndarray
    ends: tuple[np.ndarray, np.ndarray]
    quads: np.ndarray


@dataclass
class Crossover:
    """The crossovers of one ply: yarn_a, yarn_b (n,) indices into the ply's yarn list; node_a,
    node_b (n,) the centreline node of each yarn nearest the crossing point; tangent_a, tangent_b
    (n, 2) the centreline neighbours of node_a (and node_b) used for the current tangent."""

    yarn_a: np.ndarray
    yarn_b: np.ndarray
    node_a: np.ndarray
    node_b: np.ndarray
    tangent_a: np.ndarray
    tangent_b: np.ndarray


@dataclass
class PlyTopology:
    """What the classifier needs of one ply: its yarns, crossovers, pitch m, and the nodes its
    membrane elements hold (a multi-scale ply's yarn ends are among them)."""

    ply: int
    yarns: list
    crossovers: Crossover
    pitch: float
    membrane_nodes: np.ndarray


@dataclass
class PlyDamage:
    """The damage of one ply, yarn by yarn (arrays of the ply's yarn count, in yarn-id order).

    yarn_id; mechanism (n,) int8 indices into :data:`MECHANISMS`; broken, pulled_out, slipped,
    damaged (n,) bool (flags, not exclusive); broken_station (n,) the first station cut through
    (-1: none); slip_m (n,) the largest slide at a crossover, m; draw_in_m (n,) the largest
    inward slide of a free end, m; peak_failure_ratio (n,) the largest failure measure over its
    limit the yarn reached (NaN: not tracked, no erosion); eroded (n,) eroded elements; primary
    (n,) bool, under the projectile's footprint; pitch m.
    """

    ply: int
    yarn_id: np.ndarray
    mechanism: np.ndarray
    broken: np.ndarray
    pulled_out: np.ndarray
    slipped: np.ndarray
    damaged: np.ndarray
    broken_station: np.ndarray
    slip_m: np.ndarray
    draw_in_m: np.ndarray
    peak_failure_ratio: np.ndarray
    eroded: np.ndarray
    primary: np.ndarray
    pitch: float

    def ids(self, mechanism: str) -> np.ndarray:
        """Yarn ids whose region label is ``mechanism`` (broken counts broken_slipped too, the
        flag's meaning)."""
        if mechanism == "broken":
            return self.yarn_id[self.broken]
        return self.yarn_id[self.mechanism == MECHANISMS.index(mechanism)]

    def counts(self) -> dict:
        """The per-ply numbers of the run summary: yarns per region label, broken yarns primary and
        secondary, the largest slip and end draw-in (m), the largest peak failure ratio of the
        yarns left elastic."""
        labels = {name: int(np.sum(self.mechanism == i)) for i, name in enumerate(MECHANISMS)}
        elastic = self.mechanism == MECHANISMS.index("elastic")
        peak = self.peak_failure_ratio[elastic]
        return dict(yarns=int(len(self.yarn_id)), **labels,
                    broken_primary=int(np.sum(self.broken & self.primary)),
                    broken_secondary=int(np.sum(self.broken & ~self.primary)),
                    pulled_out_yarns=int(np.sum(self.pulled_out)), slipped_yarns=int(np.sum(self.slipped)),
                    max_slip_m=float(np.max(self.slip_m, initial=0.0)),
                    max_draw_in_m=float(np.max(self.draw_in_m, initial=0.0)),
                    elastic_peak_failure_ratio=(float(np.nanmax(peak)) if peak.size and np.isfinite(peak).any()
                                                else float("nan")))


@dataclass
class Thresholds:
    """pull_out_pitch_fraction, slip_pitch_fraction: see :data:`PULL_OUT_PITCH_FRACTION`,
    :data:`SLIP_PITCH_FRACTION` (output.damage in a scene)."""

    pull_out_pitch_fraction: float = PULL_OUT_PITCH_FRACTION
    slip_pitch_fraction: float = SLIP_PITCH_FRACTION


@dataclass
class DamageTopology:
    """The yarn topology of a whole stack (one :class:`PlyTopology` a ply with yarns), built once
    from a geometry.mesh.FabricMesh by :func:`topology`."""

    plies: dict = field(default_factory=dict)


def topology(mesh, ply_count: int) -> DamageTopology:
    """The yarns, crossovers and pitch of every ply of ``mesh`` that has yarns (quad_yarn >= 0)."""
    out = DamageTopology()
    if mesh.quad_yarn is None:
        return out
    for k in range(ply_count):
        in_ply = mesh.quad_ply == k
        yarn_quads = np.flatnonzero(in_ply & (mesh.quad_yarn >= 0))
        if yarn_quads.size == 0:
            continue
        yarns = [_yarn(mesh, k, int(y), yarn_quads[mesh.quad_yarn[yarn_quads] == y])
                 for y in np.unique(mesh.quad_yarn[yarn_quads])]
        membrane = np.unique(mesh.quad_conn[in_ply & (mesh.quad_yarn < 0)])
        out.plies[k] = PlyTopology(k, yarns, _crossovers(mesh, yarns), _pitch(yarns), membrane)
    return out


def _yarn(mesh, ply: int, yarn_id: int, quads: np.ndarray) -> Yarn:
    nodes = np.unique(mesh.quad_conn[quads])
    axis = np.asarray(mesh.quad_axis[quads[0]], dtype=float)
    axis = axis / np.linalg.norm(axis)
    normal = np.array([-axis[1], axis[0]])
    xy = mesh.node_position[nodes, :2]
    s, d = xy @ axis, xy @ normal
    offset = 0.5 * (d.min() + d.max())
    across = np.abs(d - offset)
    centre = nodes[across <= across.min() + 1e-3 * max(d.max() - d.min(), 1e-12)]
    centre = centre[np.argsort(mesh.node_position[centre, :2] @ axis, kind="stable")]
    stations = int(mesh.quad_station[quads].max() - mesh.quad_station[quads].min()) + 1
    tol = 0.25 * (s.max() - s.min()) / max(stations, 1)
    ends = (nodes[s <= s.min() + tol], nodes[s >= s.max() - tol])
    return Yarn(ply, yarn_id, axis, float(offset), (float(s.min()), float(s.max())), 0.5 * float(d.max() - d.min()),
                nodes, centre, ends, quads)


def _pitch(yarns: list) -> float:
    """The ply's yarn pitch, m: the median spacing of parallel yarns' centrelines (the yarn width
    if no two are parallel)."""
    spacings = []
    for direction in _directions(yarns):
        offsets = np.sort([y.offset for y in yarns if abs(float(y.axis @ direction)) > 0.99])
        spacings.extend(np.diff(offsets)[np.diff(offsets) > 1e-9])
    return float(np.median(spacings)) if spacings else 2.0 * max(y.half_width for y in yarns)


def _directions(yarns: list) -> list:
    out = []
    for y in yarns:
        if not any(abs(float(y.axis @ d)) > 0.99 for d in out):
            out.append(y.axis)
    return out


def _crossovers(mesh, yarns: list) -> Crossover:
    """Every pair of non-parallel yarns of a ply whose centrelines cross within both yarns'
    extents, with the centreline nodes nearest the crossing point."""
    n = len(yarns)
    axes = np.array([y.axis for y in yarns])
    normals = np.column_stack([-axes[:, 1], axes[:, 0]])
    offsets = np.array([y.offset for y in yarns])
    ia, ib = np.triu_indices(n, 1)
    det = normals[ia, 0] * normals[ib, 1] - normals[ia, 1] * normals[ib, 0]
    keep = np.abs(det) > 0.1  # not parallel (the angle between them above ~6 degrees)
    ia, ib, det = ia[keep], ib[keep], det[keep]
    # the crossing point X solves normal_a . X = offset_a, normal_b . X = offset_b
    x = (offsets[ia] * normals[ib, 1] - offsets[ib] * normals[ia, 1]) / det
    y = (normals[ia, 0] * offsets[ib] - normals[ib, 0] * offsets[ia]) / det
    point = np.column_stack([x, y])
    inside = np.ones(len(ia), dtype=bool)
    for idx in (ia, ib):
        s = np.einsum("ij,ij->i", point, axes[idx])
        lo = np.array([yarns[i].along[0] for i in idx]).reshape(-1)
        hi = np.array([yarns[i].along[1] for i in idx]).reshape(-1)
        inside &= (s >= lo) & (s <= hi)
    ia, ib, point = ia[inside], ib[inside], point[inside]
    node_a, tan_a = _nearest_on_centreline(mesh, yarns, ia, point)
    node_b, tan_b = _nearest_on_centreline(mesh, yarns, ib, point)
    return Crossover(ia.astype(np.int32), ib.astype(np.int32), node_a, node_b, tan_a, tan_b)


def _nearest_on_centreline(mesh, yarns: list, which: np.ndarray, point: np.ndarray):
    """For each crossing point, the nearest centreline node of yarn ``which[i]`` and its two
    centreline neighbours (the ends repeat the node itself)."""
    node = np.zeros(len(which), dtype=np.int64)
    neighbours = np.zeros((len(which), 2), dtype=np.int64)
    for i in np.unique(which):
        sel = np.flatnonzero(which == i)
        line = yarns[i].centreline
        s_line = mesh.node_position[line, :2] @ yarns[i].axis
        s_pts = point[sel] @ yarns[i].axis
        j = np.clip(np.searchsorted(s_line, s_pts), 1, max(len(line) - 1, 1))
        if len(line) > 1:
            j = np.where(np.abs(s_line[j - 1] - s_pts) <= np.abs(s_line[j] - s_pts), j - 1, j)
        else:
            j = np.zeros_like(j)
        node[sel] = line[j]
        neighbours[sel, 0] = line[np.maximum(j - 1, 0)]
        neighbours[sel, 1] = line[np.minimum(j + 1, len(line) - 1)]
    return node, neighbours


def classify(topo: DamageTopology, mesh, displacement: np.ndarray, quad_alive: np.ndarray,
             peak_ratio: np.ndarray | None = None, footprint: dict | None = None,
             thresholds: Thresholds | None = None) -> dict:
    """The :class:`PlyDamage` of each ply with yarns, by ply index, for one state.

    displacement (N_fabric, 3) m; quad_alive (E,) bool; peak_ratio (E,) the largest failure
    measure over its limit each quad reached (None: not tracked); footprint: {ply: ((2,) centre
    m, radius m)}, the projectile's footprint on each ply (None: no yarn is primary);
    thresholds: :class:`Thresholds` (None: the defaults).
    """
    from .geometry.weave import broken_yarns_of_ply

    th = thresholds or Thresholds()
    alive = np.asarray(quad_alive, dtype=bool)
    position = mesh.node_position + displacement
    live_node = np.zeros(len(mesh.node_position), dtype=bool)
    live_node[mesh.quad_conn[alive[:len(mesh.quad_conn)]].ravel()] = True
    out = {}
    for k, ply in topo.plies.items():
        yarns, n = ply.yarns, len(ply.yarns)
        ids = np.array([y.id for y in yarns], dtype=np.int32)
        cut = set(broken_yarns_of_ply(mesh, alive, k).tolist())
        broken = np.array([y.id in cut for y in yarns])
        station = np.array([_first_cut_station(mesh, y, alive) if b else -1 for y, b in zip(yarns, broken)],
                           dtype=np.int32)
        eroded = np.array([int(np.sum(~alive[y.quads])) for y in yarns], dtype=np.int32)
        draw_in = np.array([_draw_in(mesh, y, displacement, ply.membrane_nodes, live_node) for y in yarns])
        slip = _slip(ply.crossovers, n, mesh.node_position, position, live_node)
        peak = (np.array([float(np.max(peak_ratio[y.quads])) for y in yarns]) if peak_ratio is not None
                else np.full(n, np.nan))
        pulled = draw_in > th.pull_out_pitch_fraction * ply.pitch
        slipped = slip > th.slip_pitch_fraction * ply.pitch
        damaged = (eroded > 0) & ~broken
        label = np.full(n, MECHANISMS.index("elastic"), dtype=np.int8)
        for name, flag in reversed(list(zip(MECHANISMS[:-1], (broken & slipped, broken, pulled, slipped, damaged)))):
            label[flag] = MECHANISMS.index(name)
        primary = np.zeros(n, dtype=bool)
        if footprint and k in footprint:
            centre, radius = footprint[k]
            primary = np.array([_crosses_disc(y, np.asarray(centre, float), float(radius)) for y in yarns])
        out[k] = PlyDamage(k, ids, label, broken, pulled, slipped, damaged, station, slip, draw_in, peak, eroded,
                           primary, ply.pitch)
    return out


def _first_cut_station(mesh, yarn: Yarn, alive: np.ndarray) -> int:
    """The lowest station at which every element across the yarn eroded."""
    q = yarn.quads
    dead = q[~alive[q]]
    stations, counts = np.unique(mesh.quad_station[dead], return_counts=True)
    across = len(np.unique(mesh.quad_across[q]))
    cut = stations[counts >= across]
    return int(cut[0]) if cut.size else -1


def _draw_in(mesh, yarn: Yarn, displacement: np.ndarray, membrane_nodes: np.ndarray, live: np.ndarray) -> float:
    """The larger inward slide of the yarn's two ends along its axis, m, over their live nodes (0
    for an end held by the clamp or shared with the membrane; an end moving outwards slides by
    less than 0)."""
    slides = []
    for sign, end in ((1.0, yarn.ends[0]), (-1.0, yarn.ends[1])):
        held = (mesh.node_boundary[end] == BoundaryKind.FIXED) | np.isin(end, membrane_nodes)
        free = end[~held & live[end]]
        if free.size == 0:
            slides.append(0.0)
            continue
        slides.append(float(sign * np.mean(displacement[free, :2] @ yarn.axis)))
    return max(slides)


def _slip(cross: Crossover, n: int, reference: np.ndarray, position: np.ndarray, live: np.ndarray) -> np.ndarray:
    """Each yarn's largest slide along its own tangent relative to a crossing yarn, m, over the
    crossovers whose nodes (and tangent neighbours) are still held by live elements: the change
    of the two centreline nodes' separation along the yarn's tangent, current (x_a - x_b) . t
    against reference (X_a - X_b) . T. The separation across the ply (the two yarns lie one over
    the other) is normal to the tangent and drops out, however the ply rotates."""
    slip = np.zeros(n)
    ok = live[cross.node_a] & live[cross.node_b] & live[cross.tangent_a].all(axis=1) & live[cross.tangent_b].all(axis=1)
    if not ok.any():
        return slip
    now = position[cross.node_a[ok]] - position[cross.node_b[ok]]
    then = reference[cross.node_a[ok]] - reference[cross.node_b[ok]]
    for yarn, neighbours in ((cross.yarn_a[ok], cross.tangent_a[ok]), (cross.yarn_b[ok], cross.tangent_b[ok])):
        slide = np.abs(_along(now, position, neighbours) - _along(then, reference, neighbours))
        np.maximum.at(slip, yarn, slide)
    return slip


def _along(separation: np.ndarray, position: np.ndarray, neighbours: np.ndarray) -> np.ndarray:
    """separation (n, 3) projected on the unit tangent through each pair of neighbour nodes, m."""
    tangent = position[neighbours[:, 1]] - position[neighbours[:, 0]]
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-30)
    return np.einsum("ij,ij->i", separation, tangent)


def _crosses_disc(yarn: Yarn, centre: np.ndarray, radius: float) -> bool:
    """Whether the yarn's band (its width about the centreline, over its extent) meets the disc."""
    normal = np.array([-yarn.axis[1], yarn.axis[0]])
    across = abs(float(centre @ normal) - yarn.offset)
    s = float(centre @ yarn.axis)
    along = max(yarn.along[0] - s, 0.0, s - yarn.along[1])
    return bool(np.hypot(max(across - yarn.half_width, 0.0), along) <= radius)


def footprints(mesh, ply_count: int, start: np.ndarray, velocity: np.ndarray, radius: float) -> dict:
    """{ply: ((2,) centre m, radius m)}: where the shot line from ``start`` (m) along ``velocity``
    crosses each ply's mean plane (z = mean reference z of its nodes)."""
    v = np.asarray(velocity, dtype=float)
    out = {}
    for k in range(ply_count):
        z = float(np.mean(mesh.node_position[mesh.node_ply == k, 2]))
        t = (z - start[2]) / v[2] if abs(v[2]) > 1e-12 else 0.0
        out[k] = ((start[:2] + t * v[:2]).astype(float), float(radius))
    return out
