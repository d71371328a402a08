"""Eroding single-surface contact over all fabric elements and a meshed projectile's surface.

Every live free node is checked against the live quad segments it may touch (contact.identity:
each node and segment carries its kind (yarn, membrane, projectile), ply and yarn, and one rule,
``touch_rule``, says which pairs interact), so yarn-yarn, ply-ply and projectile-fabric contact
(both ways: fabric nodes on the projectile's faces, projectile nodes on the fabric's segments)
come from one mechanism. Segments of eroded elements drop out at once (the alive flag is read
every step).

Broad phase (LS-DYNA style bucket sort on a grid per size level): a segment's reach R (its own
bound, the thickest node's half thickness and the margin) puts it in one of a few size levels
(size_levels: yarn segments, membrane segments and a projectile's faces differ up to 2.3x in R),
and its centroid is hashed into a cell of its level, of size >= the level's largest R; each node
gathers, level by level, the segments of the 27 cells around it whose centroid is close enough,
into a fixed-capacity candidate list (overflow is flagged and stops the run with the knob to
raise). One grid sized for the largest segment made every yarn node scan 2.8x (rabb_2ply) to
4.6x (plies_10) the bucket entries (benchmarks/bench_broad_phase.py); the candidates are the same
set either way (tests/test_broad_phase.py, against brute force).

When a list is rebuilt (per node; track_travel holds the rule). A node's list, built at t_i,
holds every segment whose centre lay within seg_bound + h_node + margin of the node, so it
misses no contact while the node's own travel since t_i, d_i, plus the travel of every segment
that can reach it stays within the margin. The segments' side is bounded per region: each step,
every live segment's step travel (its corners' largest) goes into the cell of its centre on a
coarse (x, y) grid (cell >= the largest reach seg_bound + h_max + margin; z is ignored and
positions off the grid are clamped onto it, both only widen the bound), each cell takes the
largest of its 3 x 3 neighbours, and a node adds that figure at the cell it was built in to its
bound B_i. A segment that reaches the node either stayed in those nine cells, and its travel is
in B_i, or came from outside them, and then travelled at least one cell, more than the margin,
inside them, which B_i counts too. So the node's list is rebuilt once d_i + B_i passes the
margin (ROUND_OFF_FRACTION of it), and only that node's: the far field, where nothing moves
yet, keeps its lists while the fabric under the projectile, whose first-struck nodes leave at
about twice its speed, is rebuilt every few steps. The segment hash is rebuilt at each build
(cheap next to the gathering); a build gathers only the stale nodes. ``per_node_validity=False``
gives the rule before, every list rebuilt once any node moved half the margin, and the same
contacts: in the deterministic mode the two step to the same bits (tests/test_rebuild_rule.py).

Narrow phase: a node whose list holds nothing it can touch yet is skipped: at its build the
list's gap (_list_gap: the least closest distance less the thicknesses) is kept, and while the
node's d_i + B_i stays below it no segment can have closed it. Early in an impact 0.2 % of
rabb_2ply's nodes touch a segment; the skip takes the narrow phase from 103 to 41 ms a step there
(one thread, profiler). Otherwise: closest point of the node on the segment (two triangles), overlap
delta = h_node + h_segment(p) - |x - p| with the contact half thicknesses; force k delta along
(x - p)/|x - p|, k = s m_eff / dt^2 with m_eff the reduced mass of node and segment point
(soft-constraint stiffness that never lowers the time step). The segment nodes take the
opposite force by the closest point's weights. Per node only the deepest segment of each of
two contact groups acts (a group: one (kind, ply, yarn), i.e. one yarn or one membrane ply;
ContactIdentity.segment_groups), so a node over a shared edge is not pushed twice. The
projectile's faces are a solid's surface, not a shell: a node takes the nearest face with a
signed distance (outward normals), overlap = h_node - signed distance, so a fabric node that
got inside the steel is pushed back out rather than through (the projectiles are convex).
Friction: Coulomb, mu * normal force against the relative tangential velocity that the step
would end with without friction, capped at the force whose impulse stops it (stick): a
tangential load below mu * normal force sticks, steady sliding feels mu * normal force at any
speed (docs/verification.md, friction cases). The friction force is also kept apart per node
(State.node_force_friction), and the integrator takes its work over the step as it takes the
contact work: the frictional-work account (docs/verification.md, 2c).
"""


import math

import numpy as np

from ..backend import ti
from ..fixed_point import add_contact_force, add_friction_force
from ..geometry.mesh import BoundaryKind
from ..timestep import planned_time_step
from .edges import EdgeSet, edge_contact_forces
from .identity import ContactIdentity, touch_rule
from .penalty import coulomb_friction, damped_normal_force, mobility, predicted_velocity, reduced_mass

HASH_PRIMES = (73856093, 19349663, 83492791, 48397133)

MAX_SIZE_LEVELS = 4
"""Most grids the broad phase can hold (SurfaceContact(max_levels=))."""

SIZE_LEVELS = 2
"""Grids of the broad phase by default. Each costs every node near its segments 27 bucket visits
and short bucket scans: on rabb_2ply two levels (the yarn segments; the membrane and the
projectile's faces) gathered fastest, three and four slower (benchmarks/bench_broad_phase.py)."""

LEVEL_RATIO = 1.1
"""Largest ratio of reaches within one size level before the merging (size_levels)."""

EMPTY_BOX = 1 << 30
"""Cell index beyond any occupied one: an empty level's box is (EMPTY_BOX, -EMPTY_BOX)."""

ROUND_OFF_FRACTION = 0.99
"""A node's list is stale once d_i + B_i passes this fraction of the margin: travel summed from
f32 steps is short of the true path by round-off, and 1 % of the margin covers that many times."""

REBUILD_ALONG_FRACTION = 0.5
"""A build gathers, besides the stale lists, every list whose d_i + B_i passed this fraction of
the margin (gather_candidates)."""

MAX_TRAVEL_CELLS = 2048
"""Most cells along a side of the travel grid (track_travel); a larger box gets larger cells (a
looser bound, still sound)."""

CELL_SLACK = 1.001
"""Cell size over the level's largest reach, so that rounding in floor(x / cell) can never put a
node two cells from a segment it may touch."""


