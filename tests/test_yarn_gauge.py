"""The regularised criterion fibre_stress_gauge (taichifab/elements/yarn_gauge.py): its stations
hold a yarn's whole width and its window one pitch at every mesh; its section and non-local
stresses are the volume-weighted means computed independently here (numpy); a station breaks only
where the non-local stress reaches the strength and peaks, and not within a gauge length of a
break until the unloading wave has crossed it; and in a run every break takes the whole section."""

import numpy as np
import pytest

from conftest import meso_scene


def _built(*overrides):
    from taichifab.build import build

    return build(meso_scene("target.meso.failure=fibre_stress_gauge", *overrides).scene)


def _plan(built):
    from taichifab.elements.yarn_gauge import gauge_plan

    return gauge_plan(built.mesh, built.materials, built.quad_material, built.mesh.quad_areas())


@pytest.mark.parametrize("across, per_span", [(2, 3), (4, 5), (6, 7)])
def test_stations_hold_the_width_and_the_window_one_pitch(across, per_span):
    from taichifab.homogenise import yarn_span

    built = _built(f"target.meso.elements_across={across}", f"target.meso.elements_per_span={per_span}")
    plan = _plan(built)
    mesh = built.mesh
    pitch = yarn_span(meso_scene().scene.target.fabric)
    assert plan.gauge_length == pytest.approx(pitch)  # the default: one pitch
    counts = np.diff(plan.station_start)
    assert np.all(counts == across)  # a station is the yarn's whole width
    assert plan.station_quads.size == np.count_nonzero(mesh.quad_yarn >= 0)
    for k in range(0, plan.station_count, 37):  # every quad of a station: one ply, yarn and station index
        quads = plan.station_quads[plan.station_start[k]:plan.station_start[k + 1]]
        for name in ("quad_ply", "quad_yarn", "quad_station"):
            assert len(set(getattr(mesh, name)[quads])) == 1
    assert np.allclose(plan.station_length, pitch / per_span, rtol=1e-6)
    interior = (plan.window_hi - plan.window_lo + 1) == per_span
    # the yarn ends' stations have shorter windows; every other one holds exactly one pitch
    assert interior.mean() > 0.5
    width = plan.station_length[plan.window_lo[interior]] * per_span
    assert np.allclose(width, pitch, rtol=1e-6)


