"""Single-surface contact against closed-form expectations (DESIGN.md section 9)."""

import pytest

from taichifab import verification


def test_dragged_yarn_feels_mu_times_the_normal_force():
    assert verification.measure_friction_ratio(0.2) == pytest.approx(0.2, rel=0.05)
    assert verification.measure_friction_ratio(0.5) == pytest.approx(0.5, rel=0.05)


def test_preloaded_crossover_does_not_interpenetrate():
    got = verification.crossing_preload()
    assert got["force"] > 1.0  # the crossover carries load ...
    assert got["max_overlap_ratio"] < 0.05  # ... with overlap below 5 % of the contact thickness


def test_untouched_weave_has_no_spurious_forces():
    assert verification.weave_rest_kinetic_energy(precision="f64") < 1e-18