def size_levels(reach, max_levels: int = SIZE_LEVELS, ratio: float = LEVEL_RATIO):
    """Group segments by reach for the broad phase's grids: (level of each segment (S,) int,
    the largest reach of each level (L,), m), levels in increasing reach.

    reach (S,) m: a segment's bound + the thickest node's half thickness + the margin. Segments
    are first grouped so that no level spans more than ``ratio`` in reach; then, while there are
    more than ``max_levels`` levels, the neighbouring pair whose merge adds least to the cost
    model sum over levels of (count x cell^2) is merged (a node scans 27 cells of its level, on a
    surface: the segments it meets grow with the cell's area). One level when all segments are
    alike (a uniform yarn mesh)."""
    reach = np.asarray(reach, dtype=np.float64)
    if reach.size == 0:
        return np.zeros(0, dtype=np.int64), (1.0,)
    order = np.sort(reach)
    groups = [[0, order[0]]]  # [count, largest reach], increasing
    start = order[0]
    for r in order:
        if r > ratio * start:
            groups.append([0, r])
            start = r
        groups[-1][0] += 1
        groups[-1][1] = r
    while len(groups) > max_levels:
        added = [(groups[i][0] + groups[i + 1][0]) * groups[i + 1][1] ** 2
                 - groups[i][0] * groups[i][1] ** 2 - groups[i + 1][0] * groups[i + 1][1] ** 2
                 for i in range(len(groups) - 1)]
        i = int(np.argmin(added))
        groups[i:i + 2] = [[groups[i][0] + groups[i + 1][0], groups[i + 1][1]]]
    tops = np.array([g[1] for g in groups])
    level = np.searchsorted(tops, reach, side="left")
    return np.minimum(level, len(tops) - 1), tuple(float(t) for t in tops)


