"""Meshed projectiles: the hexahedron, the rigid body, pose and aim, contact with the fabric."""

import numpy as np
import pytest

from taichifab import simulator
from taichifab.config import load_config
from taichifab.elements.hex_reference import (hex_gauss_points, hex_reference, hourglass_stiffness, lame,
                                              lumped_hex_mass, svk_forces, svk_forces_full)
from taichifab.errors import ConfigError
from taichifab.geometry.projectile import pose_rotation, uses_mesh
from taichifab.verification.harness import solid_model
from taichifab.verification.projectile import (STEEL_RHO, bar_wave_speed, box_mesh, hertz_impact, hex_patch_residual,
                                               solid_projectile)

from conftest import meso_scene, tiny_scene

STUDY = ["projectile.mass_g=1.1", "projectile.diameter_mm=null"]


def _random_hex(seed=1):
    mesh = box_mesh((1e-3, 1.2e-3, 0.8e-3), (1, 1, 1))
    rng = np.random.default_rng(seed)
    mesh.nodes += 0.15e-3 * rng.uniform(-1, 1, mesh.nodes.shape)
    return mesh


def test_svk_reference_forces_are_the_energy_gradient():
    mesh = _random_hex()
    ref = hex_reference(mesh.nodes, mesh.hexes)
    lam, mu = lame(210e9, 0.3)
    rng = np.random.default_rng(2)
    u = 2e-5 * rng.normal(size=(8, 3))
    f, w = svk_forces(u, ref.B[0], ref.volume[0], lam, mu)
    h = 1e-12
    for a, i in [(0, 0), (3, 2), (6, 1)]:
        up = u.copy()
        up[a, i] += h
        um = u.copy()
        um[a, i] -= h
        grad = (svk_forces(up, ref.B[0], ref.volume[0], lam, mu)[1] - svk_forces(um, ref.B[0], ref.volume[0], lam, mu)[1]) / (2 * h)
        assert f[a, i] == pytest.approx(-grad, rel=1e-5)


def _assert_kernel_gave(model, state, conn, local, energy):
    """The kernel's nodal forces are the reference's element forces ``local`` (8, 3) on the nodes
    ``conn``, and its strain energy the reference's ``energy`` (J)."""
    expected = np.zeros((model.node_count, 3))
    expected[conn] = local
    got = state.node_force_int.to_numpy()
    assert np.abs(got - expected).max() < 1e-9 * np.abs(expected).max()
    assert float(state.part_internal[model.projectile_part]) == pytest.approx(energy, rel=1e-9)


@pytest.mark.parametrize("formulation", ["full", "one_point"])
def test_hex_kernel_matches_the_reference_under_large_rotation(formulation):
    from taichifab import backend
    from taichifab.elements.hexahedron import hex_forces, hex_forces_full

    mesh = _random_hex()
    model, state, _ = solid_model(solid_projectile(mesh, STEEL_RHO, rigid=False, formulation=formulation))
    lam, mu = lame(210e9, 0.3)
    c, s = np.cos(0.7), np.sin(0.7)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    stretch = np.diag([1.002, 0.999, 1.001])
    x = mesh.nodes @ (R @ stretch).T + 1e-3
    u = x - mesh.nodes
    backend.load(state.node_disp, u)
    (hex_forces_full if formulation == "full" else hex_forces)(model, state, model.hexes, 1)
    conn = mesh.hexes[0]
    if formulation == "full":
        gauss = hex_gauss_points(mesh.nodes, mesh.hexes)
        local, w = svk_forces_full(u[conn], gauss.B[0], gauss.weight[0], lam, mu)
    else:
        ref = hex_reference(mesh.nodes, mesh.hexes)
        local, w = svk_forces(u[conn], ref.B[0], ref.volume[0], lam, mu)
    # a rotated homogeneous stretch: no hourglass force, the forces are St Venant-Kirchhoff's
    _assert_kernel_gave(model, state, conn, local, w)
    assert float(state.part_hourglass[model.projectile_part]) < 1e-12 * w


