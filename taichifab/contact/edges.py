"""Edge-to-edge contact: the edges of a meshed projectile against the edges of the fabric's elements.

Node-to-segment contact in both directions (contact.surface: the fabric's nodes on the
projectile's faces, the projectile's nodes on the fabric's segments) misses one configuration:
an edge of the projectile crossing an edge of the fabric between their nodes. A yarn wrapped over
the FSP's front rim has its nodes on the two faces either side of the rim, each pressed no deeper
than its own face allows, while the straight element edge between them cuts through the corner;
the yarn's tension then bears on the one or two nodes next to the rim instead of on the rim
(docs/hard_cases.md: the penetration of the FSP cases, which came at the FSP's edges).

Which edges. The projectile's *feature edges*: edges of its surface whose two faces' normals
differ by more than FEATURE_ANGLE_DEG (the FSP's rim, bevel and facets; a smooth nose's facets
below it do not count). The fabric's edges: every edge of a fabric quad once (fabric_edges), live
while one of its quads is.

The pair (Ericson, Real-Time Collision Detection, 5.1.9: closest points of two segments). For
the fabric edge P(s) = a + s (b - a) and the projectile edge Q(t) = p + t (q - p), the closest
points of the two lines; a pair exists only when both lie strictly inside their segments and the
lines are not near parallel (their directions at least PARALLEL_SIN apart): an end of either edge
is a node, and the node-to-segment contact holds it. The normal is the common perpendicular
(b - a) x (q - p), turned outward of the projectile (the same side as the sum of the two faces'
outward normals), and the separation g = (P - Q) . n is signed: negative once the fabric edge has
passed the projectile's edge line. The overlap is h(s) - g, h the fabric's contact half thickness
at P (the projectile has none); a fabric edge more than half its length beyond the edge line is
not the edge's to hold (its nodes are then inside the steel, and node-on-face pushes them out).
Per fabric edge only the deepest pair acts (one feature edge is in two faces' lists). Its force
is the penalty of contact.surface (k = s m_eff / dt^2, m_eff the reduced mass of the two points,
each side's mass by its weights), with the same Coulomb friction, split over the four nodes by
the points' weights: the forces sum to zero, and their work is in the contact work the integrator
takes.

Broad phase: the candidate list (contact.surface) of the fabric edge's first node, or of its
second when the first has no projectile face on it (a clamped node has no list), whose projectile
faces reach one fabric edge length (and the thickest half thickness) further when edge contact
is on (SurfaceContact(edges=True)), so every face within touching distance of any point of the
edge is on either end's list while the list is valid. Only edges with a projectile face on one
of their nodes' lists are looked at.
"""

import numpy as np

from ..backend import ti
from ..fixed_point import add_contact_force, add_friction_force
from ..timestep import planned_time_step
from .penalty import coulomb_friction, damped_normal_force, mobility, predicted_velocity, reduced_mass

FEATURE_ANGLE_DEG = 15.0
"""A projectile edge is a feature edge when its two faces' normals differ by more than this. The
FSP's rim is 90 deg, its facets 20-30 deg; the 5.56 mm sphere's facets 5-15 deg (below: its node-
on-face contact is already close to the smooth sphere's)."""

PARALLEL_SIN = 0.17
"""sin(10 deg): two edges closer to parallel than this have no edge pair (a fabric edge lying along
a projectile edge touches the faces either side at its nodes; node-on-face holds it)."""

EDGE_STRETCH = 1.1
"""The longest a fabric edge is taken to grow, over its reference length, in the faces' extra
reach (a yarn breaks at a few per cent)."""

CONE_SLACK = 0.02
"""How far (in cosine) the pair's normal may fall outside the edge's normal cone (the faces of a
deformed projectile are warped a little, so their normals are not exactly normal to the edge)."""

BEYOND_FRACTION = 0.5
"""A fabric edge whose line passed the projectile's edge line by more than this fraction of its
length has no edge pair."""