@ti.data_oriented
class SurfaceContact:
    """Buffers of the single-surface contact (their own container; the model stays static).

    Segments (S): every fabric quad (segment i = quad i, dropping out when the quad erodes), then
    the surface quads of a meshed projectile (always live, outward normals).
    identity: the ContactIdentity (host arrays) the fields below hold;
    seg_conn (S, 4) node ids; seg_quad (S,) the quad a segment is (-1: a solid face);
    seg_identity (S,) and node_identity (N,) vectors (kind, ply, yarn), read by may_touch;
    seg_group (S,) dense contact group (ContactIdentity.segment_groups); has_solid: the projectile's
    faces are in (their narrow phase takes the nearest face with a signed distance, so a node
    that got inside the solid is still pushed out, not through);
    level_cells (L,) cell size of each size level, m (size_levels), level_count L; seg_level (S,)
    a segment's level; search_radius m (largest pair distance considered, margin included);
    margin m; capacity candidates per node;
    bucket_count/bucket_start/bucket_fill (H,), bucket_items (S,) the hash table over (level,
    cell), and in the same order what a node's scan reads, so that it reads memory in sequence:
    item_key (S, 4) the (cell, level) a segment was hashed into (a bucket holds other cells'
    segments too: a node takes only those of the cell it visits, so none twice), item_sphere
    (S, 4) (centroid at the build, m; seg_bound, m); level_lo/level_hi (MAX_SIZE_LEVELS, 3) the
    box of each level's occupied cells at the build (a node two cells or more outside skips the
    level);
    candidates (N, capacity) segment ids, candidate_count (N,);
    disp_at_build (N, 3) displacement at the node's last build, m; stale (N,) 1 when the node's
    list is rebuilt at the next build; bound (N,) B_i, the travel bound of the segments around the
    node since its build, m; build_cell (N,) the travel-grid cell it was built in; disp_prev
    (N, 3) displacement at the last check, node_step (N,) the last step's travel, m;
    travel_cell m, travel_origin (2,) m, travel_shape (gx, gy): the travel grid; cell_travel and
    cell_reach (gx * gy,) the step's largest segment travel per cell and over its 3 x 3
    neighbours, m; travel (scalar) largest node motion since its own build, m; overflow (scalar)
    1 when a candidate list was full; gathered (scalar, i64) node lists built so far;
    max_overlap_ratio (scalar) largest delta / (h_node + h_segment) seen since reset;
    max_overlap_ratio_projectile the same over the pairs that involve the projectile.
    per_node_validity: the rule of the module docstring (False: every list, once any node moved
    half the margin).
    rebuild (scalar) 1 when the next step builds (a list is stale), set by track_travel (the one
    rule); build_count (scalar) builds so far. device_decision: the build kernels are launched every step and idle
    unless rebuild is set: the default on cuda, so the step loop reads nothing back; on the CPU
    the host reads rebuild once a step and launches the build only when it is due
    (tests/test_rebuild_decision.py: the same bits). max_levels: size levels of the broad phase
    (1: one grid sized for the largest segment, what benchmarks/bench_broad_phase.py compares).
    damping: viscous damping of every pair, a fraction of its penalty spring's critical damping
    (contact.penalty.damped_normal_force; 0: none). pair_step_fraction: contact.step_bound
    pairs, a pair closing faster than the step allows for its thickness bounds it (timestep.py;
    0: off, the projectile's speed alone).
    edges: edge-to-edge contact as well (contact.edges; only with a meshed projectile): edges the
    contact.edges.EdgeSet, the projectile faces' reach on the lists longer by its reach, and
    solid_count (N,) the projectile faces on each node's list.
    """

    def __init__(self, model, identity: ContactIdentity, capacity: int | None, penalty_scale: float,
                 friction: float, margin: float | None = None, device_decision: bool | None = None,
                 max_levels: int = SIZE_LEVELS, per_node_validity: bool = True, edges: bool = False,
                 damping: float = 0.0, pair_step_fraction: float = 0.0):
        from .. import backend

        if not 1 <= max_levels <= MAX_SIZE_LEVELS:
            raise ValueError(f"max_levels={max_levels}: the broad phase has 1 to {MAX_SIZE_LEVELS} size levels")
        mesh = model.mesh
        e, n = model.quad_count, model.node_count
        faces = np.asarray(model.solid_faces, dtype=np.int64)
        self.has_solid = len(faces) > 0
        seg_conn = np.concatenate([mesh.quad_conn.astype(np.int64), faces]).astype(np.int32)
        seg_quad = np.concatenate([np.arange(e), np.full(len(faces), -1)]).astype(np.int32)
        if identity.segment_count != len(seg_conn) or identity.node_count != n:
            raise ValueError(f"contact identity of {identity.segment_count} segments and {identity.node_count} "
                             f"nodes for a model of {len(seg_conn)} and {n}: build it with contact_identity("
                             "mesh, model.solid_faces, model.node_count)")
        self.identity = identity
        self.segment_count = len(seg_conn)
        x = model.node_ref_np[seg_conn]
        reach = float(np.max(np.linalg.norm(x - x.mean(axis=1, keepdims=True), axis=2)))
        h_max = float(np.max(model.node_half_thickness_np))
        # rebuild margin: from the typical (median) segment, so a few large or thick segments (a
        # projectile's faces, membrane corners) do not inflate every candidate list
        h_typical = float(np.median(model.node_half_thickness_np[seg_conn].max(axis=1)))
        r_typical = float(np.median(np.linalg.norm(x - x.mean(axis=1, keepdims=True), axis=2).max(axis=1)))
        self.margin = float(margin if margin is not None else max(2.0 * h_typical, 0.25 * r_typical))
        self.search_radius = 2.0 * h_max + self.margin
        self.reach = reach
        self.h_max = h_max
        seg_radius = np.linalg.norm(x - x.mean(axis=1, keepdims=True), axis=2).max(axis=1)
        seg_bound = 1.1 * seg_radius + model.node_half_thickness_np[seg_conn].max(axis=1)
        # edge-to-edge contact (contact.edges) finds a fabric edge's projectile faces on its first
        # node's list: the faces reach one fabric edge (and a half thickness) further
        self.edges = EdgeSet(model, faces) if edges and self.has_solid else None
        self.edge_contact = self.edges is not None
        if self.edge_contact:
            seg_bound[e:] += self.edges.reach
        # a node within seg_bound + h_node + margin of a segment's centroid lies in the 27 cells
        # around the centroid's cell when the cell is at least that reach (0.1 % over: rounding)
        seg_level, level_cells = size_levels(seg_bound + h_max + self.margin, max_levels)
        self.level_cells = tuple(CELL_SLACK * c for c in level_cells)
        self.level_count = len(self.level_cells)
        if capacity is None:
            # segment centroids within the reach of a node: three layers (the crossing yarn, the
            # node's neighbours, the next ply) at one centroid per small segment area; twice that
            seg_area = 0.5 * np.linalg.norm(np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 1]), axis=1)
            density = 1.0 / float(np.percentile(seg_area, 10))  # not the smallest: one sliver is not the mesh
            # (plies pressed together under a projectile bring two more layers, its faces one)
            radius = float(np.percentile(seg_bound, 90)) + h_max + self.margin
            layers = 3 + (2 if model.ply_count > 1 else 0) + (1 if self.has_solid else 0)
            capacity = int(np.clip(np.ceil(2 * layers * np.pi * radius**2 * density), 16, 512))
        self.capacity = int(capacity)
        self.penalty_scale = float(penalty_scale)
        self.friction = float(friction)
        self.damping = float(damping)
        self.pair_step_fraction = float(pair_step_fraction)
        s_count = max(self.segment_count, 1)
        self.table_size = 1 << max(10, int(math.ceil(math.log2(2 * s_count))))
        self.seg_conn = ti.Vector.field(4, ti.i32, shape=s_count)
        self.seg_quad = ti.field(ti.i32, shape=s_count)
        self.seg_identity = ti.Vector.field(3, ti.i32, shape=s_count)
        self.node_identity = ti.Vector.field(3, ti.i32, shape=n)
        self.seg_group = ti.field(ti.i32, shape=s_count)
        # 1 when all four corners are free (the penalty's reduced mass needs no mobility then)
        self.seg_all_free = ti.field(ti.i8, shape=s_count)
        # each segment's own reach: 10 % over its reference radius (stretch) plus its thickest node
        self.seg_bound = ti.field(backend.real, shape=s_count)
        if self.segment_count:
            backend.load(self.seg_bound, seg_bound)
            backend.load(self.seg_conn, seg_conn)
            backend.load(self.seg_quad, seg_quad)
            backend.load(self.seg_identity, identity.segment_triples())
            backend.load(self.seg_group, identity.segment_groups())
            boundary = np.asarray(model.node_boundary_np)[seg_conn]
            backend.load(self.seg_all_free, np.all(boundary == BoundaryKind.FREE, axis=1).astype(np.int8))
        backend.load(self.node_identity, identity.node_triples())
        self.bucket_count = ti.field(ti.i32, shape=self.table_size)
        self.bucket_start = ti.field(ti.i32, shape=self.table_size + 1)
        self.bucket_fill = ti.field(ti.i32, shape=self.table_size)
        self.bucket_items = ti.field(ti.i32, shape=s_count)
        self.seg_bucket = ti.field(ti.i32, shape=s_count)
        self.seg_level = ti.field(ti.i32, shape=s_count)  # the size level (static)
        self.seg_key = ti.Vector.field(4, ti.i32, shape=s_count)  # (cell, level) at the last build
        self.item_key = ti.Vector.field(4, ti.i32, shape=s_count)
        self.item_sphere = ti.Vector.field(4, backend.real, shape=s_count)
        self.seg_centre = ti.Vector.field(3, backend.real, shape=s_count)  # centroid at the last build, m
        self.level_cell = ti.field(backend.real, shape=MAX_SIZE_LEVELS)  # cell size per level, m
        self.level_lo = ti.Vector.field(3, ti.i32, shape=MAX_SIZE_LEVELS)  # occupied cells, per level
        self.level_hi = ti.Vector.field(3, ti.i32, shape=MAX_SIZE_LEVELS)
        if self.segment_count:
            backend.load(self.seg_level, seg_level.astype(np.int32))
        backend.load(self.level_cell, np.array(self.level_cells + (1.0,) * (MAX_SIZE_LEVELS - self.level_count)))
        # the narrow phase's culling data, refreshed every step (segment_centres)
        self.seg_sphere = ti.Vector.field(4, backend.real, shape=s_count)
        self.seg_plane = ti.Vector.field(4, backend.real, shape=s_count)
        # the largest half thickness of a segment's corners, m (bounds the interpolated h_s)
        self.seg_thickness = ti.field(backend.real, shape=s_count)
        if self.segment_count:
            backend.load(self.seg_thickness, model.node_half_thickness_np[seg_conn].max(axis=1))
        self.candidates = ti.field(ti.i32, shape=(n, self.capacity))
        self.candidate_count = ti.field(ti.i32, shape=n)
        if self.edge_contact:
            self.solid_count = ti.field(ti.i32, shape=n)  # projectile faces on each node's list
        self.disp_at_build = ti.Vector.field(3, backend.real, shape=n)
        self.per_node_validity = bool(per_node_validity)
        self.stale = ti.field(ti.i32, shape=n)
        self.stale.fill(1)  # the first build gathers every node
        self.bound = ti.field(backend.real, shape=n)
        self.build_cell = ti.field(ti.i32, shape=n)
        self.disp_prev = ti.Vector.field(3, backend.real, shape=n)
        self.node_step = ti.field(backend.real, shape=n)
        self._travel_grid(model.node_ref_np, max(self.level_cells))
        self.cell_travel = ti.field(backend.real, shape=self.travel_cells)
        self.cell_reach = ti.field(backend.real, shape=self.travel_cells)
        self.gathered = ti.field(ti.i64, shape=())
        self.gap = ti.field(backend.real, shape=n)
        self.moved = ti.field(backend.real, shape=n)  # d_i + B_i at the last check (track_travel), m
        self.travel = ti.field(backend.real, shape=())
        self.overflow = ti.field(ti.i32, shape=())
        self.max_overlap_ratio = ti.field(ti.f64, shape=())
        self.max_overlap_ratio_projectile = ti.field(ti.f64, shape=())
        # whether the broad phase is rebuilt this step: decided on the device (track_travel sets
        # rebuild, the build kernels run every step and do nothing unless it is set) on a GPU,
        # where a host read every step would stall the queue; on the host on a CPU, where the
        # launches of a build that does nothing would cost more than the read
        self.device_decision = (backend.current() or ("cpu",))[0] == "cuda" if device_decision is None \
            else bool(device_decision)
        self.rebuild = ti.field(ti.i32, shape=())  # set by track_travel (and for the first step)
        self.build_count = ti.field(ti.i32, shape=())
        self.rebuild[None] = 1

    kind = "single_surface"

    def _travel_grid(self, reference: np.ndarray, reach: float) -> None:
        """The (x, y) grid of track_travel over the reference box of every node (m), two cells
        beyond it, cells of at least ``reach`` m (the largest segment's bound, h_max and margin),
        at most MAX_TRAVEL_CELLS a side."""
        lo = reference[:, :2].min(axis=0) - 2.0 * reach if len(reference) else np.zeros(2)
        hi = reference[:, :2].max(axis=0) + 2.0 * reach if len(reference) else np.zeros(2)
        cell = max(float(reach), float((hi - lo).max()) / MAX_TRAVEL_CELLS, 1e-9)
        shape = np.maximum(np.ceil((hi - lo) / cell).astype(int), 1)
        self.travel_cell = cell
        self.travel_origin = tuple(float(v) for v in lo)
        self.travel_shape = (int(shape[0]), int(shape[1]))
        self.travel_cells = int(shape[0] * shape[1])

    def forces(self, model, state, features, launches) -> None:
        """Build the stale candidate lists (track_travel decides), then the node-to-segment
        penalty and friction forces at x^n into node_force_contact."""
        guarded = self.device_decision
        if guarded or self.needs_rebuild():
            hash_segments(model, state, self, guarded)
            prefix_buckets(self, guarded)
            fill_buckets(model, state, self, guarded)
            gather_candidates(model, state, self, features.has_erosion, guarded, features.deterministic)
            launches["contact_build_checked" if guarded else "contact_build"] += 1
        segment_centres(model, state, self)
        surface_contact_forces(model, state, self, self.friction > 0.0, features.has_erosion)
        launches["surface_contact_forces"] += 1
        if self.edge_contact:
            edge_contact_forces(model, state, self, self.edges, self.friction > 0.0, features.has_erosion)
            launches["edge_contact_forces"] += 1

    def after_update(self, model, state, features, launches) -> None:
        """Which lists the step made stale (decides the next build)."""
        track_travel(model, state, self, features.has_erosion)

    @staticmethod
    def kernels() -> dict:
        return dict(surface_contact_forces=surface_contact_forces, gather_candidates=gather_candidates,
                    edge_contact_forces=edge_contact_forces)

    @property
    def builds(self) -> int:
        """Broad-phase builds so far (a device read)."""
        return int(self.build_count[None])

    @property
    def lists_built(self) -> int:
        """Node candidate lists gathered so far, over every build (a device read)."""
        return int(self.gathered[None])

    def needs_rebuild(self) -> bool:
        """Host decision (CPU): the flag track_travel set (the first step, or a stale list), read
        once a step."""
        return bool(self.rebuild[None])


