"""One-point membrane quad: patch test, frame invariance, forces = -dW/du, hourglass control."""

import math

import numpy as np
import pytest

from taichifab import backend
from taichifab.features import Features
from taichifab.geometry.membrane import square_ply
from taichifab.homogenise import MembraneProps

MEMBRANE = MembraneProps(density=800.0, thickness=0.23e-3, E11=20e9, E22=10e9, G12=1e9, nu12=0.2,
                         strength=None, label="test")
FEATURES = Features.of(precision="f64")


def _patch(distort=True):
    mesh = square_ply(0.003, 1e-3, "free", None)
    if distort:  # move interior nodes so the quads are general (not parallelograms)
        interior = np.flatnonzero(np.all(np.abs(mesh.node_position[:, :2]) < 1.4e-3, axis=1))
        rng = np.random.default_rng(3)
        mesh.node_position[interior, :2] += rng.uniform(-2e-4, 2e-4, (len(interior), 2))
    return mesh


def _forces(mesh, disp, material=MEMBRANE, hourglass=0.05, scatter=False, formulation="one_point",
            out_of_plane="membrane", bending_scale=1.0):
    backend.init("cpu", "f64")
    from taichifab.elements.assembly import gather_forces
    from taichifab.elements.membrane import membrane_forces, membrane_forces_full
    from taichifab.model import build_model
    from taichifab.state import State

    feats = Features(**{**FEATURES.__dict__, "force_assembly": "scatter" if scatter else "gather",
                        "quad_formulation": formulation})
    model = build_model(mesh, [material], feats, hourglass_coefficient=hourglass,
                        hourglass_out_of_plane=out_of_plane, bending_scale=bending_scale)
    state = State(model)
    backend.load(state.node_disp, disp)
    state.part_internal.fill(0.0)
    state.part_hourglass.fill(0.0)
    (membrane_forces_full if formulation == "full" else membrane_forces)(model, state, model.quads, False, scatter, 1)
    if not scatter:
        gather_forces(model, state, model.quads)
    return (state.node_force_int.to_numpy(), float(state.part_internal[0]), float(state.part_hourglass[0]),
            float(state.dt_stable[None]), model)


@pytest.mark.parametrize("formulation", ["one_point", "full"])
def test_constant_strain_patch_is_exact(formulation):
    mesh = _patch()
    X = mesh.node_position
    ex, ey = 0.01, -0.002
    disp = np.column_stack([ex * X[:, 0], ey * X[:, 1], np.zeros(len(X))])
    f, energy, hg, _, model = _forces(mesh, disp, formulation=formulation)
    boundary = np.any(np.isclose(np.abs(X[:, :2]), 1.5e-3), axis=1)
    # interior nodes in equilibrium under a uniform strain, for distorted quads too
    assert np.abs(f[~boundary]).max() < 1e-9 * np.abs(f).max()
    # the energy is the closed-form one: W = d/2 (E11 ex^2 + E22 ey^2 + 2 nu12 E22 ex ey) V
    m = MEMBRANE
    d = 1.0 / (1.0 - m.nu12 * m.nu12 * m.E22 / m.E11)
    w = 0.5 * d * (m.E11 * ex**2 + m.E22 * ey**2 + 2 * m.nu12 * m.E22 * ex * ey)
    volume = 0.003**2 * m.thickness
    assert energy == pytest.approx(w * volume, rel=1e-9)
    assert hg == pytest.approx(0.0, abs=1e-12 * energy)  # a linear field excites no hourglass
    # internal force on the x = +L/2 edge balances the traction sig_x * t * L pulling it
    right = np.isclose(X[:, 0], 1.5e-3)
    sig_x = d * (m.E11 * ex + m.nu12 * m.E22 * ey)
    assert -f[right, 0].sum() == pytest.approx(sig_x * m.thickness * 0.003, rel=1e-9)