def fabric_edges(quad_conn: np.ndarray, quad_count: int | None = None):
    """Every edge of the fabric's quads once: (nodes (E, 2) int32, quads (E, 2) int32), the quads
    sharing each edge (-1: none; an edge of more than two quads keeps the first two). A
    degenerate quad's repeated corner gives no edge. quad_count: the first quads only (all: None)."""
    conn = np.asarray(quad_conn, dtype=np.int64)[:quad_count]
    if len(conn) == 0:
        return np.zeros((0, 2), np.int32), np.zeros((0, 2), np.int32)
    ends = np.stack([conn, np.roll(conn, -1, axis=1)], axis=2).reshape(-1, 2)
    quad = np.repeat(np.arange(len(conn)), 4)
    real = ends[:, 0] != ends[:, 1]
    ends, quad = np.sort(ends[real], axis=1), quad[real]
    order = np.lexsort((quad, ends[:, 1], ends[:, 0]))
    ends, quad = ends[order], quad[order]
    first = np.ones(len(ends), dtype=bool)
    first[1:] = np.any(ends[1:] != ends[:-1], axis=1)
    start = np.flatnonzero(first)
    quads = np.full((len(start), 2), -1, dtype=np.int64)
    quads[:, 0] = quad[start]
    second = start + 1
    shared = second < len(ends)
    shared[shared] = ~first[second[shared]]
    quads[shared, 1] = quad[second[shared]]
    return ends[start].astype(np.int32), quads.astype(np.int32)


def face_normals(faces: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Unit normals (F, 3) of quad faces from their diagonals (outward for the projectile's)."""
    x = positions[np.asarray(faces, dtype=np.int64)]
    n = np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 1])
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)


def feature_edges(faces: np.ndarray, positions: np.ndarray, angle_deg: float = FEATURE_ANGLE_DEG):
    """The projectile's feature edges, per face: (mask (F,) int32, bit k set when the face's edge
    k -> k+1 is one; neighbour (F, 4) int32, the other face on each edge, -1 when none).
    faces (F, 4) node ids (the surface of a closed solid, outward normals); positions (N, 3) m."""
    faces = np.asarray(faces, dtype=np.int64)
    mask = np.zeros(len(faces), dtype=np.int32)
    neighbour = np.full((len(faces), 4), -1, dtype=np.int32)
    if len(faces) == 0:
        return mask, neighbour
    normal = face_normals(faces, positions)
    owners: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for f, quad in enumerate(faces):
        for k in range(4):
            a, b = int(quad[k]), int(quad[(k + 1) % 4])
            if a != b:
                owners.setdefault((min(a, b), max(a, b)), []).append((f, k))
    cos_limit = np.cos(np.radians(angle_deg))
    for pair in owners.values():
        if len(pair) != 2:
            continue
        (f1, k1), (f2, k2) = pair
        neighbour[f1, k1], neighbour[f2, k2] = f2, f1
        if float(normal[f1] @ normal[f2]) < cos_limit:
            mask[f1] |= 1 << k1
            mask[f2] |= 1 << k2
    return mask, neighbour


@ti.data_oriented
class EdgeSet:
    """The static data of edge-to-edge contact (module docstring), for SurfaceContact(edges=True).

    edge_nodes (E,) 2-vectors, the fabric edges' node ids; edge_quads (E,) 2-vectors, their quads
    (-1: none); face_mask (F,) feature-edge bits of each projectile face; face_neighbour (F,)
    4-vectors, the other face of each edge; first_face: the segment id of face 0 (the fabric quads
    come first); reach m: how much further the projectile faces reach on the fabric nodes' lists
    (EDGE_STRETCH x the longest fabric edge, plus the thickest half thickness)."""

    def __init__(self, model, solid_faces: np.ndarray):
        from .. import backend

        ends, quads = fabric_edges(model.mesh.quad_conn, model.quad_count)
        mask, neighbour = feature_edges(solid_faces, model.node_ref_np)
        ref = model.node_ref_np
        longest = float(np.max(np.linalg.norm(ref[ends[:, 1]] - ref[ends[:, 0]], axis=1))) if len(ends) else 0.0
        self.reach = EDGE_STRETCH * longest + float(np.max(model.node_half_thickness_np))
        self.edge_count = len(ends)
        self.feature_count = int(sum(bin(int(m)).count("1") for m in mask)) // 2
        self.first_face = int(model.quad_count)
        self.edge_nodes = ti.Vector.field(2, ti.i32, shape=max(len(ends), 1))
        self.edge_quads = ti.Vector.field(2, ti.i32, shape=max(len(ends), 1))
        self.face_mask = ti.field(ti.i32, shape=max(len(mask), 1))
        self.face_neighbour = ti.Vector.field(4, ti.i32, shape=max(len(mask), 1))
        if len(ends):
            backend.load(self.edge_nodes, ends)
            backend.load(self.edge_quads, quads)
        if len(mask):
            backend.load(self.face_mask, mask)
            backend.load(self.face_neighbour, neighbour)


