"""Stochastic yarn strength (target.meso.strength_statistics, taichifab/strength_statistics.py):
the drawn strengths follow the requested Weibull law (KS test at a fixed seed, with the power to
reject a wrong modulus), the weakest-link size scaling holds when the mesh is refined (a fixed
length of yarn has the same mean strength at every mesh), the kernels read each station's own
strength, the same seed gives the same run and another seed another, and the draws are stored."""

import numpy as np
import pytest
from scipy import stats

from conftest import meso_scene

WEIBULL = "target.meso.strength_statistics={distribution: weibull, modulus: %g, seed: %d}"


def _built(*overrides, modulus=12, seed=5):
    from taichifab.build import build

    return build(meso_scene(WEIBULL % (modulus, seed), *overrides).scene)


def _standardised(draws):
    """The drawn factors over their length's Weibull scale: standard Weibull(m) if the law holds."""
    from taichifab.strength_statistics import weibull_scale

    return draws.station_factor / weibull_scale(draws.station_length, draws.modulus, draws.gauge_length)


def test_the_draws_follow_the_weibull_law_and_the_mean_at_the_gauge_length_is_the_calibrated_one():
    from taichifab.homogenise import yarn_span
    from taichifab.strength_statistics import mean_factor

    built = _built(modulus=12, seed=5)
    draws = built.strength
    assert draws.gauge_length == pytest.approx(yarn_span(built_fabric(built)))  # null: the criterion's gauge
    assert draws.station_factor.size > 500
    w = _standardised(draws)
    assert stats.kstest(w, stats.weibull_min(c=12).cdf).pvalue > 0.05
    assert stats.kstest(w, stats.weibull_min(c=6).cdf).pvalue < 1e-3  # the test can tell a wrong modulus
    assert mean_factor(draws.gauge_length, 12, draws.gauge_length) == pytest.approx(1.0)
    # every quad of a station carries its station's factor; every yarn quad has one
    for k in range(0, draws.station_factor.size, 29):
        quads = draws.station_quads[draws.station_start[k]:draws.station_start[k + 1]]
        assert np.all(draws.quad_factor[quads] == draws.station_factor[k])
    assert draws.station_quads.size == built.mesh.quad_count


def built_fabric(built):
    return meso_scene().scene.target.fabric


@pytest.mark.parametrize("per_span", [3, 7])
def test_a_fixed_length_of_yarn_has_the_same_mean_strength_at_every_mesh(per_span):
    """Stations of length h = pitch / n: their mean factor grows as h^(-1/m), while the weakest
    of the n stations of one pitch (the length the default gauge is) has mean 1 at every n."""
    from taichifab.strength_statistics import mean_factor

    m = 8.0  # a wide scatter, so the size effect is large against the sampling error
    draws = _built(f"target.meso.elements_per_span={per_span}", "target.meso.elements_across=2", modulus=m,
                   seed=11).strength
    pitch = draws.gauge_length
    h = draws.station_length
    assert np.allclose(h, pitch / per_span, rtol=1e-6)
    f = draws.station_factor
    se = f.std() / np.sqrt(f.size)
    assert abs(f.mean() - mean_factor(pitch / per_span, m, pitch)) < 4 * se
    assert f.mean() == pytest.approx(per_span ** (1 / m), rel=0.02)  # (h / L0)^(-1/m), L0 = one pitch
    # the weakest link of each pitch of yarn (n consecutive stations of one yarn)
    key = draws.station_key
    weakest = []
    for ply, yarn in np.unique(key[:, :2], axis=0):
        run = f[(key[:, 0] == ply) & (key[:, 1] == yarn)]
        whole = len(run) // per_span * per_span
        weakest.extend(run[:whole].reshape(-1, per_span).min(axis=1))
    weakest = np.asarray(weakest)
    assert weakest.size > 150
    assert abs(weakest.mean() - 1.0) < 4 * weakest.std() / np.sqrt(weakest.size)


def test_the_seed_fixes_the_draws_and_the_defaults_change_nothing():
    a, b, c = _built(seed=3).strength, _built(seed=3).strength, _built(seed=4).strength
    assert np.array_equal(a.quad_factor, b.quad_factor)
    assert not np.allclose(a.quad_factor, c.quad_factor)
    from taichifab.build import build
    from taichifab.config import load_config

    assert build(meso_scene().scene).strength is None  # 'none', the default
    # the key left the stored runs' keys alone (the default scene's key of then, with the contact's and
    # the debris' defaults of then: the recalibration of 2026-12-25 changed those)
    then = ["solver.free_debris=keep", "contact.step_bound=projectile"]
    assert load_config(None, then).physics_hash == "b03c5f10b39000bc"
    # a macro ply has no yarn stations: the key is reported as unread, nothing is drawn
    macro = load_config(None, [WEIBULL % (12, 1)])
    assert build(macro.scene).strength is None
    from taichifab.config.usage import unread_keys

    assert ("target.meso", "a macro ply has no yarn-level mesh") in [(k.rsplit(".", 1)[0], w)
                                                                     for k, w in unread_keys(macro.scene)]


