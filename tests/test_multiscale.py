"""The multi-scale ply: layout, shared nodes, element counts, interface reflection, meso agreement."""

import numpy as np
import pytest

from taichifab import simulator
from taichifab.config import load_config
from taichifab.geometry.multiscale import multiscale_ply, primary_count
from taichifab.homogenise import weave_spec
from taichifab.verification.multiscale import MATCHED_TOLERANCE, SEED_TOLERANCE, interface_reflection

from conftest import meso_scene, shipped_config


def _spec(across=2, per_span=3):
    return weave_spec(load_config().scene.target.fabric, across, per_span)


def test_cross_is_wide_enough_and_ends_meet_the_membrane_in_its_plane():
    spec = _spec()
    mesh, info = multiscale_ply(spec, 30e-3, 14e-3, 0.4e-3, membrane_thickness=0.23e-3)
    n, b = info["primary_per_side"], info["half_width"]
    assert 2 * b >= 14e-3 and primary_count(spec, 14e-3) == n
    membrane = mesh.quad_yarn < 0
    yarn_nodes = np.unique(mesh.quad_conn[~membrane])
    membrane_nodes = np.unique(mesh.quad_conn[membrane])
    shared = np.intersect1d(yarn_nodes, membrane_nodes)
    x = mesh.node_position[shared]
    # every shared node is a yarn end on the cross boundary, in the membrane's plane
    on_edge = np.isclose(np.abs(x[:, 0]), b) | np.isclose(np.abs(x[:, 1]), b)
    assert shared.size > 0 and np.all(on_edge) and np.abs(x[:, 2]).max() < 1e-12
    # and every yarn end on that boundary is shared (no yarn end left hanging at a corner)
    p = mesh.node_position[yarn_nodes]
    ends = yarn_nodes[(np.isclose(np.abs(p[:, 0]), b) & (np.abs(p[:, 1]) > b + 1e-9))
                      | (np.isclose(np.abs(p[:, 1]), b) & (np.abs(p[:, 0]) > b + 1e-9))]
    assert np.all(np.isin(ends, shared))
    # the corners are covered once: no overlap, and what is left out is a gap-sized notch at each
    # inner corner and, at the outer corners, chamfers where a yarn ends within 1.5 elements of
    # the ply's edge, each smaller than two fine elements
    xm = mesh.node_position[mesh.quad_conn[membrane]]
    area = 0.5 * np.abs(np.cross(xm[:, 1] - xm[:, 0], xm[:, 2] - xm[:, 0])[:, 2])
    corner = 4 * (15e-3 - b) ** 2
    h_fine = spec.width / spec.elements_across
    assert 0.0 <= corner - area.sum() <= 4 * 3 * 2 * h_fine**2
    assert np.all(mesh.quad_conn[membrane, 2] == mesh.quad_conn[membrane, 3])  # triangles


def test_reference_fidelity_element_counts():
    """docs/verification.md, section 5: reference multi-scale ply 227,003 elements (187,272 meso + 39,731 macro)."""
    mesh, info = multiscale_ply(_spec(6, 7), 52e-3, 2.5 * 5.56e-3, 0.3e-3, membrane_thickness=0.23e-3)
    assert info["meso_elements"] == pytest.approx(187272, rel=0.05)
    assert info["meso_elements"] + info["macro_elements"] == pytest.approx(227003, rel=0.05)


def test_interface_reflection_matched_and_seed():
    matched = interface_reflection("matched")
    assert matched["reflected"] == pytest.approx(matched["theory"], rel=MATCHED_TOLERANCE)
    assert abs(matched["energy_change"]) < 1e-3
    seed = interface_reflection("seed")
    assert seed["reflected"] == pytest.approx(seed["theory"], rel=SEED_TOLERANCE)
    # the matched membrane reflects several times less than the source's
    assert seed["reflected"] > 5.0 * matched["reflected"]