@ti.func
def _cell(x, cell_size):
    return ti.Vector([ti.floor(x[0] / cell_size, ti.i32), ti.floor(x[1] / cell_size, ti.i32),
                      ti.floor(x[2] / cell_size, ti.i32)])


@ti.func
def _hash(c, level, table_size):
    h = (c[0] * HASH_PRIMES[0]) ^ (c[1] * HASH_PRIMES[1]) ^ (c[2] * HASH_PRIMES[2]) ^ (level * HASH_PRIMES[3])
    return h & (table_size - 1)


@ti.func
def _position(model, state, i_n):
    return state.node_pos[i_n]  # x = X + u, kept by the integrator for the contact kernels


@ti.func
def _corners(model, state, conn):
    """The current positions of a segment's four corners (conn: their node ids), m."""
    return (_position(model, state, conn[0]), _position(model, state, conn[1]), _position(model, state, conn[2]),
            _position(model, state, conn[3]))


_touch_rule = ti.func(touch_rule)

DEAD_CENTRE_M = 1.0e15
"""m. The centre given to an eroded segment: farther from any node than any reach, and its square
(1e30) still finite in f32."""

PLANE_CULL_SLACK = 0.01
"""Fraction added to h_node + h_segment in the plane cull, so that rounding in the cull itself can
never drop a pair the closest-point test would find touching."""

SQUARELY_BEHIND = 0.7
"""A node lies squarely behind a projectile face when the vector from its closest point on the face
to the node makes an angle within acos(0.7) = 46 deg of the inward face normal (the normal of a
curved fillet quad differs from its diagonals' by a few degrees; beside a convex edge the angle is
near 90 deg): only then does that face count the node as inside (surface_contact_forces)."""


@ti.func
def may_touch(node, segment):
    """Whether a node may touch a segment, from their (kind, ply, yarn) vectors (node_identity,
    seg_identity): contact.identity.touch_rule, whose docstring holds the rules."""
    return _touch_rule(node[0], node[1], node[2], segment[0], segment[1], segment[2])


@ti.func
def _segment_alive(state, sc, i_s):
    """A fabric segment lives while its quad does; a solid face always."""
    q = sc.seg_quad[i_s]
    alive = True
    if q >= 0:
        alive = state.quad_alive[q] != 0
    return alive


@ti.func
def _due(sc: ti.template(), guarded: ti.template()):
    """Whether the build kernels work this step: always when the host decided to launch them;
    when the device decides (guarded), only while sc.rebuild is set."""
    due = True
    if ti.static(guarded):
        due = sc.rebuild[None] != 0
    return due


