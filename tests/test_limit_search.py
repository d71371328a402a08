"""The ballistic-limit search on synthetic outcomes with a known threshold (no runs, no Taichi)."""

import math

import pytest

from taichifab.studies.api import RunOutcome
from taichifab.studies.cunniff import guess_limit_m_s
from taichifab.studies.limit import (SearchError, bracket_of, inversions, residual_factors, search_limit,
                                     section_velocities)


def threshold(v_bl, calls=None, p=2.0):
    """evaluate() of an ideal target: perforated above v_bl with the Recht-Ipson residual."""

    def evaluate(velocities):
        if calls is not None:
            calls.append(list(velocities))
        out = []
        for v in velocities:
            perf = v > v_bl
            vr = (v ** p - v_bl ** p) ** (1 / p) if perf else -0.3 * v
            out.append(RunOutcome(v, vr, perf))
        return out

    return evaluate


@pytest.mark.parametrize("guess", [30.0, 97.0, 100.0, 400.0, 2000.0])
@pytest.mark.parametrize("k", [1, 2, 4])
def test_the_bracket_closes_on_the_threshold_within_tol(guess, k):
    s = search_limit(threshold(123.4), workers=k, tol_m_s=2.0, guess_m_s=guess)
    assert s.converged and s.monotone and s.mixed_zone_m_s is None
    assert s.v0_m_s <= 123.4 < s.v100_m_s and s.v100_m_s - s.v0_m_s <= 2.0
    assert s.runs == len(s.outcomes) == sum(len(r.velocities_m_s) for r in s.rounds)
    assert all(len(r.velocities_m_s) <= k for r in s.rounds)


def test_more_workers_mean_fewer_rounds():
    rounds = {k: len(search_limit(threshold(123.4), workers=k, tol_m_s=1.0, bracket=[50, 300]).rounds)
              for k in (1, 2, 4)}
    assert rounds[1] > rounds[2] > rounds[4]
    # k-section divides the 250 m/s bracket by k + 1 a round: ceil(log(250) / log(k + 1)) section rounds
    assert rounds == {k: 1 + math.ceil(math.log(250 / 1.0) / math.log(k + 1)) for k in (1, 2, 4)}


def test_a_given_bracket_is_used_and_expanded_when_it_misses():
    calls = []
    s = search_limit(threshold(500.0, calls), workers=2, tol_m_s=5.0, bracket=[100, 200])
    assert calls[0] == [100.0, 200.0] and s.rounds[1].kind == "expand"
    assert calls[1] == [300.0, 450.0]  # 200 x 1.5, 200 x 1.5^2
    assert s.v0_m_s <= 500 < s.v100_m_s and s.converged


def test_no_bracket_is_a_clear_error():
    never = lambda vs: [RunOutcome(v, -1.0, False) for v in vs]  # noqa: E731
    with pytest.raises(SearchError, match="every run stopped.*--bracket"):
        search_limit(never, workers=1, guess_m_s=100.0, max_expansions=4)
    always = lambda vs: [RunOutcome(v, v, True) for v in vs]  # noqa: E731
    with pytest.raises(SearchError, match="every run perforated"):
        search_limit(always, workers=3, guess_m_s=100.0)
    with pytest.raises(ValueError, match="tol_m_s"):
        search_limit(always, tol_m_s=0, guess_m_s=100.0)


def test_residual_points_above_v100():
    s = search_limit(threshold(100.0), workers=1, tol_m_s=2.0, bracket=[50, 150], residual_factors=residual_factors(3))
    last = s.rounds[-1]
    assert last.kind == "residual" and len(last.velocities_m_s) == 3
    assert last.velocities_m_s == pytest.approx([s.v100_m_s * f for f in (1.1, math.sqrt(1.1 * 1.5), 1.5)], abs=0.01)
    assert all(o.perforated for o in s.outcomes[-3:]) and s.converged
    s2 = search_limit(threshold(100.0), tol_m_s=2.0, bracket=[50, 150], residual=[300, 400])
    assert s2.rounds[-1].velocities_m_s == [300.0, 400.0]


def test_non_monotone_outcomes_are_reported_not_hidden():
    def noisy(velocities):  # perforates above 100 m/s, except a stop at 130-135 m/s
        return [RunOutcome(v, 1.0, v > 100 and not 130 <= v <= 135) for v in velocities]

    s = search_limit(noisy, workers=1, tol_m_s=2.0, bracket=[80, 120, 132, 160])
    assert not s.monotone and not s.converged
    assert s.v0_m_s == 132 and s.v100_m_s == 120 and s.mixed_zone_m_s == (120, 132)
    assert s.width_m_s < 0 and any("mixed results 120-132" in n for n in s.notes)
    assert len(s.rounds) == 1  # bisection cannot narrow a mixed zone: the search stops and says so
    assert inversions(s.outcomes) == [(120, 132)]


