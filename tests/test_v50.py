"""The V50 fit (taichifab/studies/v50.py) on synthetic shots from a known probability curve."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import expit, ndtr

from taichifab.studies.v50 import SeparatedOutcomes, fit_v50, langlie_next, plot_v50

V50, SIGMA = 400.0, 15.0


def _shots(rng, n: int, link: str = "probit"):
    v = rng.uniform(V50 - 3 * SIGMA, V50 + 3 * SIGMA, n)
    p = ndtr((v - V50) / SIGMA) if link == "probit" else expit((v - V50) / SIGMA)
    return v, rng.random(n) < p


@pytest.mark.parametrize("link", ["probit", "logit"])
def test_the_fit_recovers_a_known_curve_within_its_interval(link):
    v, y = _shots(np.random.default_rng(0), 400, link)
    fit = fit_v50(v, y, link)
    lo, hi = fit.v50_ci_profile_m_s
    assert lo < V50 < hi and hi - lo < 8.0
    assert fit.sigma_m_s == pytest.approx(SIGMA, rel=0.3)
    z = 1.2815515655446004 if link == "probit" else np.log(9.0)  # F^-1(0.9)
    assert fit.v90_m_s - fit.v50_m_s == pytest.approx(z * fit.sigma_m_s)
    assert fit.probability(fit.v10_m_s) == pytest.approx(0.1)
    d_lo, d_hi = fit.v50_ci_delta_m_s
    assert d_lo < fit.v50_m_s < d_hi and (d_hi - d_lo) == pytest.approx(hi - lo, rel=0.2)  # many shots: alike


def test_the_profile_interval_covers_v50_about_95_times_in_100():
    """300 test series of 30 shots (a test range's size): the 95 % profile interval must hold
    the true V50 in 90-99 % of them."""
    rng = np.random.default_rng(11)
    covered = total = 0
    while total < 300:
        v, y = _shots(rng, 30)
        try:
            fit = fit_v50(v, y)
        except (SeparatedOutcomes, ValueError):
            continue  # a series without a mixed zone has no fit (counted apart below)
        lo, hi = fit.v50_ci_profile_m_s
        covered += lo <= V50 <= hi
        total += 1
    assert 0.90 <= covered / total <= 0.99, covered / total


def test_outcomes_without_a_mixed_zone_say_so_with_the_gap():
    with pytest.raises(SeparatedOutcomes) as err:
        fit_v50([300, 320, 340, 360, 380], [False, False, True, True, True])
    assert (err.value.v0_m_s, err.value.v100_m_s) == (320.0, 340.0)
    with pytest.raises(ValueError, match="two perforations"):
        fit_v50([300, 320, 340], [False, False, True])
    with pytest.raises(ValueError, match="link"):
        fit_v50([300, 320, 340, 360], [False, True, False, True], link="cloglog")


def test_langlie_keeps_its_shots_about_a_sharp_threshold():
    """Against a deterministic target (perforated at and above 412 m/s) the Langlie sequence
    between 300 and 500 m/s gathers its shots about 412 m/s: it is not a bisection (it keeps
    stepping out to find both outcomes again), so the shots after the first five scatter within
    45 m/s of it and average within 10 m/s."""
    v, y = [], []
    for _ in range(20):
        nxt = langlie_next(v, y, 300.0, 500.0)
        v.append(nxt)
        y.append(nxt >= 412.0)
    assert v[:4] == [400.0, 450.0, 425.0, 362.5]  # middle; up after a stop; the mean with the balanced
    # window's start; down to the lower limit's side when no window balances
    later = np.array(v[5:])
    assert np.all(np.abs(later - 412.0) < 45.0) and abs(later.mean() - 412.0) < 10.0
    assert 0.3 < np.mean(y[5:]) < 0.7  # both outcomes, about evenly


def test_the_plot_is_written(tmp_path):
    v, y = _shots(np.random.default_rng(5), 60)
    path = plot_v50(fit_v50(v, y), tmp_path / "v50.png")
    assert (tmp_path / "v50.png").stat().st_size > 20_000 and path.endswith("v50.png")