@ti.kernel
def hash_segments(model: ti.template(), state: ti.template(), sc: ti.template(), guarded: ti.template()):
    """Count live segments per hash bucket; the box of each level's occupied cells."""
    for b in range(sc.table_size):
        if _due(sc, guarded):
            sc.bucket_count[b] = 0
            sc.bucket_fill[b] = 0
            if b < MAX_SIZE_LEVELS:
                sc.level_lo[b] = ti.Vector([EMPTY_BOX, EMPTY_BOX, EMPTY_BOX])
                sc.level_hi[b] = -ti.Vector([EMPTY_BOX, EMPTY_BOX, EMPTY_BOX])
    for i_s in range(sc.segment_count):
        if _due(sc, guarded) and _segment_alive(state, sc, i_s):
            conn = sc.seg_conn[i_s]
            centre = 0.25 * (_position(model, state, conn[0]) + _position(model, state, conn[1])
                             + _position(model, state, conn[2]) + _position(model, state, conn[3]))
            level = sc.seg_level[i_s]
            cell = _cell(centre, sc.level_cell[level])
            b = _hash(cell, level, sc.table_size)
            sc.seg_bucket[i_s] = b
            sc.seg_key[i_s] = ti.Vector([cell[0], cell[1], cell[2], level])
            sc.seg_centre[i_s] = centre
            ti.atomic_add(sc.bucket_count[b], 1)
            for a in ti.static(range(3)):
                ti.atomic_min(sc.level_lo[level][a], cell[a])
                ti.atomic_max(sc.level_hi[level][a], cell[a])


@ti.kernel
def segment_centres(model: ti.template(), state: ti.template(), sc: ti.template()):
    """What the narrow phase culls on, per segment and step, packed for one read each:
    seg_sphere = (current centre (the mean of the corners), m; seg_bound, m), the centre
    DEAD_CENTRE_M away once the segment's quad has eroded; seg_plane = (unit normal of the
    diagonals; the plane reach, m). The quad (both its triangles) lies in the convex hull of its
    corners, so within ``warp`` (the largest distance of a corner from the plane through the
    centre) of that plane, and a node farther than h_node + h_segment + warp from the plane cannot
    touch it: plane reach = warp + (1 + PLANE_CULL_SLACK) max corner half thickness. A solid face
    (its nearest face is needed, touching or not) and a collapsed segment never cull on the plane."""
    for i_s in range(sc.segment_count):
        centre = ti.Vector([DEAD_CENTRE_M, DEAD_CENTRE_M, DEAD_CENTRE_M])
        normal = ti.Vector([0.0, 0.0, 0.0])
        plane_reach = DEAD_CENTRE_M
        if _segment_alive(state, sc, i_s):
            conn = sc.seg_conn[i_s]
            x0, x1, x2, x3 = _corners(model, state, conn)
            centre = 0.25 * (x0 + x1 + x2 + x3)
            big_n = (x2 - x0).cross(x3 - x1)
            length = big_n.norm()
            if length > 0.0 and sc.seg_quad[i_s] >= 0:
                normal = big_n / length
                warp = ti.max(ti.abs((x0 - centre).dot(normal)), ti.abs((x1 - centre).dot(normal)),
                              ti.abs((x2 - centre).dot(normal)), ti.abs((x3 - centre).dot(normal)))
                plane_reach = warp + (1.0 + PLANE_CULL_SLACK) * sc.seg_thickness[i_s]
        sc.seg_sphere[i_s] = ti.Vector([centre[0], centre[1], centre[2], sc.seg_bound[i_s]])
        sc.seg_plane[i_s] = ti.Vector([normal[0], normal[1], normal[2], plane_reach])


@ti.kernel
def prefix_buckets(sc: ti.template(), guarded: ti.template()):
    """Exclusive prefix sum of the bucket counts (serial: cheap next to the queries)."""
    ti.loop_config(serialize=True)
    for b in range(sc.table_size):
        if _due(sc, guarded):
            if b == 0:
                sc.bucket_start[0] = 0
            sc.bucket_start[b + 1] = sc.bucket_start[b] + sc.bucket_count[b]


@ti.kernel
def fill_buckets(model: ti.template(), state: ti.template(), sc: ti.template(), guarded: ti.template()):
    for i_s in range(sc.segment_count):
        if _due(sc, guarded) and _segment_alive(state, sc, i_s):
            b = sc.seg_bucket[i_s]
            k = sc.bucket_start[b] + ti.atomic_add(sc.bucket_fill[b], 1)
            sc.bucket_items[k] = i_s
            sc.item_key[k] = sc.seg_key[i_s]
            centre = sc.seg_centre[i_s]
            sc.item_sphere[k] = ti.Vector([centre[0], centre[1], centre[2], sc.seg_bound[i_s]])


