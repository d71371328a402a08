"""What the outcome rules read (issue 12, "fix on the way"): the residual velocity is measured
along the initial velocity direction, and "in contact" is the projectile's own contact, not the
fabric's contact with itself."""

import numpy as np
import pytest

from taichifab import simulator
from taichifab.config import load_config



def test_oblique_unobstructed_shot_keeps_its_speed():
    """At 30 deg obliquity through a ply far too weak to stop it, the residual velocity is the
    impact speed, not its z component (v cos 30 = 0.866 v): the projectile loses only the little
    the failing fabric takes, and the dissipated energy stays a few percent of the impact energy."""
    loaded = load_config(None, ["projectile.obliquity_deg=30", "target.membrane_strength_scale=0.02",
                                "target.size_mm=60", "output.images=false"])
    r = simulator.run(loaded, progress=False)
    s = r.summary
    assert s["perforated"]
    vi, vr = s["impact_velocity_m_s"], s["residual_velocity_m_s"]
    assert vr / vi > 0.97, f"residual {vr:.1f} of {vi:.1f} m/s (the z component alone would be {0.866 * vi:.1f})"
    assert 1.0 - (vr / vi) ** 2 < 0.06  # dissipated energy, fraction of the impact energy


@pytest.mark.slow  # 110 s: the full slow tier (README, "Tests")
def test_rebound_is_decided_while_the_plies_still_touch():
    """A slow sphere rebounds from two plies that keep touching each other after it has left.
    The rebound is decided then, before the end time (before the fix any fabric self-contact
    counted as 'in contact', so no rebound could be decided while the plies touched)."""
    end_us = 300.0
    loaded = load_config(None, ["target.plies=2", "projectile.velocity_m_s=40", f"solver.end_time_us={end_us}",
                                "target.size_mm=60", "output.images=false"])
    r = simulator.run(loaded, progress=False)
    h, s = r.history, r.summary
    assert s["outcome"] == "rebounded", s
    assert s["residual_velocity_m_s"] < 0.0
    assert s["decision_time_s"] < end_us * 1e-6 * 0.95
    decided = int(np.argmin(np.abs(h.array("time_s") - s["decision_time_s"])))
    # at the decision the projectile is clear but the plies still touch each other
    assert h.array("projectile_contacts")[decided] == 0
    assert h.array("contact_nodes")[decided] > 0
    assert np.all(h.array("projectile_contacts") <= h.array("contact_nodes"))