def test_section_and_gauge_stresses_and_the_break_rule_against_numpy():
    from taichifab.build.finalize import finalize
    from taichifab.elements import yarn_gauge as yg

    built = _built()
    sim = finalize(built, "cpu")
    quads, state = sim.model.quads, sim.state
    gauge = quads.gauge
    plan = gauge.plan
    strength = built.material.strength
    unloading = plan.gauge_length / built.material.wave_speed  # L / c, s
    rng = np.random.default_rng(7)
    e = quads.count
    measure = rng.uniform(0.2, 1.05, e) * strength
    for k in rng.choice(plan.station_count - 2, 6, replace=False) + 1:  # a few loaded spots
        quads_there = plan.station_quads[plan.station_start[k - 1]:plan.station_start[k + 2]]
        measure[quads_there] = rng.uniform(1.0, 1.4, len(quads_there)) * strength
    gauge.quad_measure.from_numpy(measure.astype(np.float32 if sim.model.features.precision == "f32" else np.float64))
    alive = np.ones(e, np.int8)
    dead_station = plan.station_count // 2
    alive[plan.station_quads[plan.station_start[dead_station]]] = 0  # one element of it eroded
    state.quad_alive.from_numpy(alive)
    state.time[None] = 1e-6
    yg.station_section_stress(state, quads, gauge)  # the dead station breaks now, at 1 us
    state.time[None] = 1e-6 + 0.5 * unloading  # its window is still unloading
    yg.station_gauge_stress(state, quads, gauge)
    yg.flag_broken_stations(state, quads, gauge)

    volume = quads.volume.to_numpy().astype(np.float64)
    section = np.array([np.sum(measure[q] * volume[q]) / np.sum(volume[q])
                        for q in np.split(plan.station_quads, plan.station_start[1:-1])])
    got = gauge.station_stress.to_numpy()
    live = np.ones(plan.station_count, bool)
    live[dead_station] = False
    assert np.allclose(got[live], section[live], rtol=1e-5)
    assert gauge.station_alive.to_numpy()[dead_station] == 0

    c, h, L = plan.station_centre, plan.station_length, plan.gauge_length

    def nonlocal_stress(unloaded: bool):
        """Over the live stations of each window; 0 for a broken station, and for a window with a
        break still unloading."""
        expected = np.zeros(plan.station_count)
        for k in range(plan.station_count):
            js = np.arange(plan.window_lo[k], plan.window_hi[k] + 1)
            if not live[k] or (not unloaded and not live[js].all()):
                continue
            js = js[live[js]]
            inside = np.clip(np.minimum(c[js] + h[js] / 2, c[k] + L / 2) - np.maximum(c[js] - h[js] / 2, c[k] - L / 2),
                             0, None) / h[js]
            w = plan.station_volume[js] * np.where(js == k, 1.0, inside)
            expected[k] = np.sum(w * section[js]) / np.sum(w)
        return expected

    expected = nonlocal_stress(unloaded=False)
    gauge_stress = gauge.station_gauge.to_numpy()
    assert np.allclose(gauge_stress, expected, rtol=1e-5)
    assert np.all(gauge_stress[~live] == 0.0)
    neighbours = np.arange(plan.window_lo[dead_station], plan.window_hi[dead_station] + 1)
    assert np.all(gauge_stress[neighbours] == 0.0)  # they cannot break while the break unloads

    pending = gauge.quad_pending.to_numpy()
    broke = np.array([pending[q].all() for q in np.split(plan.station_quads, plan.station_start[1:-1])])
    assert broke.any()  # the draw puts some windows over the strength
    g = gauge_stress  # the rule on the kernel's own values (the means are checked above)
    for k in range(plan.station_count):
        js = np.arange(plan.window_lo[k], plan.window_hi[k] + 1)
        peak = all(g[j] < g[k] or (g[j] == g[k] and j >= k) for j in js)
        assert broke[k] == (g[k] >= strength and peak), k
    # each element keeps its station's largest non-local stress over the strength (damage.py reads it)
    ratio = state.quad_peak_ratio.to_numpy()
    for k, q in enumerate(np.split(plan.station_quads, plan.station_start[1:-1])):
        assert np.allclose(ratio[q], g[k] / strength, rtol=1e-5), k
    # a station's quads are flagged together or not at all
    partly = [pending[q].any() and not pending[q].all() for q in np.split(plan.station_quads, plan.station_start[1:-1])]
    assert not any(partly)
    # once the unloading wave has crossed the window, the neighbours of a break read their live stations
    state.time[None] = 1e-6 + 1.5 * unloading
    yg.station_gauge_stress(state, quads, gauge)
    later = gauge.station_gauge.to_numpy()
    assert np.allclose(later, nonlocal_stress(unloaded=True), rtol=1e-5)
    assert np.all(later[neighbours[neighbours != dead_station]] > 0.0)


def test_a_run_breaks_whole_sections_one_per_gauge_length():
    from taichifab.build import build, finalize
    from taichifab.runloop.runner import Runner

    # free debris kept: a piece removed once clear erodes all its stations in one step, which is not
    # the stress rule this test reads (tests/test_free_debris.py has the removal)
    loaded = meso_scene("target.meso.failure=fibre_stress_gauge", "projectile.velocity_m_s=400",
                        "solver.end_time_us=20", "solver.free_debris=keep")
    built = build(loaded.scene)
    sim = finalize(built, "cpu")
    r = Runner(sim.model, sim.state, built, loaded.scene, sim.arch, sim.surface).run(loaded, progress=False)
    s = r.summary  # by 20 us the sphere has broken the yarns under it (15 of them, 41 sections)
    assert s["energy_balance_error"] < 0.02
    gauge = sim.model.quads.gauge
    plan = gauge.plan
    alive = r.final["quad_alive"].astype(bool)
    stations = np.split(plan.station_quads, plan.station_start[1:-1])
    eroded = np.array([not alive[q].any() for q in stations])
    assert not any(alive[q].any() and not alive[q].all() for q in stations)  # whole sections only
    assert eroded.sum() * 2 == np.count_nonzero(~alive)  # and nothing else erodes (2 across)
    assert eroded.sum() >= s["broken_yarns_per_ply"][0] >= 2
    debris = gauge.station_debris.to_numpy().astype(bool)
    assert np.all(eroded[debris])
    broke = eroded & ~debris  # the stations the stress rule broke
    c, h, L = plan.station_centre, plan.station_length, plan.gauge_length
    for k in np.flatnonzero(debris):  # each debris station lies on a piece < L between two such breaks
        same = np.arange(plan.reach_lo[k], plan.reach_hi[k] + 1)
        left = same[(same < k) & broke[same]].max()
        right = same[(same > k) & broke[same]].min()
        assert np.all(debris[left + 1:right])
        assert (c[right] - h[right] / 2) - (c[left] + h[left] / 2) < L
    # no second break within the gauge length of a break while the first one unloads (L / c)
    fail_time = np.full(built.mesh.quad_count, np.inf)
    fail_time[r.final["eroded_elements"]] = r.final["failure_time_s"]
    broke_at = np.array([fail_time[q].min() for q in stations])
    unloading = plan.gauge_length / built.material.wave_speed
    for k in np.flatnonzero(broke):
        js = np.arange(plan.window_lo[k], plan.window_hi[k] + 1)
        others = js[(js != k) & broke[js]]
        assert np.all(np.abs(broke_at[others] - broke_at[k]) >= unloading), (k, broke_at[others] - broke_at[k])