@ti.kernel
def gather_candidates(model: ti.template(), state: ti.template(), sc: ti.template(), erosion: ti.template(),
                      guarded: ti.template(), ordered: ti.template()):
    """Candidate segments of every stale live free node; remember its displacement and travel
    cell at the build and zero its bound (track_travel). ordered (the deterministic mode): each
    list sorted by segment id, so which of two equally near segments a node takes depends on the
    segments, not on the grid or the order threads filled it."""
    margin = sc.margin
    for i_n in range(model.node_count):
        # a build also gathers the lists that would soon go stale (past REBUILD_ALONG_FRACTION of
        # the margin): lists of one region then go stale together, and builds stay as rare as
        # under the rule before, instead of one for each node that crosses the margin
        due = False
        if _due(sc, guarded):
            due = sc.stale[i_n] != 0 or sc.moved[i_n] > REBUILD_ALONG_FRACTION * sc.margin
        if due:
            count = 0
            solids = 0
            sc.stale[i_n] = 0
            sc.disp_at_build[i_n] = state.node_disp[i_n]
            sc.disp_prev[i_n] = state.node_disp[i_n]  # a no-op after the first build
            sc.bound[i_n] = 0.0
            sc.moved[i_n] = 0.0
            sc.build_cell[i_n] = _travel_cell(sc, _position(model, state, i_n))
            ti.atomic_add(sc.gathered[None], 1)
            live = model.node_boundary[i_n] != BoundaryKind.FIXED
            if ti.static(erosion):
                live = live and state.node_alive[i_n] != 0
            if live:
                x = _position(model, state, i_n)
                h_n = model.node_half_thickness[i_n]
                me = sc.node_identity[i_n]
                for level in range(sc.level_count):
                    c0 = _cell(x, sc.level_cell[level])
                    lo = sc.level_lo[level]
                    hi = sc.level_hi[level]
                    # a level whose segments all lie two cells or more away (a projectile's faces,
                    # the membrane seen from the centre of the yarns) costs a node no visit
                    inside = True
                    for a in ti.static(range(3)):
                        inside = inside and lo[a] - 1 <= c0[a] <= hi[a] + 1
                    # a loop, not unrolled: one grid unrolled 27 times (a bucket dedup, a 10 % larger cell)
                    # gathered rabb_2ply in 733 ms, this loop in 372 ms (benchmarks/bench_broad_phase.py)
                    for cell in range(27 if inside else 0):
                        c = c0 + ti.Vector([cell // 9 - 1, (cell // 3) % 3 - 1, cell % 3 - 1])
                        b = _hash(c, level, sc.table_size)
                        for k in range(sc.bucket_start[b], sc.bucket_start[b + 1]):
                            # only this cell's segments (a bucket may hold other cells' too, and a
                            # bucket met twice gives none twice)
                            key = sc.item_key[k]
                            if key[0] == c[0] and key[1] == c[1] and key[2] == c[2] and key[3] == level:
                                # within reach until the next build: the segment's own bound, the
                                # node's half thickness and the margin (both move at most margin / 2)
                                sphere = sc.item_sphere[k]
                                reach = sphere[3] + h_n + margin
                                if (ti.Vector([sphere[0], sphere[1], sphere[2]]) - x).norm_sqr() < reach * reach:
                                    i_e = sc.bucket_items[k]  # the rule only for those near
                                    if may_touch(me, sc.seg_identity[i_e]):
                                        if count < sc.capacity:
                                            sc.candidates[i_n, count] = i_e
                                            count += 1
                                            if ti.static(sc.edge_contact):
                                                if sc.seg_quad[i_e] < 0:
                                                    solids += 1
                                        else:
                                            sc.overflow[None] = 1
            if ti.static(sc.per_node_validity):
                gap = 0.0
                if live:
                    gap = _list_gap(model, state, sc, i_n, count)
                sc.gap[i_n] = gap
            if ti.static(ordered):
                for k in range(1, count):  # insertion sort: a few tens of candidates
                    item = sc.candidates[i_n, k]
                    j = k - 1
                    while j >= 0 and sc.candidates[i_n, j] > item:
                        sc.candidates[i_n, j + 1] = sc.candidates[i_n, j]
                        j -= 1
                    sc.candidates[i_n, j + 1] = item
            sc.candidate_count[i_n] = count
            if ti.static(sc.edge_contact):
                sc.solid_count[i_n] = solids
    if _due(sc, guarded):
        sc.build_count[None] += 1
        sc.rebuild[None] = 0


@ti.func
def closest_on_triangle(p, a, b, c):
    """Closest point to p on triangle abc as barycentric weights (wa, wb, wc) (Ericson 5.1.5)."""
    ab = b - a
    ac = c - a
    ap = p - a
    d1 = ab.dot(ap)
    d2 = ac.dot(ap)
    w = ti.Vector([1.0, 0.0, 0.0])
    done = False
    if d1 <= 0.0 and d2 <= 0.0:
        done = True
    bp = p - b
    d3 = ab.dot(bp)
    d4 = ac.dot(bp)
    if not done and d3 >= 0.0 and d4 <= d3:
        w = ti.Vector([0.0, 1.0, 0.0])
        done = True
    vc = d1 * d4 - d3 * d2
    if not done and vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3)
        w = ti.Vector([1.0 - v, v, 0.0])
        done = True
    cp = p - c
    d5 = ab.dot(cp)
    d6 = ac.dot(cp)
    if not done and d6 >= 0.0 and d5 <= d6:
        w = ti.Vector([0.0, 0.0, 1.0])
        done = True
    vb = d5 * d2 - d1 * d6
    if not done and vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        v = d2 / (d2 - d6)
        w = ti.Vector([1.0 - v, 0.0, v])
        done = True
    va = d3 * d6 - d5 * d4
    if not done and va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        v = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        w = ti.Vector([0.0, 1.0 - v, v])
        done = True
    if not done:
        denom = 1.0 / (va + vb + vc)
        v = vb * denom
        u = vc * denom
        w = ti.Vector([1.0 - v - u, v, u])
    return w


@ti.func
def closest_on_quad(p, x0, x1, x2, x3):
    """Closest point on a quad split along 0-2: (weights over the 4 corners, point). A triangle
    (corner 3 = corner 2) is its first half only."""
    w1 = closest_on_triangle(p, x0, x1, x2)
    q1 = w1[0] * x0 + w1[1] * x1 + w1[2] * x2
    w = ti.Vector([w1[0], w1[1], w1[2], 0.0])
    q = q1
    if (x3 - x2).norm_sqr() > 0.0:
        w2 = closest_on_triangle(p, x0, x2, x3)
        q2 = w2[0] * x0 + w2[1] * x2 + w2[2] * x3
        if (p - q2).norm_sqr() < (p - q1).norm_sqr():
            w = ti.Vector([w2[0], 0.0, w2[1], w2[2]])
            q = q2
    return w, q


@ti.func
def _pair_step_bound(state, sc, i_n, conn, w, nrm, thickness, dt):
    """contact.step_bound: pairs (timestep.py). A pair closing so fast (nrm: from the segment to
    the node) that its own bound, fraction x thickness (m) / closing speed, is below the step the
    elements and the projectile allow (state.dt_free_prev) bounds the step the update is about to
    take (state.dt_pairs), and its spring follows the short step it is in (dt, s), stiff enough
    to hold it; every other pair's spring takes the free step, so that a fall of the step does
    not stiffen the pairs resting pressed in (a stack of plies) and put energy into them. Returns
    the step the pair's spring is sized for, s."""
    dt_free = state.dt_free_prev[None]
    if dt_free <= 0.0:  # the first step
        dt_free = dt
    closing = state.node_vel[i_n]
    for a in ti.static(range(4)):
        closing -= w[a] * state.node_vel[conn[a]]
    approach = -closing.dot(nrm)
    spring = ti.max(dt_free, dt)
    if approach > 0.0:
        bound = sc.pair_step_fraction * thickness / approach
        if bound < dt_free:
            ti.atomic_min(state.dt_pairs[None], bound)
            spring = dt
    return spring


@ti.func
def _push(model, state, sc, i_n, i_e, w, depth, nrm, dt, friction: ti.template(), on_projectile):
    """Penalty (and friction) force on node i_n against the point of segment i_e with weights w;
    on_projectile: the pair involves the projectile (counted in state.projectile_contacts)."""
    conn = sc.seg_conn[i_e]
    m_s = 0.0
    h_s = 0.0
    for a in ti.static(range(4)):
        m_s += w[a] * model.node_mass[conn[a]]
        h_s += w[a] * model.node_half_thickness[conn[a]]
    mobile_s = 1.0
    if sc.seg_all_free[i_e] == 0:  # a clamped or prescribed corner (a flag: one read, not four)
        mobile_s = 0.0
        for a in ti.static(range(4)):
            mobile_s += w[a] * mobility(model, conn[a])
    m_eff = reduced_mass(model.node_mass[i_n], mobility(model, i_n), m_s, mobile_s)
    h_n = model.node_half_thickness[i_n]
    dt_spring = dt
    if ti.static(sc.pair_step_fraction > 0.0):
        dt_spring = _pair_step_bound(state, sc, i_n, conn, w, nrm, h_n + h_s, dt)
    k = sc.penalty_scale * m_eff / (dt_spring * dt_spring)
    fn = k * depth
    if ti.static(sc.damping > 0.0):
        v_rel = state.node_vel[i_n]
        for a in ti.static(range(4)):
            v_rel -= w[a] * state.node_vel[conn[a]]
        fn = damped_normal_force(fn, k, m_eff, v_rel.dot(nrm), sc.damping)
    f = fn * nrm
    if ti.static(friction):
        # Coulomb friction against the relative tangential velocity the step would end with
        # without it (the internal forces already assembled included), capped at the force whose
        # impulse stops that motion: a load below mu fn then sticks and steady sliding feels
        # mu fn at any speed. (Against the current velocity alone, a steady load crept at
        # F dt / m and slow sliding felt less than mu fn.) Fixed and prescribed nodes take no
        # impulse: they add no inverse mass.
        inv_n, v_n = predicted_velocity(model, state, i_n, dt)
        inv_s = 0.0
        v_sp = ti.Vector([0.0, 0.0, 0.0])
        for a in ti.static(range(4)):
            inv_a, v_a = predicted_velocity(model, state, conn[a], dt)
            inv_s += w[a] * w[a] * inv_a
            v_sp += w[a] * v_a
        sliding, f_friction = coulomb_friction(sc.friction, fn, nrm, v_n - v_sp, inv_n + inv_s, dt)
        if sliding:
            f += f_friction
            # kept apart too: the integrator takes its work over the step as the central
            # difference moves the nodes (the frictional-work account; integrator.update_nodes)
            add_friction_force(state, i_n, f_friction)
            for a in ti.static(range(4)):
                add_friction_force(state, conn[a], -w[a] * f_friction)
    add_contact_force(state, i_n, f)
    for a in ti.static(range(4)):
        add_contact_force(state, conn[a], -w[a] * f)
    if h_n + h_s > 0.0:
        ti.atomic_max(sc.max_overlap_ratio[None], ti.f64(depth / (h_n + h_s)))
        ti.atomic_max(state.sample_overlap_ratio[None], ti.f64(depth / (h_n + h_s)))
        if on_projectile:
            ti.atomic_max(sc.max_overlap_ratio_projectile[None], ti.f64(depth / (h_n + h_s)))
    state.contact_nodes[None] += 1
    if on_projectile:
        state.projectile_contacts[None] += 1


@ti.kernel
def surface_contact_forces(model: ti.template(), state: ti.template(), sc: ti.template(),
                           friction: ti.template(), erosion: ti.template()):
    """Penalty and friction forces of every node against its deepest candidate segments."""
    dt = state.dt_prev[None]
    if dt <= 0.0:
        dt = planned_time_step(model, state, False)  # the first step
    for i_n in range(model.node_count):
        live = model.node_boundary[i_n] != BoundaryKind.FIXED
        if ti.static(erosion):
            live = live and state.node_alive[i_n] != 0
        if ti.static(sc.per_node_validity):
            # nothing on the list can touch the node yet (_list_gap): most of the fabric, most
            # of the time (0.2 % of rabb_2ply's nodes touch a segment early in the impact)
            if live and sc.candidate_count[i_n] > 0:
                live = sc.moved[i_n] >= sc.gap[i_n]
        if live and sc.candidate_count[i_n] > 0:
            x = _position(model, state, i_n)
            h_n = model.node_half_thickness[i_n]
            # the deepest shell segment of up to two contact groups (seg_group; -1: none yet),
            # with its closest point's weights
            best_e = ti.Vector([-1, -1])
            best_d = ti.Vector([0.0, 0.0])
            best_g = ti.Vector([-1, -1])
            best_w = ti.Matrix.zero(float, 2, 4)
            best_q = ti.Matrix.zero(float, 2, 3)
            # the nearest face of the solid projectile, its closest point and face normal, and the
            # distance to the nearest face the node lies squarely behind (inside_dist, below)
            solid_e = -1
            solid_dist = 1e30
            inside_dist = 1e30
            solid_w = ti.Vector([0.0, 0.0, 0.0, 0.0])
            solid_q = ti.Vector([0.0, 0.0, 0.0])
            solid_n = ti.Vector([0.0, 0.0, 1.0])
            for j in range(sc.candidate_count[i_n]):
                i_e = sc.candidates[i_n, j]
                # no segment farther than its bound + h_n from its centre can touch; a dead one
                # has its centre far away (segment_centres): one read culls most candidates
                sphere = sc.seg_sphere[i_e]
                r = x - ti.Vector([sphere[0], sphere[1], sphere[2]])
                cull = sphere[3] + h_n
                near = r.norm_sqr() < cull * cull
                if near:  # then its plane (segment_centres)
                    plane = sc.seg_plane[i_e]
                    near = (ti.abs(r[0] * plane[0] + r[1] * plane[1] + r[2] * plane[2])
                            < plane[3] + (1.0 + PLANE_CULL_SLACK) * h_n)
                if near:
                    conn = sc.seg_conn[i_e]
                    p0, p1, p2, p3 = _corners(model, state, conn)
                    w, q = closest_on_quad(x, p0, p1, p2, p3)
                    dist = (x - q).norm()
                    is_solid = False
                    if ti.static(sc.has_solid):
                        is_solid = sc.seg_quad[i_e] < 0
                    if is_solid:
                        face_n = (p2 - p0).cross(p3 - p1).normalized()
                        # Inside or outside. A node inside the (convex) projectile has its nearest
                        # surface point at the foot of a perpendicular from behind a face, so it
                        # is inside when the nearest such face is as near as the nearest face of
                        # all. Beside a convex edge a node can lie behind a face's plane while
                        # outside the body: its closest point on that face is on the edge, at an
                        # angle. Judged by the nearest face's plane alone, such a node was taken
                        # for inside and pushed into the projectile by its whole distance (a yarn
                        # node beside the FSP's rear edge took 1e5 m/s in one step).
                        along = (x - q).dot(face_n)
                        if along <= -SQUARELY_BEHIND * dist and dist < inside_dist:
                            inside_dist = dist
                        if dist < solid_dist:
                            solid_e = i_e
                            solid_dist = dist
                            solid_w = w
                            solid_q = q
                            solid_n = face_n
                    else:
                        h_s = 0.0
                        for a in ti.static(range(4)):
                            h_s += w[a] * model.node_half_thickness[conn[a]]
                        depth = h_n + h_s - dist
                        if depth > 0.0:
                            g = sc.seg_group[i_e]
                            slot = -1
                            if g == best_g[0]:
                                if depth > best_d[0]:
                                    slot = 0
                            elif g == best_g[1]:
                                if depth > best_d[1]:
                                    slot = 1
                            else:
                                weaker = 0 if best_d[0] <= best_d[1] else 1
                                if depth > best_d[weaker]:
                                    slot = weaker
                            if slot >= 0:
                                best_e[slot] = i_e
                                best_d[slot] = depth
                                best_g[slot] = g
                                for a in ti.static(range(4)):
                                    best_w[slot, a] = w[a]
                                for r in ti.static(range(3)):
                                    best_q[slot, r] = q[r]
            for s in ti.static(range(2)):
                i_e = best_e[s]
                if i_e >= 0:
                    conn = sc.seg_conn[i_e]
                    w = ti.Vector([best_w[s, 0], best_w[s, 1], best_w[s, 2], best_w[s, 3]])
                    q = ti.Vector([best_q[s, 0], best_q[s, 1], best_q[s, 2]])
                    d = (x - q).norm()
                    nrm = ti.Vector([0.0, 0.0, 1.0])
                    if d > 1e-9 * h_n:
                        nrm = (x - q) / d
                    else:  # node on the mid-surface: the face normal
                        x0 = _position(model, state, conn[0])
                        nrm = (_position(model, state, conn[2]) - x0).cross(
                            _position(model, state, conn[3]) - _position(model, state, conn[1])).normalized()
                    # a shell segment is fabric: the pair is the projectile's when the node is
                    _push(model, state, sc, i_n, i_e, w, best_d[s], nrm, dt, friction,
                          i_n >= model.fabric_node_count)
            if ti.static(sc.has_solid):
                if solid_e >= 0:
                    inside = inside_dist <= solid_dist * (1.0 + 1e-4)
                    depth = h_n + solid_dist if inside else h_n - solid_dist
                    if depth > 0.0:
                        if solid_dist > 1e-9 * (h_n + sc.reach):  # else on the face: its normal
                            solid_n = (solid_q - x) / solid_dist if inside else (x - solid_q) / solid_dist
                        _push(model, state, sc, i_n, solid_e, solid_w, depth, solid_n, dt, friction, True)


@ti.func
def _list_gap(model, state, sc, i_n, count):
    """How far node i_n and the segments of its new list must move, relative to each other, before
    any of them can touch it, m: the least over the list of (closest distance - h_node - the
    segment's largest corner half thickness), for a projectile face (closest distance - h_node),
    and 0 for a face the node may be inside of (squarely behind it); at most the margin (a segment
    off the list is at least that far). The closest distance to a quad's two triangles moves by at
    most the node's travel plus the corners' largest travel, so while d_i + B_i stays below the
    gap the node touches nothing and the narrow phase skips it (surface_contact_forces)."""
    x = _position(model, state, i_n)
    h_n = model.node_half_thickness[i_n]
    gap = sc.margin
    for j in range(count):
        i_e = sc.candidates[i_n, j]
        p0, p1, p2, p3 = _corners(model, state, sc.seg_conn[i_e])
        w, q = closest_on_quad(x, p0, p1, p2, p3)
        dist = (x - q).norm()
        g = dist - h_n - sc.seg_thickness[i_e]
        if sc.seg_quad[i_e] < 0:  # a solid face: no thickness, and the node may be inside
            g = dist - h_n
            face_n = (p2 - p0).cross(p3 - p1).normalized()
            if (x - q).dot(face_n) <= -SQUARELY_BEHIND * dist:
                g = 0.0
        gap = ti.min(gap, g)
    return gap


@ti.func
def _travel_cell(sc, x):
    """The travel-grid cell (flat index) of a position x, m, clamped onto the grid."""
    ix = ti.min(ti.max(ti.floor((x[0] - sc.travel_origin[0]) / sc.travel_cell, ti.i32), 0), sc.travel_shape[0] - 1)
    iy = ti.min(ti.max(ti.floor((x[1] - sc.travel_origin[1]) / sc.travel_cell, ti.i32), 0), sc.travel_shape[1] - 1)
    return iy * sc.travel_shape[0] + ix


@ti.kernel
def track_travel(model: ti.template(), state: ti.template(), sc: ti.template(), erosion: ti.template()):
    """After a step: which candidate lists it made stale (the one rebuild rule, module docstring),
    and sc.rebuild when any did. Per node: its step travel and its travel since its own build d_i,
    m; per live segment: its step travel (its corners' largest) into the travel cell of its centre;
    per cell: the largest over its 3 x 3 neighbours; per live free node: that figure at its build
    cell added to its bound B_i, stale once d_i + B_i > ROUND_OFF_FRACTION x margin.
    Without per_node_validity: every list once any node moved half the margin (the rule before)."""
    gx, gy = ti.static(sc.travel_shape[0], sc.travel_shape[1])
    sc.travel[None] = 0.0
    for i_n in range(model.node_count):
        u = state.node_disp[i_n]
        sc.node_step[i_n] = (u - sc.disp_prev[i_n]).norm()
        sc.disp_prev[i_n] = u
    for c in range(sc.travel_cells):
        sc.cell_travel[c] = 0.0
    for i_s in range(sc.segment_count):
        if ti.static(sc.per_node_validity):
            if _segment_alive(state, sc, i_s):
                conn = sc.seg_conn[i_s]
                step = ti.max(sc.node_step[conn[0]], sc.node_step[conn[1]], sc.node_step[conn[2]],
                              sc.node_step[conn[3]])
                x0, x1, x2, x3 = _corners(model, state, conn)
                ti.atomic_max(sc.cell_travel[_travel_cell(sc, 0.25 * (x0 + x1 + x2 + x3))], step)
    for c in range(sc.travel_cells):
        if ti.static(sc.per_node_validity):
            ix = c % gx
            iy = c // gx
            reach = 0.0
            for d in ti.static(range(9)):
                jx = ix + d % 3 - 1
                jy = iy + d // 3 - 1
                if 0 <= jx < gx and 0 <= jy < gy:
                    reach = ti.max(reach, sc.cell_travel[jy * gx + jx])
            sc.cell_reach[c] = reach
    for i_n in range(model.node_count):
        live = model.node_boundary[i_n] != BoundaryKind.FIXED
        if ti.static(erosion):
            live = live and state.node_alive[i_n] != 0
        if live:
            d = (state.node_disp[i_n] - sc.disp_at_build[i_n]).norm()
            ti.atomic_max(sc.travel[None], d)
            if ti.static(sc.per_node_validity):
                sc.bound[i_n] += sc.cell_reach[sc.build_cell[i_n]]
                sc.moved[i_n] = d + sc.bound[i_n]
                if sc.moved[i_n] > ROUND_OFF_FRACTION * sc.margin:
                    sc.stale[i_n] = 1
                    sc.rebuild[None] = 1
    if ti.static(not sc.per_node_validity):
        if sc.travel[None] > 0.5 * sc.margin:
            sc.rebuild[None] = 1
    for i_n in range(model.node_count):
        if ti.static(not sc.per_node_validity):
            if sc.rebuild[None] != 0:
                sc.stale[i_n] = 1