@ti.func
def _edge_alive(state, es, i_edge, erosion: ti.template()):
    """A fabric edge lives while one of its quads does."""
    alive = True
    if ti.static(erosion):
        q = es.edge_quads[i_edge]
        alive = state.quad_alive[q[0]] != 0
        if q[1] >= 0:
            alive = alive or state.quad_alive[q[1]] != 0
    return alive


@ti.func
def _normal(state, conn):
    """Unit normal of a quad face from its diagonals (current positions)."""
    return (state.node_pos[conn[2]] - state.node_pos[conn[0]]).cross(
        state.node_pos[conn[3]] - state.node_pos[conn[1]]).normalized()


@ti.func
def _push_edges(model, state, sc, a, b, s, p, q, t, depth, nrm, dt, friction: ti.template()):
    """Penalty (and friction) force between the fabric edge a-b at s and the projectile edge p-q at
    t (weights 1 - s, s and 1 - t, t), depth m along the unit normal nrm (out of the projectile)."""
    m_f = (1.0 - s) * model.node_mass[a] + s * model.node_mass[b]
    m_p = (1.0 - t) * model.node_mass[p] + t * model.node_mass[q]
    m_eff = reduced_mass(m_f, (1.0 - s) * mobility(model, a) + s * mobility(model, b),
                         m_p, (1.0 - t) * mobility(model, p) + t * mobility(model, q))
    k = sc.penalty_scale * m_eff / (dt * dt)
    fn = k * depth
    if ti.static(sc.damping > 0.0):
        v_rel = ((1.0 - s) * state.node_vel[a] + s * state.node_vel[b] - (1.0 - t) * state.node_vel[p]
                 - t * state.node_vel[q])
        fn = damped_normal_force(fn, k, m_eff, v_rel.dot(nrm), sc.damping)
    f = fn * nrm
    if ti.static(friction):
        inv_a, v_a = predicted_velocity(model, state, a, dt)
        inv_b, v_b = predicted_velocity(model, state, b, dt)
        inv_p, v_p = predicted_velocity(model, state, p, dt)
        inv_q, v_q = predicted_velocity(model, state, q, dt)
        inv = ((1.0 - s) ** 2 * inv_a + s * s * inv_b + (1.0 - t) ** 2 * inv_p + t * t * inv_q)
        v_rel = (1.0 - s) * v_a + s * v_b - (1.0 - t) * v_p - t * v_q
        sliding, f_friction = coulomb_friction(sc.friction, fn, nrm, v_rel, inv, dt)
        if sliding:
            f += f_friction
            add_friction_force(state, a, (1.0 - s) * f_friction)
            add_friction_force(state, b, s * f_friction)
            add_friction_force(state, p, -(1.0 - t) * f_friction)
            add_friction_force(state, q, -t * f_friction)
    add_contact_force(state, a, (1.0 - s) * f)
    add_contact_force(state, b, s * f)
    add_contact_force(state, p, -(1.0 - t) * f)
    add_contact_force(state, q, -t * f)
    h = (1.0 - s) * model.node_half_thickness[a] + s * model.node_half_thickness[b]
    if h > 0.0:
        ratio = ti.f64(depth / h)
        ti.atomic_max(sc.max_overlap_ratio[None], ratio)
        ti.atomic_max(state.sample_overlap_ratio[None], ratio)
        ti.atomic_max(sc.max_overlap_ratio_projectile[None], ratio)
    state.contact_nodes[None] += 1
    state.projectile_contacts[None] += 1