@pytest.mark.slow  # 130 s: the full slow tier; the CI tier runs multi-scale scenes (plies_3, yu_single_ply)
def test_multiscale_agrees_with_full_meso_on_a_small_scene():
    # 22 mm circular clamp, 200 m/s, fibre_stress_gauge at strength 1.0: meso 185.8 m/s and 10 broken
    # yarns, multiscale 186.3 m/s and 10
    common = ["target.size_mm=24", "target.clamp.kind=circular", "target.clamp.diameter_mm=22",
              "projectile.velocity_m_s=200", "solver.end_time_us=40", "target.multiscale.cross_width_mm=9",
              "target.element_size_mm=0.5"]
    runs = {m: simulator.run(meso_scene(*common, f"target.model={m}"), progress=False) for m in ("meso", "multiscale")}
    meso, multi = runs["meso"].summary, runs["multiscale"].summary
    assert multi["residual_velocity_m_s"] == pytest.approx(meso["residual_velocity_m_s"], rel=0.05)
    assert multi["element_count"] < meso["element_count"]
    assert multi["energy_balance_error"] < 0.02
    assert multi["broken_yarns_per_ply"][0] == pytest.approx(meso["broken_yarns_per_ply"][0], abs=3)
    # no yarn broke where its end meets the membrane, at the cross boundary (|x| or |y| = 4.5 mm
    # outside the centre square); under fibre_stress_gauge, which breaks later under the sphere,
    # some yarns also break at the clamp (r ~ 11 mm), in the full meso model as well
    mesh = runs["multiscale"].setup.mesh
    dead = runs["multiscale"].final["eroded_elements"]
    centre = np.abs(mesh.node_position[mesh.quad_conn[dead]].mean(axis=1)[:, :2])
    along, across = centre.max(axis=1), centre.min(axis=1)
    at_junction = (along > 4.5e-3) & (np.abs(across - 4.5e-3) < 0.75e-3)
    assert len(dead) > 0 and not at_junction.any()
    assert np.any(np.hypot(*centre.T) < 4e-3)  # ... and they broke under the projectile


def test_yarn_strength_scale_reaches_the_yarns_only():
    """target.meso.strength_scale (the yarn-level calibration knob) scales the yarns' erosion
    strength; the membrane corners do not fail at all; every fidelity uses the one calibrated
    value (the regularised criterion's limit holds from 2 x 3 to 6 x 7: docs/failure.md)."""
    scene = load_config(shipped_config("yu_single_ply.yaml"), ["fidelity=quick"]).scene
    yarn, membrane = simulator.plan(scene).materials
    assert scene.target.meso.strength_scale == 1.10 and scene.target.meso.failure == "fibre_stress_gauge"
    assert yarn.strength == pytest.approx(1.10 * scene.target.fabric.yarn_material.strength_GPa * 1e9)
    assert membrane.strength is None and membrane.label == "matched"
    reference = load_config(shipped_config("yu_single_ply.yaml"), ["fidelity=reference"]).scene.target.meso
    assert (reference.elements_across, reference.elements_per_span, reference.strength_scale) == (6, 7, 1.10)


@pytest.mark.parametrize("across, per_span, size_mm, membrane_mm", [(2, 3, 24, 0.5), (2, 3, 52, 0.5), (6, 7, 52, 0.3)])
def test_membrane_corners_do_not_set_the_stable_step(across, per_span, size_mm, membrane_mm):
    """The corner triangles next to the yarn ends are shaped so that the yarns, not the membrane,
    set the time step: smallest membrane L/c (2A / longest edge for a triangle) >= the yarns'
    (A / longest edge; elements.membrane.report_stable_step), each over its own wave speed.
    (The membrane's own element size still sets it when too fine: 0.3 mm at 2 x 3 gives 0.79.)"""
    from taichifab.homogenise import matched_membrane, yarn_material

    fabric = load_config().scene.target.fabric
    mesh, _ = multiscale_ply(_spec(across, per_span), size_mm * 1e-3, 2.5 * 5.56e-3, membrane_mm * 1e-3)
    x = mesh.node_position[mesh.quad_conn]
    area = 0.5 * np.linalg.norm(np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 1]), axis=1)
    edge = np.max(np.linalg.norm(x - np.roll(x, -1, axis=1), axis=2), axis=1)
    triangle = mesh.quad_conn[:, 2] == mesh.quad_conn[:, 3]
    length = np.where(triangle, 2.0, 1.0) * area / edge
    yarn = mesh.quad_yarn >= 0
    assert triangle[~yarn].any()
    dt_yarn = length[yarn].min() / yarn_material(fabric).wave_speed
    dt_membrane = length[~yarn].min() / matched_membrane(fabric).wave_speed
    assert dt_membrane >= dt_yarn
