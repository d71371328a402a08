"""Edge-to-edge contact (contact/edges.py) and the penalty's reduced mass against immovable nodes
(contact/penalty.py), on a 1 mm steel cube and one fabric quad (h = 0.1 mm, the wall of
verification.harness.solid_model)."""

import numpy as np

MM = 1e-3
BISECTOR = np.array([1.0, 0.0, 1.0]) / np.sqrt(2.0)  # outward between the cube's top (z) and x faces


def _cube_and_quad(nodes_mm, edges: bool, boundary=None, damping: float = 0.0, cube_velocity=None):
    """The elastic 1 mm cube (2 x 2 x 2 hexahedra, [0, 1] mm^3) and one fabric quad at ``nodes_mm``
    (4, 3); every face is on every node's list (2 mm margin). After one force evaluation at rest, what
    it measured as host data (each call starts Taichi afresh, which frees the fields of the call
    before): force (N, 3) N, overlap (the largest overlap ratio), feature and fabric edge counts,
    node masses (N,) kg, reference positions (N, 3) m and the fabric's node count."""
    from taichifab.contact.identity import contact_identity
    from taichifab.contact.surface import SurfaceContact
    from taichifab.geometry.mesh import FabricMesh
    from taichifab.integrator import Integrator
    from taichifab.verification.harness import solid_model
    from taichifab.verification.projectile import STEEL_RHO, box_mesh, solid_projectile

    wall = FabricMesh(node_position=np.asarray(nodes_mm, dtype=float) * MM, node_ply=np.zeros(4, np.int32),
                      node_boundary=np.zeros(4, np.int8) if boundary is None else np.asarray(boundary, np.int8),
                      quad_conn=np.array([[0, 1, 2, 3]], np.int32), quad_ply=np.zeros(1, np.int32),
                      quad_axis=np.array([[1.0, 0.0]]))
    model, state, _ = solid_model(solid_projectile(box_mesh((MM, MM, MM), (2, 2, 2)), STEEL_RHO, rigid=False),
                                  wall=wall)
    contact = SurfaceContact(model, contact_identity(wall, model.solid_faces, model.node_count), None, 0.5, 0.0,
                             margin=2 * MM, edges=edges, damping=damping)
    if cube_velocity is not None:  # every node of the cube at this velocity, m/s
        from taichifab import backend

        v = np.zeros((model.node_count, 3))
        v[model.fabric_node_count:] = cube_velocity
        backend.load(state.node_vel, v)
    Integrator(model, state, contact).forces()
    corner = model.fabric_node_count + int(np.argmin(np.linalg.norm(model.node_ref_np[model.fabric_node_count:] - MM,
                                                                   axis=1)))
    edge_set = contact.edges
    return dict(force=state.node_force_contact.to_numpy(), overlap=float(contact.max_overlap_ratio[None]),
                features=edge_set.feature_count if edge_set else 0, edges=edge_set.edge_count if edge_set else 0,
                mass=model.node_mass.to_numpy(), ref=model.node_ref_np.copy(), fabric_nodes=model.fabric_node_count,
                corner_force=state.node_force_contact.to_numpy()[corner])


def _over_the_edge(shift_mm: float = 0.0):
    """A quad wrapped over the cube's top edge along y (x = z = 1 mm): its nodes 0.05 mm onto the top
    face and the x face, its x-edges cutting the corner 0.106 mm deep (shifted out along the
    bisector by shift_mm)."""
    base = np.array([[0.8, 0.4, 1.05], [1.05, 0.4, 0.8], [1.05, 0.6, 0.8], [0.8, 0.6, 1.05]])
    return base + shift_mm * BISECTOR


def _corner_depth(nodes_mm) -> float:
    """mm: how far the corner line (x = z = 1) lies outside the quad's edge 0 -> 1, along the bisector
    (positive: the edge cuts through the cube)."""
    a = np.asarray(nodes_mm)[0]
    return float((np.array([1.0, a[1], 1.0]) - a) @ BISECTOR)


