"""Yarn-level ply: weave at rest, contact, energy balance, breakage, buffers."""

import numpy as np
import pytest

from taichifab import simulator
from taichifab.errors import SimulationError

from conftest import meso_scene


def test_untouched_weave_stays_at_rest():
    r = simulator.run(meso_scene("projectile.standoff_mm=30", "solver.end_time_us=4", "solver.early_stop=false"),
                      progress=False)
    ke = r.history["energy/ply_1/kinetic_J"]
    # crossing yarns touch with zero overlap by construction: nothing moves beyond round-off
    assert ke.max() < 1e-10
    assert r.history["energy/contact_J"].max() < 1e-12
    assert np.abs(r.final["node_displacement_m"]).max() < 1e-9


@pytest.mark.parametrize("formulation", ["one_point", "full"])
def test_elastic_impact_on_the_weave_conserves_energy(formulation):
    r = simulator.run(meso_scene("projectile.velocity_m_s=30", "contact.friction=0", "solver.end_time_us=15",
                                 "target.fabric.yarn_material.strength_GPa=null", "solver.precision=f64",
                                 "solver.early_stop=false", f"target.meso.formulation={formulation}"),
                      progress=False)
    assert r.history["contact_nodes"].max() > 0
    assert r.summary["energy_balance_error"] < 0.01
    assert r.history["energy/ply_1/internal_J"].max() > 1e-3 * r.history["energy/initial_J"][0]  # yarns loaded


@pytest.mark.slow
@pytest.mark.ci  # 43 s: the CI tier (README, "Tests")
def test_low_speed_is_stopped_without_breakage():
    r = simulator.run(meso_scene("projectile.velocity_m_s=8", "solver.end_time_us=170"), progress=False)
    s = r.summary
    assert not s["perforated"] and s["residual_velocity_m_s"] <= 0.0
    assert s["broken_yarns_per_ply"] == [0]
    h = r.history
    ie = h["energy/ply_1/internal_J"]
    assert h["energy/hourglass_J"].max() < 0.10 * ie.max()


def test_high_speed_perforates_with_broken_yarns(tmp_path):
    from taichifab import io

    r = simulator.run(meso_scene("projectile.velocity_m_s=400", "solver.end_time_us=40"), progress=False)
    s = r.summary
    assert s["perforated"], s
    assert 0.0 < s["residual_velocity_m_s"] < 400.0
    assert s["broken_yarns_per_ply"][0] > 0
    assert s["energy_balance_error"] < 0.02
    assert np.all(np.isfinite(r.final["node_displacement_m"]))
    path = io.write_result(tmp_path, r)
    import h5py

    with h5py.File(path) as h5:
        assert h5["damage/ply_1"].attrs["broken_yarns"] == s["broken_yarns_per_ply"][0]


def test_contact_overflow_is_reported():
    with pytest.raises(SimulationError, match="contact.candidates_per_node"):
        simulator.run(meso_scene("contact.candidates_per_node=4", "solver.end_time_us=2"), progress=False)