@pytest.mark.parametrize("formulation", ["one_point", "full"])
def test_rigid_rotation_costs_nothing_and_strain_survives_rotation(formulation):
    mesh = _patch()
    X = mesh.node_position
    c, s = math.cos(0.7), math.sin(0.7)
    R = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]) @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    f, energy, hg, _, _ = _forces(mesh, X @ R.T - X, formulation=formulation)
    assert energy == pytest.approx(0.0, abs=1e-18) and hg == pytest.approx(0.0, abs=1e-18)
    assert np.abs(f).max() < 1e-6
    stretched = X * [1.01, 1.0, 1.0]
    _, e_flat, _, _, _ = _forces(mesh, stretched - X, formulation=formulation)
    _, e_rot, _, _, _ = _forces(mesh, stretched @ R.T - X, formulation=formulation)
    assert e_rot == pytest.approx(e_flat, rel=1e-9)


@pytest.mark.parametrize("scatter,formulation,out_of_plane", [(False, "one_point", "membrane"),
                                                             (True, "one_point", "membrane"),
                                                             (False, "full", "membrane"),
                                                             (False, "one_point", "twist")])
def test_forces_are_the_energy_gradient(scatter, formulation, out_of_plane):
    mesh = _patch()
    rng = np.random.default_rng(7)
    disp = rng.normal(scale=2e-5, size=(mesh.node_count, 3))
    f, e0, h0, _, _ = _forces(mesh, disp, scatter=scatter, formulation=formulation, out_of_plane=out_of_plane)
    if out_of_plane == "twist":
        assert h0 > 0.0
    for i_n, k in [(5, 0), (6, 2), (9, 1)]:
        step = 1e-9
        plus = disp.copy()
        plus[i_n, k] += step
        minus = disp.copy()
        minus[i_n, k] -= step
        _, ep, hp, _, _ = _forces(mesh, plus, scatter=scatter, formulation=formulation, out_of_plane=out_of_plane)
        _, em, hm, _, _ = _forces(mesh, minus, scatter=scatter, formulation=formulation, out_of_plane=out_of_plane)
        numeric = -((ep + hp) - (em + hm)) / (2 * step)
        assert f[i_n, k] == pytest.approx(numeric, rel=1e-5, abs=1e-6 * np.abs(f).max())


def test_hourglass_mode_is_resisted_and_counted():
    mesh = square_ply(0.002, 1e-3, "free", None)  # 2 x 2 quads
    X = mesh.node_position
    pattern = np.sign(np.round(X[:, 0] / 1e-3)) * np.sign(np.round(X[:, 1] / 1e-3))  # checkerboard
    disp = np.column_stack([1e-6 * pattern, np.zeros(len(X)), np.zeros(len(X))])
    _, energy, hg, _, _ = _forces(mesh, disp, hourglass=0.05)
    assert hg > 0.0
    _, _, hg_none, _, _ = _forces(mesh, disp, hourglass=0.0)
    assert hg_none == 0.0


@pytest.mark.parametrize("bending_scale", [1.0, 0.1])
def test_twist_spring_takes_the_out_of_plane_hourglass_mode(bending_scale):
    """With hourglass_out_of_plane 'twist' the out-of-plane mode w = +-w0 of a flat a x b element
    costs the plate's twist energy 8 G12 t^3 w0^2 / (3 A) (x bending_scale; quad_reference's
    closed form), the in-plane mode still the membrane spring's; with 'membrane' both the latter."""
    from taichifab.elements.quad_reference import hourglass_stiffness
    from taichifab.geometry.mesh import FabricMesh

    a, b = 0.4e-3, 0.25e-3
    X = np.array([[0.0, 0.0, 0.0], [a, 0.0, 0.0], [a, b, 0.0], [0.0, b, 0.0]])
    mesh = FabricMesh(node_position=X, node_ply=np.zeros(4, np.int32), node_boundary=np.zeros(4, np.int8),
                      quad_conn=np.array([[0, 1, 2, 3]]), quad_ply=np.zeros(1, np.int32),
                      quad_axis=np.array([[1.0, 0.0]]))
    h, w0 = np.array([1.0, -1.0, 1.0, -1.0]), 1e-7
    t, G, A = MEMBRANE.thickness, MEMBRANE.G12, a * b
    twist = 8.0 * G * t**3 * w0**2 / (3.0 * A) * bending_scale
    dndx = np.array([[[-1 / a, -1 / b], [1 / a, -1 / b], [1 / a, 1 / b], [-1 / a, 1 / b]]]) / 2.0
    k = float(hourglass_stiffness(0.05, np.array([MEMBRANE.E11]), np.array([t]), np.array([A]), dndx)[0])
    out = np.zeros((4, 3))
    out[:, 2] = w0 * h
    inplane = np.zeros((4, 3))
    inplane[:, 0] = w0 * h
    _, e_out, hg_out, _, _ = _forces(mesh, out, out_of_plane="twist", bending_scale=bending_scale)
    _, _, hg_in, _, _ = _forces(mesh, inplane, out_of_plane="twist", bending_scale=bending_scale)
    _, _, hg_out_membrane, _, _ = _forces(mesh, out)
    assert e_out == pytest.approx(0.0, abs=1e-12 * hg_out)  # a zero-energy mode of the one-point element
    assert hg_out == pytest.approx(twist, rel=1e-9)
    assert hg_in == pytest.approx(0.5 * k * w0**2, rel=1e-9)
    assert hg_out_membrane == pytest.approx(0.5 * k * w0**2, rel=1e-9)