def test_fabric_edges_are_each_edge_once_with_its_quads():
    from taichifab.contact.edges import fabric_edges

    # two quads side by side and a triangle (corner 3 = corner 2) on the second's far side
    conn = np.array([[0, 1, 4, 3], [1, 2, 5, 4], [2, 6, 5, 5]])
    ends, quads = fabric_edges(conn)
    assert len(ends) == 7 + 2  # the two quads' seven edges, the triangle's two new ones
    as_set = {tuple(e): tuple(q) for e, q in zip(ends.tolist(), quads.tolist())}
    assert as_set[(1, 4)] == (0, 1) and as_set[(2, 5)] == (1, 2) and as_set[(0, 1)] == (0, -1)
    assert all(a < b for a, b in ends.tolist())


def test_the_cube_has_its_twelve_edges_as_feature_edges_and_no_others():
    from taichifab.contact.edges import feature_edges
    from taichifab.verification.projectile import box_mesh

    mesh = box_mesh((MM, MM, MM), (2, 2, 2))
    faces = mesh.boundary_faces()
    mask, neighbour = feature_edges(faces, mesh.nodes)
    bits = sum(bin(int(m)).count("1") for m in mask)
    assert bits == 2 * 24  # 12 cube edges of 2 element edges each, seen from both faces
    assert np.all(neighbour >= 0)  # a closed surface: every edge has its other face


def test_an_edge_cutting_the_corner_is_pushed_out_along_the_bisector_by_its_depth():
    """Without edge contact only the two nodes' face contacts act (0.05 mm each); with it, each of the
    quad's two x-edges adds a pair at the corner, of overlap h + 0.106 mm, along the outward
    bisector; the contact forces still sum to zero, and the overlap is reported."""
    nodes = _over_the_edge()
    h = 0.1
    off = _cube_and_quad(nodes, edges=False)
    on = _cube_and_quad(nodes, edges=True)
    f_off, f_on = off["force"], on["force"]
    extra = (f_on - f_off)[:4].sum(axis=0)
    assert np.linalg.norm(extra) > 0.5 * np.linalg.norm(f_off[:4].sum(axis=0))
    assert np.allclose(extra / np.linalg.norm(extra), BISECTOR, atol=1e-6)
    assert np.allclose(f_on.sum(axis=0), 0.0, atol=1e-9 * np.abs(f_on).max())
    assert abs(on["overlap"] - (h + _corner_depth(nodes)) / h) < 1e-6
    assert off["overlap"] < 0.51  # the nodes' own 0.05 mm
    assert on["features"] == 24 and on["edges"] == 4


def test_edges_clear_of_the_corner_by_their_thickness_feel_nothing():
    """Moved out along the bisector, the edge pair's overlap falls as h - (shift - corner depth) and
    is gone once the quad clears the corner by its half thickness."""
    h = 0.1
    for shift, touching in ((0.15, True), (0.25, False)):
        nodes = _over_the_edge(shift)
        gap = shift - _corner_depth(_over_the_edge())
        run = _cube_and_quad(nodes, edges=True)
        if touching:
            assert abs(run["overlap"] - (h - gap) / h) < 1e-6
        else:
            assert h - gap < 0 and np.abs(run["force"]).max() == 0.0