def test_full_hex_kernel_is_the_eight_point_energy_gradient_of_any_displacement():
    """Under a displacement with every hourglass mode in it, the fully integrated kernel gives the
    eight-point reference's forces and energy (which are that energy's gradient), and no
    hourglass energy; the one-point element's energy differs by the modes it does not see."""
    from taichifab import backend
    from taichifab.elements.hexahedron import hex_forces_full

    mesh = _random_hex(seed=4)
    model, state, _ = solid_model(solid_projectile(mesh, STEEL_RHO, rigid=False))
    lam, mu = lame(210e9, 0.3)
    rng = np.random.default_rng(5)
    u = 3e-6 * rng.normal(size=(8, 3))
    backend.load(state.node_disp, u)
    state.part_internal.fill(0.0)
    state.part_hourglass.fill(0.0)
    hex_forces_full(model, state, model.hexes, 1)
    gauss = hex_gauss_points(mesh.nodes, mesh.hexes)
    conn = mesh.hexes[0]
    local, w = svk_forces_full(u[conn], gauss.B[0], gauss.weight[0], lam, mu)
    _assert_kernel_gave(model, state, conn, local, w)
    assert float(state.part_hourglass[model.projectile_part]) == 0.0
    h = 1e-13
    for a, i in [(1, 0), (5, 2), (7, 1)]:
        up, um = u[conn].copy(), u[conn].copy()
        up[a, i] += h
        um[a, i] -= h
        grad = (svk_forces_full(up, gauss.B[0], gauss.weight[0], lam, mu)[1]
                - svk_forces_full(um, gauss.B[0], gauss.weight[0], lam, mu)[1]) / (2 * h)
        assert local[a, i] == pytest.approx(-grad, rel=1e-4)
    ref = hex_reference(mesh.nodes, mesh.hexes)
    assert svk_forces(u[conn], ref.B[0], ref.volume[0], lam, mu)[1] < 0.9 * w  # one point misses the modes' energy


def test_gauss_points_reproduce_linear_fields_and_the_volume_of_the_shipped_meshes():
    from taichifab.geometry import projectile_mesh as pm

    d = 5.46e-3
    for mesh in (pm.fsp_mesh(d, 6.35e-3, 35.0, 0.3e-3, 4, 3, 10), pm.conical_mesh(d, 1.5 * d, 45.0, 4, 3, 10)):
        gauss = hex_gauss_points(mesh.nodes, mesh.hexes)
        ref = hex_reference(mesh.nodes, mesh.hexes)
        x = mesh.nodes[mesh.hexes]  # (H, 8, 3)
        assert np.allclose(gauss.weight.sum(axis=1), ref.volume, rtol=1e-12)
        assert np.abs(gauss.B.sum(axis=2)).max() < 1e-9 / d
        assert np.allclose(np.einsum("hgai,haj->hgij", gauss.B, x), np.eye(3), atol=1e-9)


def _linear_stiffness(B: np.ndarray, weight: np.ndarray, lam: float, mu: float) -> np.ndarray:
    """Small-strain stiffness (H, 24, 24), N/m, of hexahedra integrated at points with gradients
    B (H, P, 8, 3) and weights (H, P): K_ai,bj = sum_p w (lam B_ai B_bj + mu (B_aj B_bi + d_ij B_a.B_b))."""
    K = (lam * np.einsum("hp,hpai,hpbj->haibj", weight, B, B)
         + mu * np.einsum("hp,hpaj,hpbi->haibj", weight, B, B)
         + mu * np.einsum("hp,hpak,hpbk,ij->haibj", weight, B, B, np.eye(3)))
    return K.reshape(len(B), 24, 24)


