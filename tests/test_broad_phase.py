"""The contact's broad phase on size levels (contact.surface.size_levels): the grouping itself, and
the candidate lists it gathers, which must be exactly the pairs the rule asks for (centroid within
seg_bound + h_node + margin, may touch, both live), on a multi-scale scene with the FSP (three
kinds of segment, reaches 0.49-1.12 mm) in a scrambled state, with one grid and with two."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from conftest import shipped_config


def test_a_uniform_mesh_is_one_level():
    from taichifab.contact.surface import size_levels

    level, cells = size_levels(np.full(500, 0.4e-3) * (1 + 0.01 * np.random.default_rng(0).random(500)))
    assert len(cells) == 1 and np.all(level == 0)


def test_levels_hold_their_segments_and_merge_to_the_limit():
    from taichifab.contact.surface import size_levels

    rng = np.random.default_rng(1)
    reach = np.concatenate([0.49e-3 + 0.01e-3 * rng.random(1000), 0.8e-3 + 0.08e-3 * rng.random(300),
                            np.full(20, 1.12e-3)])
    rng.shuffle(reach)
    for max_levels in (1, 2, 3, 4):
        level, cells = size_levels(reach, max_levels)
        assert len(cells) <= max_levels and list(cells) == sorted(cells)
        assert np.all(reach <= np.asarray(cells)[level])  # every segment fits its level's cell
        assert cells[-1] == reach.max()
    level, cells = size_levels(reach, 2)
    assert cells[0] == pytest.approx(reach[reach < 0.6e-3].max())  # the yarn-sized ones alone
    from taichifab.contact.surface import SurfaceContact

    with pytest.raises(ValueError, match="max_levels=9: the broad phase has 1 to 4"):
        SurfaceContact(None, None, None, 0.1, 0.2, max_levels=9)


def test_candidates_are_exactly_the_pairs_the_rule_asks_for():
    from taichifab.backend import ti
    from taichifab.build import build, finalize
    from taichifab.config import load_config
    from taichifab.contact import surface
    from taichifab.contact.identity import touch_rule
    from taichifab.geometry.mesh import BoundaryKind

    loaded = load_config(shipped_config("rabb_2ply.yaml"), ["fidelity=quick", "projectile.standoff_mm=0"])
    sim = finalize(build(loaded.scene), "cpu")
    model, state, base = sim.model, sim.state, sim.surface
    # a scrambled state: every node moved up to 0.3 mm (several margins), some segments eroded
    rng = np.random.default_rng(7)
    pos = model.node_ref.to_numpy() + rng.uniform(-0.3e-3, 0.3e-3, (model.node_count, 3))
    state.node_pos.from_numpy(pos.astype(state.node_pos.to_numpy().dtype))
    alive = state.quad_alive.to_numpy()
    alive[rng.random(len(alive)) < 0.05] = 0
    state.quad_alive.from_numpy(alive)
    x = state.node_pos.to_numpy().astype(np.float64)

    # the rule, by brute force over a k-d tree of the centroids
    ident = base.identity
    conn = base.seg_conn.to_numpy()
    seg_live = np.ones(base.segment_count, bool)
    seg_live[:model.quad_count] = alive != 0
    centre = x[conn].mean(axis=1)
    bound = base.seg_bound.to_numpy().astype(np.float64)
    h = model.node_half_thickness_np
    live_node = (model.node_boundary.to_numpy() != BoundaryKind.FIXED) & (state.node_alive.to_numpy() != 0)
    tree = cKDTree(centre[seg_live])
    live_ids = np.flatnonzero(seg_live)
    expected, edge = {}, {}
    for i in np.flatnonzero(live_node):
        near = live_ids[tree.query_ball_point(x[i], bound.max() + h[i] + base.margin)]
        ok = touch_rule(ident.node_kind[i], ident.node_ply[i], ident.node_yarn[i], ident.seg_kind[near],
                        ident.seg_ply[near], ident.seg_yarn[near])
        near = near[ok]
        gap = np.linalg.norm(centre[near] - x[i], axis=1) / (bound[near] + h[i] + base.margin) - 1.0
        # sure: clearly inside; a pair within f32 rounding of the reach may go either way
        expected[i] = set(near[gap < -1e-5])
        edge[i] = set(near[np.abs(gap) <= 1e-5])
    pairs = sum(len(v) for v in expected.values())
    assert pairs > 5 * len(expected)  # a real test: many candidates per node

    for levels in (1, 2):
        sc = surface.SurfaceContact(model, ident, base.capacity, base.penalty_scale, base.friction, base.margin,
                                    max_levels=levels)
        assert sc.level_count == levels
        surface.hash_segments(model, state, sc, False)
        surface.prefix_buckets(sc, False)
        surface.fill_buckets(model, state, sc, False)
        surface.gather_candidates(model, state, sc, True, False, True)
        ti.sync()
        assert sc.overflow[None] == 0
        cand, count = sc.candidates.to_numpy(), sc.candidate_count.to_numpy()
        got = {i: cand[i, :count[i]] for i in expected}
        assert all(len(set(g)) == len(g) and np.all(np.diff(g) > 0) for g in got.values())  # sorted, no repeats
        misses = [i for i in expected if not expected[i] <= set(got[i]) <= expected[i] | edge[i]]
        assert not misses, (levels, misses[:5], [(expected[i], got[i]) for i in misses[:2]])
        assert np.all(count[~live_node] == 0)
