"""The stable step counts the bending hinges (elements/hinge_reference.bending_frequency): the
angle gradient of a hinge against its closed form, the power iteration against the one-hinge
closed form, the step the solver takes against 2 / sqrt(omega_m^2 + omega_b^2), and (slow) the
energy balance of a reference-fidelity yarn patch under impact."""

import numpy as np
import pytest

from taichifab.elements.hinge_reference import HingeReference, angle_gradients, bending_frequency

H = 1e-3  # m, the squares' side


def _two_squares():
    """Quads a = (0,1,2,3) on x in [0, H], b = (1,4,5,2) on x in [H, 2H], flat, sharing edge 1-2."""
    x = np.array([[0, 0, 0], [H, 0, 0], [H, H, 0], [0, H, 0], [2 * H, 0, 0], [2 * H, H, 0]], dtype=float)
    conn = np.array([[0, 1, 2, 3], [1, 4, 5, 2]])
    ref = HingeReference(quads=np.array([[0, 1]]), edge=np.array([[1, 2]]), stiffness=np.array([2.0e-6]),
                         rest_angle=np.array([0.0]))
    return x, conn, ref


def test_angle_gradient_is_the_wing_tilt():
    x, conn, ref = _two_squares()
    nodes, g = angle_gradients(ref, conn, x)
    per_node = np.zeros((len(x), 3))
    np.add.at(per_node, nodes.ravel(), g.reshape(-1, 3))
    # lifting quad b's far edge (nodes 4, 5) by dz tilts its plane by dz / H: the angle changes by
    # that much, shared equally by the two far nodes (the diagonal normal of a planar quad)
    assert abs(per_node[4, 2] + per_node[5, 2]) == pytest.approx(1.0 / H, rel=1e-6)
    assert per_node[4, 2] == pytest.approx(per_node[5, 2], rel=1e-6)
    # a rigid translation does not bend it, nor does an in-plane motion
    np.testing.assert_allclose(per_node.sum(axis=0), 0.0, atol=1e-6 / H)
    np.testing.assert_allclose(per_node[:, :2], 0.0, atol=1e-6 / H)


def test_power_iteration_matches_one_hinge_closed_form():
    x, conn, ref = _two_squares()
    mass = np.array([1.0, 2.0, 3.0, 1.5, 0.5, 2.5]) * 1e-6
    nodes, g = angle_gradients(ref, conn, x)
    per_node = np.zeros((len(x), 3))
    np.add.at(per_node, nodes.ravel(), g.reshape(-1, 3))
    # one hinge: K = k g g^T is rank one, its one non-zero eigenvalue of M^-1 K is k sum |g_i|^2 / m_i
    expected = np.sqrt(ref.stiffness[0] * np.sum(np.sum(per_node**2, axis=1) / mass))
    assert bending_frequency(ref, conn, x, mass) == pytest.approx(expected, rel=1e-6)


def test_solver_step_combines_membrane_and_hinge_frequencies():
    from taichifab import backend
    from taichifab.config import load_config
    from taichifab.integrator import Integrator
    from taichifab.model import ContactParams, build_model
    from taichifab.simulator import plan
    from taichifab.state import State

    steps = {}
    for scale in (0.0, 1.0):
        scene = load_config(None, ["target.model=meso", "target.size_mm=3", "target.clamp.kind=four_edges",
                                   "target.meso.elements_across=6", "target.meso.elements_per_span=7",
                                   "solver.precision=f64", f"target.meso.bending_scale={scale}"]).scene
        setup = plan(scene)
        backend.init("cpu", "f64")
        model = build_model(setup.mesh, [setup.material], setup.features, projectile=setup.projectile,
                            contact=ContactParams(0.2, 0.1))
        state = State(model)
        Integrator(model, state).forces(False)
        steps[scale] = (float(state.dt_stable[None]), model.hinges.frequency if model.hinges else 0.0)
    dt_membrane, _ = steps[0.0]
    dt_with_hinges, omega_b = steps[1.0]
    assert omega_b * dt_membrane > 0.5  # at 6 x 7 (t/h about 1) the hinges are not negligible
    assert dt_with_hinges == pytest.approx(2.0 / np.sqrt((2.0 / dt_membrane) ** 2 + omega_b**2), rel=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("across,per_span", [(2, 3), (6, 7)])
def test_impact_on_yarn_patch_keeps_the_energy_balance(across, per_span):
    """Sphere at 300 m/s into a clamped 6 mm yarn patch, 15 us: yarn-yarn and projectile contact,
    bending at the quick/standard (2 x 3) and reference (6 x 7) yarn meshes."""
    from taichifab import simulator
    from taichifab.config import load_config

    loaded = load_config(None, ["target.model=meso", "target.size_mm=6", "target.clamp.kind=four_edges",
                                f"target.meso.elements_across={across}", f"target.meso.elements_per_span={per_span}",
                                "projectile.velocity_m_s=300", "projectile.standoff_mm=0", "solver.end_time_us=15",
                                "output.images=false"])
    summary = simulator.run(loaded, progress=False).summary
    assert summary["steps"] > 500
    assert abs(summary["energy_balance_error"]) < 1e-3
