"""Rotation-free bending hinges: forces are the energy gradient, rest shape is stress-free."""

import numpy as np
import pytest

from taichifab import backend
from taichifab.elements.hinge_reference import build_hinges
from taichifab.features import Features
from taichifab.geometry.membrane import square_ply
from taichifab.homogenise import MembraneProps

MAT = MembraneProps(density=1440.0, thickness=0.1e-3, E11=80e9, E22=2e9, G12=1e9, nu12=0.0, strength=None,
                    label="test")
FEATURES = Features.of(has_bending=True, precision="f64")


def _curved_patch():
    mesh = square_ply(0.002, 0.5e-3, "free", None)
    x = mesh.node_position
    x[:, 2] = 0.2e-3 * np.cos(np.pi * x[:, 0] / 1.5e-3)  # a crimp-like rest curvature
    return mesh


def _hinge_energy_and_forces(mesh, disp):
    backend.init("cpu", "f64")
    from taichifab.elements.hinge import gather_hinge_forces, hinge_forces, quad_diagonals
    from taichifab.model import build_model
    from taichifab.state import State

    model = build_model(mesh, [MAT], FEATURES, hourglass_coefficient=0.0)
    state = State(model)
    backend.load(state.node_disp, disp)
    state.node_force_int.fill(0.0)
    state.part_internal.fill(0.0)
    quad_diagonals(model, state, model.quads)
    hinge_forces(model, state, model.quads, model.hinges, False, False, 1)
    gather_hinge_forces(model, state, model.hinges)
    return float(state.part_internal[0]), state.node_force_int.to_numpy(), model


def test_rest_shape_is_stress_free_and_rigid_motion_costs_nothing():
    mesh = _curved_patch()
    e0, f0, model = _hinge_energy_and_forces(mesh, np.zeros((mesh.node_count, 3)))
    assert model.hinges.count > 0
    assert e0 == pytest.approx(0.0, abs=1e-14 * model.hinge_reference.stiffness.sum())  # round-off
    assert np.abs(f0).max() < 1e-9
    c, s = np.cos(0.5), np.sin(0.5)
    rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    x = mesh.node_position
    e1, f1, _ = _hinge_energy_and_forces(mesh, x @ rot.T + [1e-3, 0, 0] - x)
    assert e1 == pytest.approx(0.0, abs=1e-14 * model.hinge_reference.stiffness.sum())
    assert np.abs(f1).max() < 1e-9


def test_hinge_forces_are_the_energy_gradient():
    mesh = _curved_patch()
    rng = np.random.default_rng(5)
    disp = rng.normal(scale=2e-5, size=(mesh.node_count, 3))
    e, f, _ = _hinge_energy_and_forces(mesh, disp)
    assert e > 0
    for i_n, k in [(6, 2), (7, 0), (12, 1), (8, 2)]:
        h = 1e-9
        plus, minus = disp.copy(), disp.copy()
        plus[i_n, k] += h
        minus[i_n, k] -= h
        numeric = -(_hinge_energy_and_forces(mesh, plus)[0] - _hinge_energy_and_forces(mesh, minus)[0]) / (2 * h)
        assert f[i_n, k] == pytest.approx(numeric, rel=1e-4, abs=1e-6 * np.abs(f).max())


def test_small_angle_stiffness_is_plate_bending():
    mesh = square_ply(0.002, 0.5e-3, "free", None)
    ref = build_hinges(mesh.node_position, mesh.quad_conn, mesh.quad_axis, np.tile([80e9, 2e9], (mesh.quad_count, 1)),
                       np.full(mesh.node_count, 1e-4))
    across_x = np.isclose(mesh.node_position[ref.edge[:, 0], 0], mesh.node_position[ref.edge[:, 1], 0])
    # equal spacing: k = E t^3 / 12 (edge length / centre distance = 1)
    assert np.allclose(ref.stiffness[across_x], 80e9 * 1e-12 / 12)
    assert np.allclose(ref.stiffness[~across_x], 2e9 * 1e-12 / 12)
    assert np.allclose(ref.rest_angle, 0.0)