def test_full_integration_keeps_the_stable_step_of_the_one_point_element():
    """The critical step 2 / omega_max of the whole .22 FSP and conical-nose meshes (assembled
    small-strain stiffness, lumped masses) is above the step's L / c for both formulations, with
    a margin, so any safety factor below 1 is stable (full integration lowers it by about 5 %:
    FSP 63.1 -> 60.2 ns against L / c = 49.3 ns)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.linalg import eigsh

    from taichifab.geometry import projectile_mesh as pm

    lam, mu = lame(207e9, 0.29)
    rho = 7830.0
    c = np.sqrt((lam + 2.0 * mu) / rho)
    d = 5.46e-3
    for mesh in (pm.fsp_mesh(d, 6.35e-3, 35.0, 0.3e-3, 4, 3, 10), pm.conical_mesh(d, 1.5 * d, 45.0, 4, 3, 10)):
        ref = hex_reference(mesh.nodes, mesh.hexes)
        gauss = hex_gauss_points(mesh.nodes, mesh.hexes)
        k_hg = hourglass_stiffness(0.05, lam + 2.0 * mu, ref)
        one = _linear_stiffness(ref.B[:, None], ref.volume[:, None], lam, mu)
        one += np.einsum("h,hka,hkb,ij->haibj", k_hg, ref.gamma, ref.gamma, np.eye(3)).reshape(-1, 24, 24)
        full = _linear_stiffness(gauss.B, gauss.weight, lam, mu)
        mass = np.repeat(lumped_hex_mass(len(mesh.nodes), mesh.hexes, rho * ref.volume), 3)
        dofs = (3 * mesh.hexes[:, :, None] + np.arange(3)).reshape(-1, 24)
        rows = np.broadcast_to(dofs[:, :, None], one.shape).ravel()
        cols = np.broadcast_to(dofs[:, None, :], one.shape).ravel()
        scale = 1.0 / np.sqrt(mass)
        step = {}
        for name, K_e in (("one_point", one), ("full", full)):
            K = coo_matrix((K_e.ravel() * scale[rows] * scale[cols], (rows, cols)), shape=(len(mass),) * 2).tocsr()
            step[name] = 2.0 / np.sqrt(eigsh(K, k=1, which="LA", return_eigenvectors=False)[0])
        assert step["one_point"] > 1.1 * ref.length.min() / c and step["full"] > 1.1 * ref.length.min() / c


@pytest.mark.parametrize("formulation", ["full", "one_point"])
def test_patch_test(formulation):
    r = hex_patch_residual(formulation=formulation)
    assert r["force_ratio"] < 1e-9 and r["hourglass_ratio"] < 1e-9


def test_bar_speed():
    b = bar_wave_speed()
    assert b["speed"] == pytest.approx(b["expected"], rel=0.02)


@pytest.mark.parametrize("formulation", ["full", "one_point"])
def test_elastic_free_flight_conserves_momentum_and_energy(formulation):
    from taichifab.geometry.projectile_mesh import rcc_mesh

    mesh = rcc_mesh(5.58e-3, 5.58e-3, 0.2e-3)
    solid = solid_projectile(mesh, 8000.0, rigid=False, formulation=formulation)
    model, state, integ = solid_model(solid)
    rng = np.random.default_rng(3)
    v = np.tile([10.0, -5.0, 300.0], (model.node_count, 1)) + rng.normal(0.0, 2.0, (model.node_count, 3))
    state.set_node_velocity(v)
    m = model.node_mass_np
    p0 = (m[:, None] * v).sum(axis=0)
    energies = []
    for k in range(300):
        integ.step(want_energy=k % 50 == 0)
        if k % 50 == 0:
            p = model.projectile_part
            energies.append(float(state.part_kinetic[p] + state.part_internal[p] + state.part_hourglass[p]))
            assert np.allclose(state.part_momentum[p].to_numpy(), p0, rtol=1e-12, atol=1e-15)
    e = np.array(energies)
    assert np.abs(e - e[0]).max() < 1e-4 * e[0]  # vibrating: central difference bounded at O(dt^2)
    assert float(state.part_internal[model.projectile_part]) > 0.0  # it did vibrate


def _torque_free_rotation(inertia_body, omega0, t_end):
    """Attitude R(t_end) of a free rigid body (world-frame L constant, omega = R I^-1 R^T L) from an
    independent high-accuracy integration of dR/dt = [omega] R."""
    from scipy.integrate import solve_ivp

    inertia_inv = np.linalg.inv(inertia_body)
    L = inertia_body @ omega0

    def rate(_t, y):
        R = y.reshape(3, 3)
        w = R @ inertia_inv @ R.T @ L
        W = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
        return (W @ R).ravel()

    sol = solve_ivp(rate, (0.0, t_end), np.eye(3).ravel(), method="DOP853", rtol=1e-12, atol=1e-12)
    return sol.y[:, -1].reshape(3, 3)


def test_spinning_rigid_body_follows_eulers_equations():
    from taichifab.geometry.projectile_mesh import fsp_mesh

    mesh = fsp_mesh()
    solid = solid_projectile(mesh, 8000.0, rigid=True)
    model, state, integ = solid_model(solid, fixed_time_step=2e-8)
    body = model.rigid_body
    omega = np.array([3000.0, -2000.0, 20000.0])  # rad/s, not about a principal axis
    body.set_angular_velocity(omega)
    state.set_projectile(solid.centre, (1.0, 2.0, 250.0))
    L0 = body.angular_momentum[None].to_numpy()
    e0 = body.rotational_energy()
    x0 = mesh.nodes.copy()
    for _ in range(2000):  # 40 us, several turns about the axis
        integ.step(want_energy=False)
    R = body.rotation[None].to_numpy()
    assert np.abs(R.T @ R - np.eye(3)).max() < 1e-12
    # against Euler's equations integrated to 1e-12 (scipy): torque-free, off a principal axis the
    # angular velocity precesses; the body's attitude after 40 us must follow it
    assert np.abs(R - _torque_free_rotation(solid.inertia, omega, 40e-6)).max() < 1e-4
    # the energy of torque-free rotation: bounded O(dt^2) error off a principal axis
    assert body.rotational_energy() == pytest.approx(e0, rel=1e-3)
    x = x0 + state.node_disp.to_numpy()
    d0 = np.linalg.norm(x0[1:] - x0[0], axis=1)
    d1 = np.linalg.norm(x[1:] - x[0], axis=1)
    assert np.abs(d1 - d0).max() < 1e-12  # the mesh moves rigidly
    centre = state.projectile_pos[None].to_numpy()
    assert np.allclose(centre, solid.centre + 40e-6 * np.array([1.0, 2.0, 250.0]), atol=1e-12)
    # the nodes carry the body's angular momentum (lumped masses: within the lumping error)
    r = x - centre
    vel = state.node_vel.to_numpy() - np.array([1.0, 2.0, 250.0])
    L_nodes = np.sum(model.node_mass_np[:, None] * np.cross(r, vel), axis=0)
    assert np.linalg.norm(L_nodes - L0) < 0.1 * np.linalg.norm(L0)


@pytest.mark.slow
def test_hertz_contact_time():
    r = hertz_impact()
    assert r["duration"] == pytest.approx(r["expected"], rel=0.10)
    assert r["rebound"] < -0.9 * 10.0  # elastic: it comes back at nearly its impact speed


def test_representation_and_pose_choices():
    assert not uses_mesh(load_config(None, ["projectile.shape=sphere"]).scene.projectile)
    assert uses_mesh(load_config(None, ["projectile.shape=fsp", "projectile.caliber=.22"] + STUDY).scene.projectile)
    assert uses_mesh(load_config(None, ["projectile.rigid=false"]).scene.projectile)
    with pytest.raises(ConfigError, match="projectile.representation"):
        simulator.plan(load_config(None, ["projectile.shape=conical", "projectile.caliber=.22",
                                          "projectile.representation=analytic"] + STUDY).scene)
    with pytest.raises(ConfigError, match="projectile.material.density_kg_m3"):
        simulator.plan(load_config(None, ["projectile.shape=rcc", "projectile.caliber=.22", "projectile.rigid=false",
                                          "projectile.material.density_kg_m3=2000"] + STUDY).scene)
    # roll 90 degrees turns the FSP chisel land from along y to along x
    R = pose_rotation(load_config(None, ["projectile.roll_deg=90"]).scene.projectile)
    assert np.allclose(R @ [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0])


def test_aim_and_obliquity_place_the_projectile():
    scene = load_config(None, ["projectile.shape=conical", "projectile.caliber=.22", "projectile.aim=yarn_gap",
                               "target.model=meso"] + STUDY).scene
    setup = simulator.plan(scene)
    tip = setup.projectile.mesh.nodes[np.argmax(setup.projectile.mesh.nodes[:, 2])]
    half_pitch = 0.5 * 25.4e-3 / scene.target.fabric.yarns_per_inch
    assert np.allclose(tip[:2], [half_pitch, half_pitch], atol=1e-9)
    assert tip[2] < setup.mesh.node_position[:, 2].min()  # in front of the fabric
    obl = simulator.plan(load_config(None, ["projectile.shape=rcc", "projectile.caliber=.22",
                                            "projectile.obliquity_deg=30"] + STUDY).scene)
    assert np.allclose(obl.projectile_velocity / np.linalg.norm(obl.projectile_velocity),
                       [np.sin(np.pi / 6), 0.0, np.cos(np.pi / 6)])
    assert obl.features.projectile_kind == "mesh_rigid"


@pytest.mark.slow  # 32 s: the full slow tier (README, "Tests")
def test_meshed_rigid_sphere_agrees_with_the_analytic_sphere():
    # 60 us: at the default penalty 0.5 the meshed sphere's outcome is decided at 43 us (the
    # analytic one's at 30 us), when the last torn fabric leaves its faces
    runs = {rep: simulator.run(tiny_scene("projectile.velocity_m_s=200", f"projectile.representation={rep}",
                                          "solver.end_time_us=60"), progress=False)
            for rep in ("analytic", "mesh")}
    a, m = runs["analytic"].summary, runs["mesh"].summary
    assert a["perforated"] and m["perforated"]
    assert m["residual_velocity_m_s"] == pytest.approx(a["residual_velocity_m_s"], rel=0.03)
    assert runs["mesh"].launch_counts["rigid_body_step"] > 0 and not any(k.startswith("hex_forces") for k in runs["mesh"].launch_counts)
    assert "surface_contact_forces" not in runs["analytic"].launch_counts  # one macro ply: no surface contact
    assert m["energy_balance_error"] < 0.02


@pytest.mark.parametrize("formulation", ["full", "one_point"])
def test_elastic_projectile_stopped_by_a_membrane_ply(formulation):
    # 25 m/s, well below this tiny ply's limit (30 m/s rebounds intact, 40 m/s perforates; at 40 m/s
    # the test once sat on the knife edge, a rest at -0.04 m/s after 93 eroded elements)
    r = simulator.run(tiny_scene("projectile.shape=rcc", "projectile.caliber=.22", "projectile.rigid=false",
                                 "projectile.velocity_m_s=25", "solver.end_time_us=150",
                                 f"projectile.formulation={formulation}", *STUDY), progress=False)
    s = r.summary
    assert not s["perforated"] and s["residual_velocity_m_s"] < -0.5 * 25
    assert sum(s["eroded_per_ply"]) == 0
    assert s["energy_balance_error"] < 0.02
    assert r.history["energy/projectile/internal_J"].max() > 0.0  # the steel deforms, a little
    kernel = {"full": "hex_forces_full", "one_point": "hex_forces"}[formulation]
    assert "rigid_body_step" not in r.launch_counts and r.launch_counts[kernel] > 0
    if formulation == "full":
        assert r.history["energy/projectile/hourglass_J"].max() == 0.0
    assert r.final["projectile/node_displacement_m"].shape == r.final["projectile/node_reference_m"].shape


@pytest.mark.slow  # 43 s; the hard case cone_on_node runs the same impact (taichifab verify --hard)
def test_conical_tip_on_a_yarn_crossing_node_does_not_blow_up():
    # aimed at the origin: the tip meets the crossover node of the two centre yarns head on
    r = simulator.run(meso_scene("target.size_mm=12", "projectile.shape=conical", "projectile.caliber=.22",
                                 "projectile.rigid=false", "projectile.velocity_m_s=400", "solver.end_time_us=40",
                                 *STUDY), progress=False)
    s = r.summary
    assert s["perforated"] and 0.0 < s["residual_velocity_m_s"] < 400.0
    assert s["energy_balance_error"] < 0.05
    assert np.all(np.isfinite(r.history["projectile/velocity_m_s"]))


MATRIX = [("sphere", None), ("fsp", ".22"), ("rcc", ".22"), ("rcc", ".30"), ("conical", ".22"), ("conical", ".30"),
          ("spherical", ".22"), ("spherical", ".30")]


# the CI tier runs one case of each projectile family, stopping and perforating both covered
CI_TIER = {("sphere", None, 400.0), ("fsp", ".22", 400.0), ("rcc", ".30", 10.0), ("conical", ".22", 10.0),
           ("spherical", ".30", 400.0)}


def _matrix_params():
    for speed in (10.0, 400.0):
        for shape, caliber in MATRIX:
            marks = [pytest.mark.ci] if (shape, caliber, speed) in CI_TIER else []
            yield pytest.param(shape, caliber, speed, marks=marks, id=f"{shape}{caliber or ''}-{speed:g}")


@pytest.mark.slow
@pytest.mark.parametrize("shape,caliber,speed", list(_matrix_params()))
def test_each_projectile_on_a_yarn_level_ply(shape, caliber, speed):
    """Elastic projectiles on a 14 mm yarn-level patch: stopped at 10 m/s, perforated at 400 m/s."""
    pick = ([f"projectile.caliber={caliber}", *STUDY] if caliber else []) + (
        ["projectile.aim=yarn_gap"] if shape == "conical" else [])
    r = simulator.run(meso_scene("target.size_mm=14", f"projectile.shape={shape}", "projectile.rigid=false",
                                 f"projectile.velocity_m_s={speed}", "solver.end_time_us=300", *pick),
                      progress=False)
    s = r.summary
    assert np.all(np.isfinite(r.history["energy/total_J"]))
    assert s["energy_balance_error"] < 0.05
    if speed < 100.0:
        # stopped: rebounded, or (the .30 cone wedged into the yarn gap) still pressing in at
        # under a tenth of its impact speed when the run ends
        assert not s["perforated"] and s["residual_velocity_m_s"] < 0.1 * speed
        assert s["outcome"] in ("rebounded", "resting") or s["broken_yarns_per_ply"] == [0]
    else:
        assert s["perforated"] and 0.0 < s["residual_velocity_m_s"] < speed