def test_the_gauge_length_key():
    from taichifab.build.materials import target_yarn
    from taichifab.homogenise import yarn_span

    target = meso_scene("target.meso.failure=fibre_stress_gauge").scene.target
    assert target_yarn(target).gauge_length == pytest.approx(yarn_span(target.fabric))  # null: one pitch
    target = meso_scene("target.meso.failure=fibre_stress_gauge", "target.meso.failure_gauge_mm=1.5").scene.target
    assert target_yarn(target).gauge_length == pytest.approx(1.5e-3)
    from taichifab.errors import ConfigError

    with pytest.raises(ConfigError, match=r"target\.meso.*failure_gauge_mm is read only by failure 'fibre_stress_gauge'"):
        meso_scene("target.meso.failure_gauge_mm=1.5", "target.meso.failure=max_principal")
    target = meso_scene("target.meso.failure_gauge_mm=1.5", "target.meso.failure=fibre_stress_gauge").scene.target
    assert target_yarn(target).gauge_length == pytest.approx(1.5e-3)  # the order of the keys does not matter
    target = meso_scene("target.meso.failure_gauge_mm=1.5").scene.target  # the default criterion reads it
    assert target.meso.failure == "fibre_stress_gauge" and target_yarn(target).gauge_length == pytest.approx(1.5e-3)


def test_section_alone_with_a_zero_gauge():
    plan = _plan(_built("target.meso.failure_gauge_mm=0"))
    assert np.all(plan.window_lo == np.arange(plan.station_count))
    assert np.all(plan.window_hi == np.arange(plan.station_count))


@pytest.mark.parametrize("per_span", [3, 5])
def test_a_piece_cut_free_shorter_than_the_gauge_length_breaks_off_as_debris(per_span):
    from taichifab.build.finalize import finalize
    from taichifab.elements import yarn_gauge as yg

    built = _built(f"target.meso.elements_per_span={per_span}")
    sim = finalize(built, "cpu")
    quads, state, gauge = sim.model.quads, sim.state, sim.model.quads.gauge
    plan = gauge.plan
    stations = np.split(plan.station_quads, plan.station_start[1:-1])
    yarn = built.mesh.quad_yarn[plan.station_quads[plan.station_start[:-1]]]
    # the longest yarn; cuts along it, each piece between two cuts (or a cut and nothing) known
    y = np.bincount(yarn).argmax()
    ids = np.flatnonzero(yarn == y)
    k0 = ids[len(ids) // 4]
    gaps = [per_span - 1, per_span, 1]  # pieces of (per_span - 1), per_span (= L) and 1 station
    cuts, k = [k0], k0
    for g in gaps:
        k += g + 1
        cuts.append(k)
    assert cuts[-1] + per_span < ids[-1]  # the last cut has yarn beyond it, longer than L
    alive = np.ones(quads.count, np.int8)
    for c in cuts:
        alive[stations[c][0]] = 0  # one element of each cut station eroded
    state.quad_alive.from_numpy(alive)
    gauge.quad_measure.fill(0.0)
    gauge.quad_pending.fill(0)
    yg.station_section_stress(state, quads, gauge)
    yg.flag_debris(quads, gauge)
    pending = gauge.quad_pending.to_numpy()
    flagged = np.array([pending[q].all() for q in stations])
    assert not any(pending[q].any() and not pending[q].all() for q in stations)  # whole stations
    expected = np.zeros(plan.station_count, bool)
    start = cuts[0]
    for g, end in zip(gaps, cuts[1:]):
        if g < per_span:  # shorter than one pitch, the default gauge length
            expected[start + 1:end] = True
        start = end
    assert expected.sum() == per_span  # (per_span - 1) + 1 stations
    assert np.array_equal(flagged, expected)
