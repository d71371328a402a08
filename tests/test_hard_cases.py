"""The hard-case suite (taichifab verify --hard): its judgement, its cheap cases in the default
suite, and the rest in the slow tier."""

import json

import pytest

from taichifab.cli import main
from taichifab.errors import ConfigError
from taichifab.verification.hard import CASES, HardCase, judge, run_case, select

GOOD = dict(outcome="rebounded", residual_velocity_m_s=-40.0, energy_balance_error=0.001, hourglass_fraction=0.02,
            max_overlap_ratio=0.1, eroded_per_ply=[0], steps=100, element_count=10)
CASE = HardCase("x", "a case", None)


def test_a_case_is_held_to_every_threshold():
    assert judge(CASE, 0, GOOD, "").passed
    for key, bad, says in [("energy_balance_error", 0.03, "energy balance"), ("hourglass_fraction", 0.2, "hourglass"),
                           ("max_overlap_ratio", 0.6, "penetration"), ("residual_velocity_m_s", float("nan"), "finite"),
                           ("projectile_hourglass_fraction", 0.15, "projectile's hourglass")]:
        r = judge(CASE, 0, dict(GOOD, **{key: bad}), "")
        assert not r.passed and any(says in f for f in r.failures), (key, r.failures)
    # a stop at a physical limit passes only with the knob named; any other failure fails
    assert judge(CASE, 3, None, "taichifab: NaN/inf ...; lower solver.time_step_safety").passed
    assert not judge(CASE, 3, None, "taichifab: something broke").passed
    # the energy watchdog's stop names a knob too, but it is an instability, not a physical limit
    unstable = judge(CASE, 3, None, "taichifab: energy balance error 65.7% of the initial energy at t = 17.1 us "
                                    "exceeds solver.energy_error_limit (10%): the integration is unstable; lower "
                                    "solver.time_step_safety")
    assert not unstable.passed and any("unstable" in f for f in unstable.failures)
    assert not judge(CASE, 1, None, "Traceback ...").passed
    # a scene that must be refused passes only when it is, naming the key
    refused = HardCase("y", "a bad scene", None, refused_key="target.ply_gap_mm")
    assert judge(refused, 2, None, "taichifab: config error: target.ply_gap_mm: Input should be >= 0").passed
    assert not judge(refused, 0, GOOD, "").passed
    assert not judge(refused, 2, None, "taichifab: config error: target.plies: ...").passed


def test_the_suite_names_its_cases_and_refuses_unknown_ones():
    names = [c.name for c in CASES]
    assert len(names) == len(set(names)) >= 17
    for needed in ("hypervelocity_1500", "hypervelocity_3000", "obliquity_70", "plies_20", "friction_0",
                   "strength_0_3", "strength_10", "long_rebound", "fine_yarn_mesh", "elastic_rcc_30_900"):
        assert needed in names
    with pytest.raises(ConfigError, match="--case"):
        select(["no_such_case"])
    assert select(cost="cheap")


@pytest.mark.parametrize("case", select(cost="cheap"), ids=lambda c: c.name)
def test_cheap_hard_cases_pass(case):
    r = run_case(case, "small", threads=1)
    assert r.passed, (r.failures, r.figures, r.message)
    if case.refused_key is None:  # a run: every figure the suite judges was read from its summary
        assert {"energy_balance_error", "hourglass_fraction", "max_overlap_ratio", "outcome"} <= set(r.figures)


def test_verify_hard_writes_the_json(tmp_path, capsys):
    # the cheapest case (refused before it runs): the command line and the file, not the physics
    out = tmp_path / "hard.json"
    status = main(["verify", "--hard", "--case", "plies_interpenetrated", "--json", str(out),
                   "--set", "contact.friction=0.3"])
    assert status == 0, capsys.readouterr()
    data = json.loads(out.read_text())
    assert data["size"] == "small" and data["overrides"] == ["contact.friction=0.3"]
    (case,) = data["cases"]
    assert case["name"] == "plies_interpenetrated" and case["passed"] is True and case["exit_status"] == 2
    assert main(["verify", "--set", "contact.friction=0.3"]) == 2  # the closed-form cases take no overrides


# The cases that fail today, each for a reason in docs/hard_cases.md: bugs to fix, not thresholds
# to loosen. strict: a case that starts passing fails here until it is taken off the list; the
# few within 10 % of a bound on the third run (MARGINAL) are not strict, since a run on two
# threads sums its forces in a varying order and can land either side.
PENETRATION = "load-driven penetration at the projectile's edges or between plies (docs/hard_cases.md)"
KNOWN_FAILURES = {"plies_20": PENETRATION, "strength_10": PENETRATION}
# the fifth run (2026-12-25, the pairs' step bound the default): 0.63 and 0.84 (docs/hard_cases.md).
# The yawed FSP and the frictionless stack left the list with the pairs' bound (0.40, 0.42; they
# were 0.503 and 0.62 with the projectile's bound alone); the FSP at 45 and 70 degrees and the edge
# impact left it when the penalty stopped taking clamped nodes for movable ones
MARGINAL = {"plies_20"}


@pytest.mark.slow
@pytest.mark.parametrize("case", [pytest.param(c, marks=pytest.mark.xfail(reason=KNOWN_FAILURES[c.name],
                                                                         strict=c.name not in MARGINAL))
                                  if c.name in KNOWN_FAILURES else c for c in select(cost="slow")],
                         ids=lambda c: c.name)
def test_hard_cases_pass(case):
    r = run_case(case, "small")
    assert r.passed, (r.failures, r.figures, r.message)


@pytest.mark.parametrize("size", ["small", "full"])
def test_every_case_is_a_valid_scene_at_both_sizes(size):
    from taichifab.build import build
    from taichifab.config import load_config
    from taichifab.verification.hard import CONFIGS

    for case in CASES:
        if case.refused_key is not None:  # a scene that must be refused, naming its key
            with pytest.raises(ConfigError, match=case.refused_key.replace(".", r"\.")):
                load_config(CONFIGS / case.scene if case.scene else None, case.overrides(size))
            continue
        loaded = load_config(CONFIGS / case.scene if case.scene else None, case.overrides(size))
        if size == "small":
            build(loaded.scene)  # the small meshes build in seconds; the full ones are left to the run