def test_a_corner_pressed_into_a_clamped_quad_meets_its_own_mass_not_the_quads():
    """The cube's top corner node pressed 0.05 mm into a quad whose nodes are all clamped: the penalty's
    reduced mass is the corner node's own (the clamped nodes cannot move); before, it was the
    reduced mass of the corner and the quad's weighted mass, as if the clamp could give way (the
    FSP's corner driven into the clamp of the small 70 deg case: docs/hard_cases.md)."""
    from taichifab.geometry.mesh import BoundaryKind

    c = np.array([1.0, 1.0, 1.05])  # 0.05 mm over the corner, the quad normal to the cube's diagonal
    u1, u2 = np.array([1.0, -1.0, 0.0]) / np.sqrt(2.0), np.array([1.0, 1.0, -2.0]) / np.sqrt(6.0)
    quad = np.array([c - 0.4 * u2, c + 0.4 * u1, c + 0.4 * u2, c - 0.4 * u1])  # its nodes clear of the cube
    run = _cube_and_quad(quad, edges=False)
    free, mass = run["force"], run["mass"]
    fixed = _cube_and_quad(quad, edges=False, boundary=np.full(4, BoundaryKind.FIXED))["force"]
    solid = run["ref"][run["fabric_nodes"]:]
    corner = run["fabric_nodes"] + int(np.argmin(np.linalg.norm(solid - MM, axis=1)))
    touched = np.flatnonzero(np.abs(free).max(axis=1) > 0)
    assert corner in touched and set(touched) <= {0, 1, 2, 3, corner}  # the corner's pair alone
    m_corner, m_quad = mass[corner], mass[0]  # one quad: its four nodes alike, weights summing to one
    f_free, f_fixed = np.linalg.norm(free[corner]), np.linalg.norm(fixed[corner])
    assert abs(f_fixed / f_free - (m_corner + m_quad) / m_quad) < 1e-6 * (m_corner + m_quad) / m_quad


def test_damping_takes_its_share_of_critical_off_the_approach_and_never_pulls():
    """The corner over a free quad (the test above), the cube moving toward the quad at v: the
    damped normal force is the spring's less 2 zeta sqrt(k m_eff) v_rel (v_rel < 0 approaching, so
    it adds), linear in v; moving apart fast enough, the pair pulls nothing (zero, not negative)."""
    c = np.array([1.0, 1.0, 1.05])
    u1, u2 = np.array([1.0, -1.0, 0.0]) / np.sqrt(2.0), np.array([1.0, 1.0, -2.0]) / np.sqrt(6.0)
    quad = np.array([c - 0.4 * u2, c + 0.4 * u1, c + 0.4 * u2, c - 0.4 * u1])
    normal = np.ones(3) / np.sqrt(3.0)  # out of the quad toward the cube is -normal
    forces = {}
    for damping, speed in ((0.0, 0.0), (0.2, 10.0), (0.2, 20.0), (0.2, -1e4)):
        forces[damping, speed] = _cube_and_quad(quad, edges=False, damping=damping,
                                                cube_velocity=speed * normal)["corner_force"]
    spring = np.linalg.norm(forces[0.0, 0.0])
    added_10 = np.linalg.norm(forces[0.2, 10.0]) - spring
    added_20 = np.linalg.norm(forces[0.2, 20.0]) - spring
    assert added_10 > 0.0 and abs(added_20 / added_10 - 2.0) < 1e-6
    assert np.linalg.norm(forces[0.2, -1e4]) == 0.0