def test_stable_step_is_length_over_wave_speed():
    mesh = square_ply(0.004, 0.5e-3, "free", None)
    _, _, _, dt, model = _forces(mesh, np.zeros((mesh.node_count, 3)))
    c = math.sqrt(MEMBRANE.E11 / (MEMBRANE.density * (1 - MEMBRANE.nu12**2 * MEMBRANE.E22 / MEMBRANE.E11)))
    assert dt == pytest.approx(0.5e-3 / c, rel=1e-9)


def test_fully_integrated_quad_has_no_hourglass_mode():
    from taichifab.geometry.mesh import FabricMesh

    X = np.array([[0.0, 0.0, 0.0], [1e-3, 0.0, 0.0], [1e-3, 1e-3, 0.0], [0.0, 1e-3, 0.0]])
    mesh = FabricMesh(node_position=X, node_ply=np.zeros(4, np.int32), node_boundary=np.zeros(4, np.int8),
                      quad_conn=np.array([[0, 1, 2, 3]]), quad_ply=np.zeros(1, np.int32),
                      quad_axis=np.array([[1.0, 0.0]]))
    disp = np.zeros((4, 3))
    disp[:, 0] = 1e-6 * np.array([1.0, -1.0, 1.0, -1.0])  # the hourglass pattern
    _, energy_full, _, _, _ = _forces(mesh, disp, hourglass=0.0, formulation="full")
    _, energy_one, hg_one, _, _ = _forces(mesh, disp, hourglass=0.0)
    assert energy_one == pytest.approx(0.0, abs=1e-25) and hg_one == 0.0  # one point: a zero-energy mode
    assert energy_full > 0.0  # 2 x 2 Gauss: the checkerboard is strained


def test_crimp_toe_and_tension_only_options_stay_conservative():
    """The optional dry-weave responses (crimp toe, no compression) are still an energy: the
    forces are its gradient through the toe, past it and in compression."""
    import dataclasses

    material = dataclasses.replace(MEMBRANE, nu12=0.0, toe_strain=0.01, compression_ratio=0.0)
    mesh = _patch()
    X = mesh.node_position
    for ex in (0.004, 0.02, -0.003):  # inside the toe, past it, in compression
        disp = np.column_stack([ex * X[:, 0], np.zeros(len(X)), np.zeros(len(X))])
        disp += np.random.default_rng(2).normal(scale=1e-7, size=disp.shape)
        f, e, h, _, _ = _forces(mesh, disp, material=material)
        step = 1e-10
        for i_n, k in [(5, 0), (9, 1)]:
            plus, minus = disp.copy(), disp.copy()
            plus[i_n, k] += step
            minus[i_n, k] -= step
            _, ep, hp, _, _ = _forces(mesh, plus, material=material)
            _, em, hm, _, _ = _forces(mesh, minus, material=material)
            numeric = -((ep + hp) - (em + hm)) / (2 * step)
            assert f[i_n, k] == pytest.approx(numeric, rel=1e-4, abs=1e-6 * max(np.abs(f).max(), 1e-12))
    # closed form past the toe: stress E (eps - toe / 2), energy E (toe^2 / 6 + ...)
    ex = 0.02
    disp = np.column_stack([ex * X[:, 0], np.zeros(len(X)), np.zeros(len(X))])
    _, e, _, _, _ = _forces(mesh, disp, material=material)
    t = material.toe_strain
    w = material.E11 * (t * t / 6 + 0.5 * (ex * ex - t * t) - 0.5 * t * (ex - t))
    assert e == pytest.approx(w * 0.003**2 * material.thickness, rel=1e-9)
    # tension only: a uniform compression stores nothing
    disp = np.column_stack([-0.01 * X[:, 0], np.zeros(len(X)), np.zeros(len(X))])
    _, e, _, _, _ = _forces(mesh, disp, material=material)
    assert e == pytest.approx(0.0, abs=1e-15)


