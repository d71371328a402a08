"""Free debris (solver.free_debris: remove; runloop/debris.py): the pieces cut free of the clamp, the
clearance that lets one go, and its removal through the erosion kernel with its energy booked."""

import numpy as np
import pytest

from conftest import meso_scene


def _strip(n: int = 6):
    """A strip of n unit quads along x (nodes 0..n on y = 0, n+1..2n+1 on y = 1 mm), clamped at x = 0."""
    from taichifab.geometry.mesh import BoundaryKind, FabricMesh

    x = np.arange(n + 1, dtype=float)
    nodes = np.concatenate([np.c_[x, np.zeros(n + 1), np.zeros(n + 1)],
                            np.c_[x, np.ones(n + 1), np.zeros(n + 1)]]) * 1e-3
    conn = np.array([[i, i + 1, n + 2 + i, n + 1 + i] for i in range(n)], np.int32)
    boundary = np.zeros(len(nodes), np.int8)
    boundary[[0, n + 1]] = BoundaryKind.FIXED
    return FabricMesh(node_position=nodes, node_ply=np.zeros(len(nodes), np.int32), node_boundary=boundary,
                      quad_conn=conn, quad_ply=np.zeros(n, np.int32), quad_axis=np.tile([1.0, 0.0], (n, 1)))


def test_the_pieces_cut_free_of_the_clamp_are_what_lies_beyond_each_cut():
    from taichifab.runloop.outcome import Clearance

    mesh = _strip(6)
    clearance = Clearance(mesh, mesh.node_count, 1)
    alive = np.ones(6, bool)
    assert clearance.free_pieces(alive) == []
    alive[[1, 4]] = False  # cuts after the first element and after the fourth
    pieces = clearance.free_pieces(alive)
    assert [p.tolist() for p in pieces] == [[2, 3], [5]]
    free = _strip(6)
    free.node_boundary[:] = 0
    assert Clearance(free, free.node_count, 1).free_pieces(alive) == []  # nothing clamped: nothing cut free of it


def test_a_piece_is_clear_only_when_nothing_is_within_its_reach():
    from taichifab.runloop.debris import clear_pieces, contact_reach

    mesh = _strip(6)
    reach = contact_reach(mesh.quad_conn, np.zeros((0, 4)), mesh.node_position, np.full(mesh.node_count, 0.1e-3))
    assert reach == pytest.approx(1.5 * (0.2e-3 + np.sqrt(2.0) * 1e-3))  # a unit quad's diagonal, two half thicknesses
    position = mesh.node_position.copy()
    live = np.ones(mesh.node_count, bool)
    piece = [np.array([5, 6, 12, 13])]  # the last element's nodes
    assert clear_pieces([np.array([5])], piece, position, live, reach) == []  # beside the strip it was cut from
    for distance, clear in ((0.99, []), (1.01, [0])):  # lifted until its node 5 is that far from node 4 (1 mm in x)
        lifted = position.copy()
        lifted[piece[0], 2] += np.sqrt((distance * reach) ** 2 - 1e-3 ** 2)
        assert clear_pieces([np.array([5])], piece, lifted, live, reach) == clear
    position[piece[0], 2] += 1.1 * reach
    dead = live.copy()
    dead[:5] = dead[7:12] = False  # the rest of the strip gone: nothing near, wherever it is
    assert clear_pieces([np.array([5])], piece, mesh.node_position, dead, reach) == [0]
    centre = position[piece[0]].mean(axis=0) + [0.0, 0.0, 3e-3]
    assert clear_pieces([np.array([5])], piece, position, live, reach, sphere=(centre, 2e-3)) == []  # an analytic nose near


