"""Damage mechanisms per yarn (taichifab/damage.py; docs/damage.md): constructed states first, then
a yarn pulled out of a two-edge clamp by a prescribed velocity, then runs far below and far above
the ballistic limit."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from taichifab import damage
from taichifab.config.loader import load_config
from taichifab.geometry.mesh import BoundaryKind
from tests.conftest import shipped_config

# a 6 mm meso ply of S706, two edges (x = +-3 mm) clamped: the warp yarns (along x) are held at
# both ends, the weft yarns (along y) have two free ends
TWO_EDGE_PLY = ["fidelity=quick", "target.size_mm=6", "target.clamp.kind=two_edges", "target.clamp.diameter_mm=null"]


@pytest.fixture(scope="module")
def two_edge_ply():
    from taichifab.build.scene import build

    built = build(load_config(shipped_config("yu_single_ply_meso.yaml"), TWO_EDGE_PLY).scene)
    return built, damage.topology(built.mesh, 1)


def _yarn(topo, along_y: bool, offset: float = 0.0):
    """The ply's yarn along y (weft) or x (warp) nearest the given centreline offset, m."""
    yarns = [y for y in topo.plies[0].yarns if abs(y.axis[1 if along_y else 0]) > 0.99]
    return min(yarns, key=lambda y: abs(y.offset - offset))


def _classify(built, topo, displacement=None, alive=None, **kw):
    mesh = built.mesh
    u = np.zeros_like(mesh.node_position) if displacement is None else displacement
    a = np.ones(len(mesh.quad_conn), bool) if alive is None else alive
    return damage.classify(topo, mesh, u, a, **kw)[0]


def test_the_topology_of_a_generated_ply(two_edge_ply):
    built, topo = two_edge_ply
    ply = topo.plies[0]
    assert ply.pitch == pytest.approx(25.4e-3 / 34, rel=1e-6)  # 34 yarns per inch
    warp = [y for y in ply.yarns if abs(y.axis[0]) > 0.99]
    weft = [y for y in ply.yarns if abs(y.axis[1]) > 0.99]
    assert len(warp) == len(weft) and len(warp) + len(weft) == len(ply.yarns)
    # a square patch: every warp crosses every weft once
    assert len(ply.crossovers.yarn_a) == len(warp) * len(weft)
    a, b = ply.crossovers.node_a, ply.crossovers.node_b
    gap = np.linalg.norm(built.mesh.node_position[a, :2] - built.mesh.node_position[b, :2], axis=1)
    assert gap.max() < 0.6 * ply.pitch / 3  # the nearest centreline nodes: within an element of the crossing
    fixed = built.mesh.node_boundary == BoundaryKind.FIXED
    assert all(fixed[end].all() for y in warp for end in y.ends)
    assert not any(fixed[end].any() for y in weft for end in y.ends)


def test_an_undeformed_ply_is_elastic_and_its_primary_yarns_are_those_under_the_footprint(two_edge_ply):
    built, topo = two_edge_ply
    radius = 1.0e-3
    d = _classify(built, topo, footprint={0: (np.zeros(2), radius)})
    assert np.all(d.mechanism == damage.MECHANISMS.index("elastic"))
    assert np.all(d.slip_m == 0.0) and np.all(d.draw_in_m == 0.0)
    expected = [abs(y.offset) - y.half_width <= radius for y in topo.plies[0].yarns]
    assert d.primary.tolist() == expected
    assert 4 <= d.primary.sum() <= 8  # a 2 mm footprint over 0.747 mm pitches, both ways


def test_a_rigid_rotation_slides_nothing(two_edge_ply):
    built, topo = two_edge_ply
    x = built.mesh.node_position
    angle = math.radians(30.0)
    rot = np.array([[1, 0, 0], [0, math.cos(angle), -math.sin(angle)], [0, math.sin(angle), math.cos(angle)]])
    d = _classify(built, topo, displacement=x @ rot.T - x)
    assert d.slip_m.max() < 1e-9  # the crossing yarns' separation across the ply turns with it