def test_twist_with_full_integration_is_refused_with_both_keys_named():
    from taichifab.config import load_config
    from taichifab.errors import ConfigError

    with pytest.raises(ConfigError, match="hourglass_out_of_plane.*target.meso.formulation"):
        load_config(None, ["target.model=meso", "target.meso.formulation=full", "solver.hourglass_out_of_plane=twist"])
    load_config(None, ["target.model=macro", "target.meso.formulation=full", "solver.hourglass_out_of_plane=twist"])


# A yarn quad of the shipped fabric (KM2 600 denier, homogenise.yarn_material of the scenes):
# along-yarn modulus 84.6 GPa, across 1.34 GPa, the convected shear 24.4 GPa
YARN = MembraneProps(density=1440.0, thickness=0.115e-3, E11=84.6e9, E22=1.34e9, G12=24.4e9, nu12=0.0,
                     strength=None, label="yarn")


@pytest.mark.parametrize("formulation", ["one_point", "full"])
def test_reported_step_of_a_deformed_yarn_quad_is_below_its_critical_step(formulation):
    """2 / omega_max of one yarn quad (tangent stiffness by central differences of the kernel's
    forces, lumped masses) bounds the step it reports, in the shapes an impact gives it: stretched
    along and across the yarn at once (where the current A / longest edge alone overestimates the
    critical step by 21-30 %: the stiffness is the reference shape's), squeezed across, sheared."""
    from taichifab.elements.assembly import gather_forces
    from taichifab.elements.membrane import membrane_forces, membrane_forces_full
    from taichifab.geometry.mesh import FabricMesh
    from taichifab.model import build_model
    from taichifab.state import State

    backend.init("cpu", "f64")
    X = np.array([[0.0, 0.0, 0.0], [0.107e-3, 0.0, 0.0], [0.107e-3, 0.1e-3, 0.0], [0.0, 0.1e-3, 0.0]])
    mesh = FabricMesh(node_position=X, node_ply=np.zeros(4, np.int32), node_boundary=np.zeros(4, np.int8),
                      quad_conn=np.array([[0, 1, 2, 3]]), quad_ply=np.zeros(1, np.int32),
                      quad_axis=np.array([[1.0, 0.0]]))
    feats = Features(**{**FEATURES.__dict__, "quad_formulation": formulation})
    model = build_model(mesh, [YARN], feats, hourglass_coefficient=0.05)
    state = State(model)
    kernel = membrane_forces_full if formulation == "full" else membrane_forces

    def evaluate(disp):
        backend.load(state.node_disp, disp)
        state.dt_stable[None] = 1.0
        kernel(model, state, model.quads, False, False, 0)
        gather_forces(model, state, model.quads)
        return state.node_force_int.to_numpy().ravel(), float(state.dt_stable[None])

    mass = np.repeat(model.node_mass.to_numpy(), 3)
    h = 1e-10  # m
    for F in (np.eye(3), np.diag([1.3, 1.3, 1.0]), np.diag([1.3, 1.6, 1.0]), np.diag([1.0, 0.5, 1.0]),
              np.diag([1.3, 0.5, 1.0]), np.array([[1.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])):
        disp = X @ (F - np.eye(3)).T
        _, reported = evaluate(disp)
        K = np.zeros((12, 12))
        for j in range(12):
            d = np.zeros(12)
            d[j] = h
            K[:, j] = -(evaluate(disp + d.reshape(4, 3))[0] - evaluate(disp - d.reshape(4, 3))[0]) / (2 * h)
        K = 0.5 * (K + K.T) / np.sqrt(np.outer(mass, mass))
        critical = 2.0 / np.sqrt(np.linalg.eigvalsh(K).max())
        assert reported <= critical, (F.tolist(), reported, critical)
        assert reported > 0.5 * critical  # and not needlessly short
