"""The run loop's host-side pieces without Taichi: the typed history, per-ply perforation times."""

import numpy as np
import pytest

from taichifab.runloop.outcome import CONTACT_FREE_WINDOW_S, OutcomeTracker, perforation_times
from taichifab.runloop.recorder import History


def _sample(t, plies=2, **over):
    parts = plies + 1
    values = dict(time_s=t, position_m=np.array([0.0, 0.0, t]), velocity_m_s=np.array([0.0, 0.0, 100.0]),
                  contact_force_N=np.zeros(3), contact_nodes=1, projectile_contacts=1, max_overlap_ratio=0.1,
                  time_step_s=1e-8,
                  kinetic_J=np.arange(parts, dtype=float) + t, internal_J=np.zeros(parts),
                  hourglass_J=np.full(parts, 0.5), momentum_kg_m_s=np.ones((parts, 3)) * t, contact_J=0.0,
                  friction_J=0.0, eroded_J=0.0, external_work_J=0.0, total_J=1.0, balance_error=0.0,
                  max_node_deflection_m=0.0, impact_displacement_m=np.full(plies, t), blocking_nodes=3,
                  ahead_per_ply=np.zeros(plies, dtype=np.int64), wave_front_m=np.full(plies, 1e-3 * t))
    values.update(over)
    return values


def test_history_is_typed_and_keeps_the_result_names():
    h = History(ply_count=2, projectile_part=2, initial_energy_J=1.0)
    for t in (0.0, 1.0, 2.0):
        h.append(**_sample(t))
    assert h.sample_count == 3 and h.time_s == [0.0, 1.0, 2.0]
    assert h["energy/ply_2/kinetic_J"].tolist() == [1.0, 2.0, 3.0]
    assert h["energy/projectile/kinetic_J"].tolist() == [2.0, 3.0, 4.0]
    assert h["energy/hourglass_J"].tolist() == [1.5] * 3
    assert h["momentum/ply_1_kg_m_s"].shape == (3, 3)
    assert h["contact_nodes"].dtype == np.int32 and h["projectile_contacts"].dtype == np.int32
    assert h["energy/initial_J"].tolist() == [1.0] * 3
    assert "impact_point/ply_2/displacement_m" in h and len(dict(h.items())) == len(h)
    assert h["wave_front/ply_2/radius_m"].tolist() == [0.0, 1e-3, 2e-3]
    h.append(**_sample(3.0))  # the mapping follows the samples
    assert h["time_s"].tolist() == [0.0, 1.0, 2.0, 3.0]
    with pytest.raises(ValueError):
        h.append(time_s=4.0)


def test_perforation_time_per_ply_counts_from_the_first_contact():
    time = np.arange(6) * 1e-6
    contact = np.array([0, 0, 1, 1, 0, 0])
    ahead = np.array([[0, 0], [0, 0], [5, 3], [0, 2], [0, 2], [0, 2]])  # zero before contact: not counted
    times = perforation_times(time, contact, ahead)
    assert times[0] == pytest.approx(3e-6) and np.isnan(times[1])
    assert all(np.isnan(perforation_times(time, np.zeros(6), ahead)))

    # a projectile that stopped and turns back has nothing ahead because it leaves the fabric
    v = np.array([100.0, 90.0, 50.0, -1.0, 20.0, 10.0])
    back = perforation_times(time, contact, ahead, v)
    assert back[0] == pytest.approx(4e-6) and np.isnan(back[1])
    assert np.isnan(perforation_times(time, contact, ahead, np.array([100.0, 90.0, 50.0, -1.0, -2.0, -3.0]))[0])


def test_the_tracker_defaults_are_the_named_thresholds():
    assert OutcomeTracker().window == CONTACT_FREE_WINDOW_S == 2.0e-6
