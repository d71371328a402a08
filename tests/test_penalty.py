"""Convergence of the default contact penalty (contact.penalty_scale = 0.5) on woven fabric.

The study, its tolerances (chosen before the runs) and the figures: taichifab/verification/penalty.py
and docs/verification.md, section 2d. The ladder's stiffest rung (s = 0.5 at half the step
safety) is four times the default's stiffness, past the schema's bound.
"""

from pathlib import Path

import numpy as np
import pytest

from taichifab.verification import penalty as vp

REPOSITORY = Path(__file__).resolve().parents[1]
YU_SINGLE_PLY = str(REPOSITORY / "configs" / "yu_single_ply.yaml")


def _monotone(values) -> bool:
    d = np.diff(values)
    return bool(np.all(d > 0.0) or np.all(d < 0.0))


def test_the_default_penalty_is_the_schema_bound():
    # the default is the stiffest the schema allows; the ladder's last rung is stiffer still
    assert vp.default_scale() == vp.bound_scale() == 0.5
    assert vp.finest_scale() == pytest.approx(4.0 * vp.default_scale())


@pytest.fixture(scope="module")
def stopping_runs():
    # the 8 mm woven patch, sphere at 15 m/s, rebound: yarn-yarn and sphere-fabric contact carry
    # the whole momentum exchange; one rung below the default, the default, the stiffest rung
    return vp.penalty_study(None, vp.STOPPING, vp.LADDER[1:])


@pytest.mark.slow  # CI checks the same tolerances on the full ladder: `taichifab verify`'s contact_penalty_convergence*
def test_default_penalty_is_converged_on_a_stopping_woven_patch(stopping_runs):
    runs = stopping_runs
    c = vp.convergence(runs, "rebounded")
    assert not c.problems, c.problems
    # the deflection converges monotonically (the condition for reading the last change as the error)
    assert _monotone([r.max_deflection_m for r in runs]), vp.study_table(runs)
    assert c.velocity <= vp.VR_TOLERANCE, vp.study_table(runs)
    assert c.deflection <= vp.DEFLECTION_TOLERANCE, vp.study_table(runs)
    # the penalty is not in the stable step: the first (undeformed) step is the same at every
    # scale of the default safety, and the stiffest rung's is that times its safety ratio
    same_safety = [r for r in runs if r.safety is None]
    assert len({r.first_time_step_s for r in same_safety}) == 1
    stiff = runs[-1]
    assert stiff.first_time_step_s == pytest.approx(
        same_safety[0].first_time_step_s * stiff.safety / vp.default_safety(), rel=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("quantity", [
    "max_deflection_m",
    pytest.param("residual_velocity_m_s", marks=pytest.mark.xfail(
        strict=True, reason="open finding: on the stopping patch v_r moves about 0.03 m/s (0.2 % of v_i) from "
        "s = 0.5 to the stiffest rung against about 0.02 m/s from 0.2 to 0.5: both at the size of the time "
        "step's own effect (0.02 m/s at the same k and half the step), so the sequence is not contracting at "
        "that level")),
])
def test_the_stopping_ladder_contracts(stopping_runs, quantity):
    # the change from the default to the stiffest rung is smaller than the change into the
    # default (a contracting sequence: the stiffest rung is a valid reference for the default)
    a, b, c = (getattr(r, quantity) for r in stopping_runs)
    assert abs(c - b) < abs(b - a), (quantity, a, b, c)


_YU = {}


def _yu_study(velocity: float) -> list:
    if velocity not in _YU:
        overrides = vp.YU_QUICK if velocity == 200.0 else vp.YU_QUICK_NEAR_LIMIT
        _YU[velocity] = vp.penalty_study(YU_SINGLE_PLY, overrides, vp.LADDER)
    return _YU[velocity]


@pytest.mark.slow
@pytest.mark.parametrize("velocity", [200.0, 100.0])
def test_single_ply_penalty_study_is_valid(velocity):
    # configs/yu_single_ply.yaml at fidelity=quick (24 mm multi-scale ply): perforated at every
    # rung, energy balance closed (stable at the element step), same first step at one safety
    runs = _yu_study(velocity)
    c = vp.convergence(runs, "perforated")
    assert not c.problems, f"{c.problems}\n{vp.study_table(runs)}"
    assert len({r.first_time_step_s for r in runs if r.safety is None}) == 1


@pytest.mark.slow
@pytest.mark.parametrize("velocity, quantity", [
    (200.0, "velocity"),
    # was a strict xfail under max_principal (w moved 6.2 %); under fibre_stress_gauge it moves
    # 0.09-1.4 % (docs/verification.md, section 2d)
    (200.0, "deflection"),
    (100.0, "velocity"),
    (100.0, "deflection"),
])
def test_default_penalty_is_converged_on_the_single_ply(velocity, quantity):
    # the figures of test_single_ply_penalty_study_is_valid's runs (NaN, failing, if invalid)
    runs = _yu_study(velocity)
    c = vp.convergence(runs, "perforated")
    tolerance = vp.VR_TOLERANCE if quantity == "velocity" else vp.DEFLECTION_TOLERANCE
    assert getattr(c, quantity) <= tolerance, vp.study_table(runs)