def test_a_free_ended_yarn_drawn_along_its_axis_is_pulled_out_and_its_crossing_yarns_are_not(two_edge_ply):
    built, topo = two_edge_ply
    pitch = topo.plies[0].pitch
    weft = _yarn(topo, along_y=True)
    u = np.zeros_like(built.mesh.node_position)
    u[weft.nodes, 1] = 0.6 * pitch  # slid by 0.6 pitch along +y: its -y end drawn in
    d = _classify(built, topo, displacement=u)
    i = list(d.yarn_id).index(weft.id)
    assert d.pulled_out[i] and d.slipped[i]
    assert d.mechanism[i] == damage.MECHANISMS.index("pulled_out")  # pull-out before slip
    assert d.draw_in_m[i] == pytest.approx(0.6 * pitch, rel=1e-9)
    assert d.slip_m[i] == pytest.approx(0.6 * pitch, rel=1e-6)
    others = np.arange(len(d.yarn_id)) != i
    assert np.all(d.mechanism[others] == damage.MECHANISMS.index("elastic"))  # slid across, not along
    assert d.slip_m[others].max() < 1e-9
    tolerant = _classify(built, topo, displacement=u,
                         thresholds=damage.Thresholds(pull_out_pitch_fraction=1.0, slip_pitch_fraction=1.0))
    assert tolerant.mechanism[i] == damage.MECHANISMS.index("elastic")


def test_a_clamped_yarn_cannot_be_pulled_out_it_slips(two_edge_ply):
    built, topo = two_edge_ply
    pitch = topo.plies[0].pitch
    warp = _yarn(topo, along_y=False)
    fixed = built.mesh.node_boundary == BoundaryKind.FIXED
    u = np.zeros_like(built.mesh.node_position)
    inner = warp.nodes[~fixed[warp.nodes]]
    u[inner, 0] = 0.4 * pitch
    d = _classify(built, topo, displacement=u)
    i = list(d.yarn_id).index(warp.id)
    assert d.draw_in_m[i] == 0.0 and not d.pulled_out[i]
    assert d.mechanism[i] == damage.MECHANISMS.index("slipped")


def test_a_yarn_cut_through_is_broken_at_its_station_and_one_eroded_element_only_damages(two_edge_ply):
    built, topo = two_edge_ply
    mesh = built.mesh
    weft, warp = _yarn(topo, along_y=True), _yarn(topo, along_y=False, offset=1.5e-3)
    alive = np.ones(len(mesh.quad_conn), bool)
    cut = weft.quads[mesh.quad_station[weft.quads] == 5]
    alive[cut] = False
    alive[warp.quads[0]] = False
    d = _classify(built, topo, alive=alive, footprint={0: (np.zeros(2), 1.0e-3)})
    i, j = list(d.yarn_id).index(weft.id), list(d.yarn_id).index(warp.id)
    assert d.broken[i] and d.broken_station[i] == 5 and d.eroded[i] == len(cut)
    assert d.mechanism[i] == damage.MECHANISMS.index("broken")
    assert d.mechanism[j] == damage.MECHANISMS.index("damaged") and not d.broken[j]
    counts = d.counts()
    assert counts["broken"] == 1 and counts["damaged"] == 1 and counts["broken_primary"] == 1
    assert counts["elastic"] == len(d.yarn_id) - 2