@ti.kernel
def edge_contact_forces(model: ti.template(), state: ti.template(), sc: ti.template(), es: ti.template(),
                        friction: ti.template(), erosion: ti.template()):
    """The deepest edge pair of every live fabric edge with a projectile face on one of its nodes'
    candidate lists (module docstring), into node_force_contact."""
    dt = state.dt_prev[None]
    if dt <= 0.0:
        dt = planned_time_step(model, state, False)  # the first step
    for i_edge in range(es.edge_count):
        ends = es.edge_nodes[i_edge]
        a = ends[0]
        b = ends[1]
        # the faces come from one end's list (either reaches the whole edge); the second end's
        # when the first has none or no list (a clamped node is never gathered)
        lister = a
        if sc.solid_count[a] == 0:
            lister = b
        if sc.solid_count[lister] > 0 and _edge_alive(state, es, i_edge, erosion):
            xa = state.node_pos[a]
            d1 = state.node_pos[b] - xa
            len1 = d1.norm()
            best_depth = 0.0
            best_s = 0.0
            best_t = 0.0
            best_p = -1
            best_q = -1
            best_n = ti.Vector([0.0, 0.0, 1.0])
            x_list = state.node_pos[lister]
            for j in range(sc.candidate_count[lister]):
                i_e = sc.candidates[lister, j]
                if sc.seg_quad[i_e] < 0:
                    sphere = sc.seg_sphere[i_e]
                    if (x_list - ti.Vector([sphere[0], sphere[1], sphere[2]])).norm_sqr() < sphere[3] * sphere[3]:
                        f = i_e - es.first_face
                        mask = es.face_mask[f]
                        conn = sc.seg_conn[i_e]
                        for k in ti.static(range(4)):
                            if (mask >> k) & 1:
                                p = conn[k]
                                q = conn[(k + 1) % 4]
                                xp = state.node_pos[p]
                                d2 = state.node_pos[q] - xp
                                r = xa - xp
                                aa = d1.dot(d1)
                                ee = d2.dot(d2)
                                bb = d1.dot(d2)
                                cc = d1.dot(r)
                                ff = d2.dot(r)
                                denom = aa * ee - bb * bb
                                if denom > PARALLEL_SIN * PARALLEL_SIN * aa * ee:
                                    s = (bb * ff - cc * ee) / denom
                                    t = (aa * ff - bb * cc) / denom
                                    if 0.0 < s < 1.0 and 0.0 < t < 1.0:
                                        nrm = d1.cross(d2).normalized()
                                        n1 = _normal(state, conn)
                                        n2 = _normal(state, sc.seg_conn[es.first_face + es.face_neighbour[f][k]])
                                        if nrm.dot(n1 + n2) < 0.0:
                                            nrm = -nrm
                                        # the edge is the body's nearest feature only along the
                                        # normals between its two faces' (its normal cone)
                                        cone = n1.dot(n2) - CONE_SLACK
                                        g = (xa + s * d1 - xp - t * d2).dot(nrm)
                                        h = (1.0 - s) * model.node_half_thickness[a] + s * model.node_half_thickness[b]
                                        depth = h - g
                                        if (depth > best_depth and g > -BEYOND_FRACTION * len1
                                                and nrm.dot(n1) >= cone and nrm.dot(n2) >= cone):
                                            best_depth = depth
                                            best_s = s
                                            best_t = t
                                            best_p = p
                                            best_q = q
                                            best_n = nrm
            if best_p >= 0:
                _push_edges(model, state, sc, a, b, best_s, best_p, best_q, best_t, best_depth, best_n, dt,
                            friction)
