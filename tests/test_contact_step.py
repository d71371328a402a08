"""The contact's bound on the time step (taichifab/timestep.py, ``contact.penetration_limit``):
L = limit / (1 + 1/sqrt(penalty_scale)) x the thinnest contact half thickness, dt <= L / |v|.

Below the speed where it binds the run is bit-for-bit the run without it; above, the step
follows L / v and the penetration of the FSP's face into the yarns' thin edges falls under the
hard cases' bound (0.5 of the contact thickness; docs/hard_cases.md), where without it it is
past the thickness (1.26 at 400 m/s on the quick 2-ply mesh)."""

import math

import numpy as np
import pytest

from taichifab.config import load_config
from taichifab.model import ContactParams
from taichifab.timestep import contact_step_length

# the quick 2-ply Rabb scene (2 x 3 yarn mesh, elastic .22 FSP), the first 2 us of the impact
QUICK_RABB = ["fidelity=quick", "projectile.velocities_m_s=null", "output.images=false",
              "solver.end_time_us=2"]


def _run(velocity, limit):
    from taichifab.simulator import build, run

    loaded = load_config("configs/rabb_2ply.yaml", QUICK_RABB + [
        f"projectile.velocity_m_s={velocity}", f"contact.penetration_limit={limit}"])
    r = run(loaded, progress=False, threads=1, setup=build(loaded.scene))
    return r.summary, r.history


def test_the_length_is_the_spring_mass_estimate():
    h = np.array([0.0, 17.2e-6, 57e-6, 30e-6])  # m; 0: a projectile node, no thickness
    c = ContactParams(friction=0.2, penalty_scale=0.5, penetration_limit=0.4)
    assert contact_step_length(c, h) == pytest.approx(0.4 / (1 + 1 / math.sqrt(0.5)) * 17.2e-6, rel=1e-12)
    assert contact_step_length(ContactParams(0.2, 0.5, None), h) == 0.0
    assert contact_step_length(None, h) == 0.0


@pytest.mark.slow
@pytest.mark.ci  # 95 s: the CI tier (README, "Tests")
def test_below_its_speed_the_bound_changes_nothing_above_it_holds_the_penetration():
    slow_off, _ = _run(60, "null")
    slow_on, _ = _run(60, 0.4)
    # 60 m/s: L / v = 48 ns, above the element step (about 25 ns): the same run, bit for bit
    for key in ("steps", "residual_velocity_m_s", "max_overlap_ratio", "max_deflection_m"):
        assert slow_on[key] == slow_off[key], key
    assert slow_on["contact_bound_steps"] == 0 == slow_off["contact_bound_steps"]

    fast_off, history_off = _run(400, "null")
    fast_on, _ = _run(400, 0.4)
    # the step: L / v = 7.2 ns against the element step's 25 ns, while the FSP keeps nearly all
    # its speed in 2 us
    assert fast_on["steps"] > 2.5 * fast_off["steps"]
    assert fast_on["contact_bound_steps"] > 0.9 * fast_on["steps"] and fast_off["contact_bound_steps"] == 0
    assert fast_off["max_overlap_ratio"] > 1.0  # the edge nodes pass the face without the bound
    # the history says when: each sample's deepest pair since the one before; the run's is their largest
    per_sample = history_off["contact/max_overlap_ratio"]
    assert per_sample.max() == pytest.approx(fast_off["max_overlap_ratio"], rel=1e-12)
    assert per_sample[0] < per_sample.max()  # not deep from the start
    assert fast_on["max_overlap_ratio"] < 0.5
    # the FSP's own motion is barely touched in the first 2 us either way
    assert fast_on["residual_velocity_m_s"] == pytest.approx(fast_off["residual_velocity_m_s"], rel=2e-3)