def test_helpers():
    assert section_velocities(100, 200, 4) == [120, 140, 160, 180]
    outs = [RunOutcome(90, -1, False), RunOutcome(150, 10, True), RunOutcome(110, 2, True)]
    assert bracket_of(outs) == (90, 110) and inversions(outs) == []
    assert residual_factors(0) == () and residual_factors(2) == (1.1, 1.5)


def test_the_cunniff_guess_lands_near_the_single_ply_transition():
    from conftest import shipped_config

    from taichifab.config import load_config

    scene = load_config(shipped_config("yu_single_ply.yaml")).scene
    assert 83 < guess_limit_m_s(scene) < 100  # stopped at 83, perforated at 100 m/s (the shipped sweep)
    plies = load_config(shipped_config("yu_single_ply.yaml"), ["target.plies=4"]).scene
    assert guess_limit_m_s(plies) == pytest.approx(2 * guess_limit_m_s(scene))  # sqrt of the areal density


def known(v_bl, *velocities):
    """Outcomes of runs already made at ``velocities`` on the ideal target."""
    return threshold(v_bl)(list(velocities))


def test_known_runs_that_bracket_the_limit_replace_a_first_round_outside_it():
    calls = []  # the lesson of the 2-ply search: --bracket 167,172 below a stored stop at 175 expanded to 387
    s = search_limit(threshold(176.0, calls), workers=2, tol_m_s=5.0, bracket=[167, 172], known=known(176.0, 175, 177.5))
    assert calls == [[175.0, 177.5]] and [r.kind for r in s.rounds] == ["stored"]
    assert s.converged and (s.v0_m_s, s.v100_m_s) == (175.0, 177.5)
    calls.clear()  # without a bracket, the guess round is replaced the same way
    s = search_limit(threshold(123.4, calls), workers=2, tol_m_s=2.0, guess_m_s=300.0, known=known(123.4, 110, 130))
    assert calls[0] == [110.0, 130.0] and set(r.kind for r in s.rounds[1:]) == {"section"} and s.converged


def test_given_velocities_inside_the_known_bracket_are_still_run():
    calls = []
    s = search_limit(threshold(176.0, calls), workers=2, tol_m_s=1.0, bracket=[172, 176.5], known=known(176.0, 175, 180))
    assert calls[:2] == [[175.0, 180.0], [176.5]] and s.converged and s.v0_m_s <= 176.0 < s.v100_m_s


def test_a_search_started_again_with_the_same_arguments_replays_itself():
    calls = []
    first = search_limit(threshold(123.4), workers=2, tol_m_s=2.0, bracket=[100, 200], residual_factors=(1.2,))
    again = search_limit(threshold(123.4, calls), workers=2, tol_m_s=2.0, bracket=[100, 200], residual_factors=(1.2,),
                         known=first.outcomes)
    assert [(r.kind, r.velocities_m_s) for r in again.rounds] == [(r.kind, r.velocities_m_s) for r in first.rounds]


def test_known_runs_close_the_bracket_instead_of_an_expansion():
    calls = []
    s = search_limit(threshold(123.4, calls), workers=2, tol_m_s=2.0, bracket=[60, 70], known=known(123.4, 140))
    assert calls[:2] == [[60.0, 70.0], [140.0]] and s.rounds[1].kind == "stored" and s.converged


@pytest.mark.parametrize("bracket", [[60, 70], [100, 200], [130, 300]])
def test_a_search_that_expanded_replays_itself_from_its_runs(bracket):
    first = search_limit(threshold(123.4), workers=2, tol_m_s=2.0, bracket=bracket, residual_factors=(1.2,))
    assert any(r.kind == "expand" for r in first.rounds) or bracket == [100, 200]
    calls = []
    again = search_limit(threshold(123.4, calls), workers=2, tol_m_s=2.0, bracket=bracket, residual_factors=(1.2,),
                         known=first.outcomes)
    assert [(r.kind, r.velocities_m_s) for r in again.rounds] == [(r.kind, r.velocities_m_s) for r in first.rounds]


def test_known_runs_with_a_zone_of_mixed_results_do_not_replace_the_first_round():
    mixed = [RunOutcome(110.0, 5.0, True), RunOutcome(120.0, -3.0, False)]  # a perforation below a stop
    calls = []
    search_limit(threshold(123.4, calls), workers=2, tol_m_s=2.0, bracket=[60, 200], known=mixed)
    assert calls[0] == [60.0, 200.0]