def test_bad_statistics_are_refused_with_the_key_named():
    from taichifab.errors import ConfigError

    with pytest.raises(ConfigError, match=r"target\.meso\.strength_statistics.*modulus"):
        meso_scene("target.meso.strength_statistics={distribution: weibull, modulus: 0.5}")
    with pytest.raises(ConfigError, match=r"target\.meso\.strength_statistics"):
        meso_scene("target.meso.strength_statistics={distribution: normal}")
    with pytest.raises(ConfigError, match=r"gauge_length_mm"):
        _built("target.meso.failure_gauge_mm=0")
    from taichifab.interop.deck import deck_text

    loaded = meso_scene(WEIBULL % (12, 1))
    with pytest.raises(ConfigError, match=r"target\.meso\.strength_statistics.*one strength per material"):
        deck_text(loaded)


def test_the_gauge_break_rule_reads_each_stations_own_strength():
    """The non-local stresses of a station set against its own drawn strength (numpy): a station
    breaks where its stress reaches its strength and its stress over strength peaks in its window."""
    from taichifab.build.finalize import finalize
    from taichifab.elements import yarn_gauge as yg

    built = _built(modulus=6, seed=2)  # a wide scatter: many stations reach their strength
    sim = finalize(built, "cpu")
    quads, state = sim.model.quads, sim.state
    gauge = quads.gauge
    plan = gauge.plan
    strength = built.material.strength
    factor = gauge.station_factor.to_numpy().astype(np.float64)
    assert np.allclose(factor, built.strength.quad_factor[plan.station_quads[plan.station_start[:-1]]], rtol=1e-6)
    rng = np.random.default_rng(3)
    measure = rng.uniform(0.7, 1.15, quads.count) * strength
    real = np.float32 if sim.model.features.precision == "f32" else np.float64
    gauge.quad_measure.from_numpy(measure.astype(real))
    state.time[None] = 1e-6
    yg.station_section_stress(state, quads, gauge)
    yg.station_gauge_stress(state, quads, gauge)
    yg.flag_broken_stations(state, quads, gauge)
    g = gauge.station_gauge.to_numpy().astype(np.float64)
    limit = strength * factor
    ratio = g / limit
    pending = gauge.quad_pending.to_numpy()
    stations = np.split(plan.station_quads, plan.station_start[1:-1])
    broke = np.array([pending[q].all() for q in stations])
    over = g >= limit
    assert broke.any() and (over & ~broke).any()  # some reach their strength but not their window's peak
    assert (g >= strength)[~over].any()  # and some over the mean strength hold: their own is higher
    for k in range(plan.station_count):
        js = np.arange(plan.window_lo[k], plan.window_hi[k] + 1)
        peak = all(ratio[j] < ratio[k] or (ratio[j] == ratio[k] and j >= k) for j in js)
        assert broke[k] == (over[k] and peak), k
    peak_ratio = state.quad_peak_ratio.to_numpy()
    for k, q in enumerate(stations[::17]):
        assert np.allclose(peak_ratio[q], ratio[17 * k], rtol=1e-5)


def _run(seed, *overrides):
    from taichifab.build import build, finalize
    from taichifab.runloop.runner import Runner

    loaded = meso_scene(WEIBULL % (8, seed), "projectile.velocity_m_s=400", "solver.end_time_us=14",
                        "solver.deterministic=true", *overrides)
    built = build(loaded.scene)
    sim = finalize(built, "cpu")
    result = Runner(sim.model, sim.state, built, loaded.scene, sim.arch, sim.surface).run(loaded, progress=False)
    return result, sim, built


def test_the_same_seed_gives_the_same_run_and_another_seed_another(tmp_path):
    from taichifab.io import write_result

    a, _, built = _run(1)
    b, _, _ = _run(1)
    c, _, _ = _run(2)
    assert np.count_nonzero(~a.final["quad_alive"].astype(bool)) > 20  # yarns broke
    assert np.array_equal(a.final["quad_alive"], b.final["quad_alive"])
    assert a.summary["residual_velocity_m_s"] == b.summary["residual_velocity_m_s"]
    assert not np.array_equal(a.final["quad_alive"], c.final["quad_alive"])
    import h5py

    with h5py.File(write_result(tmp_path, a), "r") as h5:
        g = h5["strength"]
        assert g.attrs["modulus"] == 8 and g.attrs["seed"] == 1
        assert np.array_equal(g["quad_factor"][()], built.strength.quad_factor)
        assert np.array_equal(g["station_factor"][()], built.strength.station_factor)


def test_a_per_element_criterion_erodes_each_element_at_its_own_strength():
    result, sim, built = _run(4, "target.meso.failure=fibre_stress")
    eroded = ~result.final["quad_alive"].astype(bool)
    assert eroded.sum() > 10
    measure = sim.state.quad_measure.to_numpy().astype(np.float64)  # the stress at its last step
    own = built.material.strength * built.strength.quad_factor
    assert np.all(measure[eroded] >= own[eroded] * (1 - 1e-6))
    # some eroded below the mean strength, where their own was lower: the mean alone would have kept them
    assert np.any(measure[eroded] < built.material.strength)


def test_a_multiscale_ply_draws_for_its_yarns_only():
    from taichifab.build import build
    from taichifab.config import load_config
    from conftest import shipped_config

    built = build(load_config(shipped_config("yu_single_ply.yaml"), ["fidelity=quick", WEIBULL % (12, 1)]).scene)
    yarn = built.mesh.quad_yarn >= 0
    assert yarn.any() and (~yarn).any()
    assert np.all(built.strength.quad_factor[~yarn] == 1.0)  # the membrane corners do not fail
    assert np.all(built.strength.quad_factor[yarn] != 1.0)
    assert built.strength.station_quads.size == np.count_nonzero(yarn)