def test_a_free_piece_woven_in_stays_and_one_flown_clear_is_removed_with_its_energy():
    """A yarn of the meso patch cut at two stations two pitches apart: the piece between is free (no live
    element joins it to the clamp) but woven between crossing yarns, so it stays; lifted 20 mm
    behind the fabric and flying at 50 m/s, it is removed at the next step, its kinetic energy to
    the eroded account, its nodes out of the model."""
    from taichifab.build import build
    from taichifab.build.finalize import finalize
    from taichifab.integrator import Integrator
    from taichifab.runloop.debris import FreeDebris
    from taichifab.runloop.outcome import Clearance
    from taichifab import backend

    built = build(meso_scene("solver.free_debris=remove").scene)
    sim = finalize(built, "cpu")
    model, state = sim.model, sim.state
    assert model.features.removes_free_debris and state.quad_removal is not None
    gauge = model.quads.gauge
    plan = gauge.plan
    stations = np.split(plan.station_quads, plan.station_start[1:-1])
    mesh = built.mesh
    yarn = mesh.quad_yarn[plan.station_quads[plan.station_start[:-1]]]
    ids = np.flatnonzero((yarn == np.bincount(yarn).argmax()))
    k1 = ids[len(ids) // 4]
    k2 = k1 + 2 * 3 + 1  # two pitches of three stations (2 x 3 mesh) between the cuts: longer than the gauge length
    assert k2 < ids[-1]
    cut = np.concatenate([stations[k1], stations[k2]])
    flags = np.zeros(model.quad_count, np.int8)
    flags[cut] = 1
    backend.load(state.quad_removal, flags)
    integrator = Integrator(model, state, sim.surface)
    integrator.step(want_energy=True)
    alive = state.quad_alive.to_numpy().astype(bool)
    assert not alive[cut].any() and int(state.eroded_count[None]) == len(cut)

    clearance = Clearance(mesh, model.fabric_node_count, model.ply_count)
    debris = FreeDebris(model, state, clearance, built.projectile)
    between = np.concatenate(stations[k1 + 1:k2])
    pieces = clearance.free_pieces(alive)
    assert len(pieces) == 1 and sorted(pieces[0].tolist()) == sorted(between.tolist())
    assert debris.observe(float(state.time[None]), int(state.eroded_count[None])) == 0  # woven in: not clear
    assert debris.removed.pieces == 0

    nodes = np.unique(mesh.quad_conn[between])
    disp, vel = state.node_disp.to_numpy(), state.node_vel.to_numpy()
    disp[nodes] += [0.0, 0.0, 20e-3]
    vel[nodes] = [0.0, 0.0, 50.0]
    backend.load(state.node_disp, disp)
    backend.load(state.node_vel, vel)
    backend.load(state.node_pos, model.node_ref_np + disp)
    assert debris.observe(float(state.time[None]), int(state.eroded_count[None])) == 1
    mass = model.node_mass.to_numpy()[nodes].astype(float)
    kinetic = 0.5 * mass.sum() * 50.0 ** 2
    assert debris.removed.pieces == 1 and debris.removed.elements == len(between)
    assert debris.removed.kinetic_J == pytest.approx(kinetic, rel=1e-6)
    eroded_before = float(state.eroded_energy[None])
    integrator.step(want_energy=True)
    assert not state.quad_alive.to_numpy()[between].any()
    assert not state.node_alive.to_numpy()[nodes].any()
    assert float(state.eroded_energy[None]) - eroded_before == pytest.approx(kinetic, rel=1e-3)
    assert clearance.free_pieces(state.quad_alive.to_numpy().astype(bool)) == []


def test_keeping_debris_compiles_no_removal_and_removing_is_the_default():
    from taichifab.build import build

    assert not build(meso_scene("solver.free_debris=keep").scene).features.removes_free_debris
    assert build(meso_scene().scene).features.removes_free_debris  # since the recalibration of 2026-12-25
    from taichifab.errors import ConfigError

    with pytest.raises(ConfigError, match=r"solver\.free_debris"):
        meso_scene("solver.free_debris=drop")


def test_removing_debris_where_nothing_can_be_cut_free_is_reported_unread():
    from taichifab.config.usage import unread_notes

    notes = unread_notes(meso_scene("solver.free_debris=remove", "target.clamp.kind=free").scene)
    assert any("solver.free_debris" in n and "nothing is clamped" in n for n in notes)
    assert not any("free_debris" in n for n in unread_notes(meso_scene("solver.free_debris=remove").scene))