def _quad_thrown_at_the_edge(edges: bool, speed: float = 5.0, steps: int = 1500, penalty_scale: float = 0.5) -> dict:
    """A free quad whose two 1 mm edges cross the cube's top edge (x = z = 1 mm) at their middles (at y =
    0.6 and 0.9 mm), 0.15 mm out along the bisector (its half thickness is 0.1 mm), its nodes 0.46 mm
    off the cube's faces and no node of the cube's edge (y = 0, 0.5, 1 mm) under it: only an edge
    pair can touch it. Thrown at the cube along -bisector at ``speed`` m/s, frictionless,
    undamped; ``steps`` central-difference steps with the energy accounts every step. Host data: the
    quad's velocity along the bisector at the end, m/s, its initial kinetic energy, J, and the sums at
    the end (kinetic, internal + hourglass, contact work), J, and the largest contact work seen."""
    from taichifab import backend
    from taichifab.contact.identity import contact_identity
    from taichifab.contact.surface import SurfaceContact
    from taichifab.geometry.mesh import FabricMesh
    from taichifab.integrator import Integrator
    from taichifab.verification.harness import solid_model
    from taichifab.verification.projectile import STEEL_RHO, box_mesh, solid_projectile

    along = np.array([1.0, 0.0, -1.0]) / np.sqrt(2.0)  # the quad's edges cross the cube's edge along this
    centre = np.array([1.0, 0.0, 1.0]) + 0.15 * BISECTOR
    nodes_mm = np.array([centre + y * np.array([0.0, 1.0, 0.0]) + s * along
                         for y, s in ((0.6, -0.5), (0.6, 0.5), (0.9, 0.5), (0.9, -0.5))])
    wall = FabricMesh(node_position=nodes_mm * MM, node_ply=np.zeros(4, np.int32), node_boundary=np.zeros(4, np.int8),
                      quad_conn=np.array([[0, 1, 2, 3]], np.int32), quad_ply=np.zeros(1, np.int32),
                      quad_axis=np.array([[1.0, 0.0]]))
    model, state, _ = solid_model(solid_projectile(box_mesh((MM, MM, MM), (2, 2, 2)), STEEL_RHO, rigid=False),
                                  wall=wall)
    contact = SurfaceContact(model, contact_identity(wall, model.solid_faces, model.node_count), None, penalty_scale,
                             0.0, margin=2 * MM, edges=edges)
    v = np.zeros((model.node_count, 3))
    v[:model.fabric_node_count] = -speed * BISECTOR
    backend.load(state.node_vel, v)
    integrator = Integrator(model, state, contact)
    largest_work = 0.0
    for _ in range(steps):
        integrator.forces(want_energy=True)
        integrator.advance(want_energy=True)
        largest_work = max(largest_work, abs(float(state.contact_work[None])))
    mass = model.node_mass.to_numpy()
    vel = state.node_vel.to_numpy()
    quad = slice(0, model.fabric_node_count)
    return dict(quad_speed=float(np.mean(vel[quad] @ BISECTOR)),
                initial=0.5 * float(mass[quad].sum()) * speed ** 2,
                kinetic=float(state.part_kinetic.to_numpy().sum()),
                internal=float(state.part_internal.to_numpy().sum() + state.part_hourglass.to_numpy().sum()),
                contact_work=float(state.contact_work[None]), largest_work=largest_work,
                time=float(state.time[None]))


def test_an_edge_pair_gives_back_the_energy_it_took():
    """The quad thrown at the cube's edge, which only an edge pair can see: with edge contact it bounces
    off (the cube takes its share of the momentum and rings), and once apart the bodies' kinetic and
    strain energy hold the quad's initial kinetic energy (the penalty is a conservative spring, its
    force the gradient of k d^2 / 2 along the segments' common perpendicular); without edge contact
    the quad flies through the corner untouched.

    The contact forces' net work, the account the energy balance reads, is back near nothing once
    apart; at the default penalty scale (0.5) the trapezoidal work of a pair that enters and leaves
    within a few steps of its stiff spring (omega dt = sqrt(s)) misses by about 1 % (measured 1.2 %
    here; a cube corner on a quad, node-to-segment, 0.5 %), and by 0.15 % at s = 0.05."""
    off = _quad_thrown_at_the_edge(edges=False)
    assert abs(off["quad_speed"] + 5.0) < 1e-9 and off["largest_work"] == 0.0
    for scale, work_tolerance in ((0.5, 0.02), (0.05, 0.003)):
        on = _quad_thrown_at_the_edge(edges=True, steps=2500, penalty_scale=scale)
        assert on["quad_speed"] > 3.0  # bounced back out along the bisector (4.4 m/s for an elastic collision of the two masses)
        assert on["largest_work"] > 0.3 * on["initial"]  # the pair took a real share while it acted
        assert abs(on["contact_work"]) < work_tolerance * on["initial"]
        assert abs(on["kinetic"] + on["internal"] - on["initial"]) < 5e-3 * on["initial"]