def test_a_yarn_pulled_by_a_prescribed_velocity_out_of_a_two_edge_clamp_is_pulled_out(two_edge_ply):
    """Dynamics: the free end of one weft yarn moves outwards at 20 m/s along the yarn (prescribed),
    with yarn-yarn contact and friction 0.2; after 30 us the yarn has been drawn through its
    crossing yarns, its other end drawn in past the threshold; nothing else is pulled out."""
    from taichifab.verification.harness import _prescribed_model

    built, topo = two_edge_ply
    mesh = built.mesh
    weft = _yarn(topo, along_y=True)
    pulled_end = weft.ends[1]  # the +y end
    mesh = damage_copy(mesh)
    mesh.node_boundary[pulled_end] = BoundaryKind.PRESCRIBED
    mesh.node_prescribed_velocity[pulled_end] = [0.0, 20.0, 0.0]
    model, state, integ = _prescribed_model(mesh, built.material, "cpu", "f64", self_contact=True, friction=0.2)
    while float(state.time[None]) < 30e-6:
        integ.step()
    u = state.node_disp.to_numpy()[:len(mesh.node_position)]
    d = damage.classify(damage.topology(mesh, 1), mesh, u, np.ones(len(mesh.quad_conn), bool))[0]
    i = list(d.yarn_id).index(weft.id)
    pitch = topo.plies[0].pitch
    assert d.draw_in_m[i] > 0.5 * pitch, d.draw_in_m[i] / pitch
    assert d.mechanism[i] == damage.MECHANISMS.index("pulled_out")
    assert d.pulled_out.sum() == 1


def damage_copy(mesh):
    """A copy of a FabricMesh whose boundary arrays can be changed."""
    import dataclasses

    return dataclasses.replace(mesh, node_boundary=mesh.node_boundary.copy(),
                               node_prescribed_velocity=mesh.node_prescribed_velocity.copy())


@functools.lru_cache(maxsize=None)
def _meso_run(velocity: float, end_time_us: float):
    """yu_single_ply_meso at quick fidelity on a 12 mm patch (11 mm clamp), run to end_time_us."""
    from taichifab import simulator

    loaded = load_config(shipped_config("yu_single_ply_meso.yaml"),
                         ["fidelity=quick", "target.size_mm=12", "target.clamp.diameter_mm=11",
                          f"projectile.velocity_m_s={velocity}", "projectile.velocities_m_s=null",
                          f"solver.end_time_us={end_time_us}", "solver.early_stop=false"])
    return simulator.run(loaded, progress=False)


def test_a_ply_struck_far_below_its_limit_is_elastic_everywhere():
    r = _meso_run(20.0, 10.0)
    counts = r.summary["damage_per_ply"][0]
    assert counts["elastic"] == counts["yarns"] > 0
    assert counts["broken_primary"] == counts["broken_secondary"] == 0
    assert 0.0 < counts["elastic_peak_failure_ratio"] < 0.5  # loaded, far from failure
    assert counts["max_slip_m"] < 0.25 * 0.747e-3
    assert r.final["mechanisms_at_perforation"] == {}


def test_yarns_cut_by_the_projectile_are_broken_primary_and_kept_in_result_h5(tmp_path):
    import h5py

    from taichifab.io import write_result

    r = _meso_run(300.0, 9.0)
    assert np.isfinite(r.summary["perforation_time_per_ply_s"][0])  # through at 6.5 us (the run ends at 9)
    counts = r.summary["damage_per_ply"][0]
    assert counts["broken_primary"] >= 4 and counts["broken_secondary"] <= counts["broken_primary"]
    assert counts["broken_primary"] + counts["broken_secondary"] == r.summary["broken_yarns_per_ply"][0]
    t, at = r.final["mechanisms_at_perforation"][0]
    assert t == pytest.approx(r.summary["perforation_time_per_ply_s"][0])
    assert at.broken.sum() <= r.final["mechanisms"][0].broken.sum()
    path = write_result(tmp_path, r)
    with h5py.File(path) as h5:
        g = h5["damage/ply_1"]
        assert sorted(g["broken"][:]) == sorted(r.final["broken_yarns"][0])
        assert g.attrs["broken_primary"] == counts["broken_primary"]
        for name in ("pulled_out", "slipped", "elastic", "mechanism", "slip_m", "draw_in_m", "primary"):
            assert name in g
        assert g["at_perforation"].attrs["time_s"] == pytest.approx(t)
