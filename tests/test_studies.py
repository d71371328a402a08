"""Ply stacks, per-ply results, velocity lists with resume, scene checks, the shipped scenes."""

from pathlib import Path

import h5py
import numpy as np
import pytest

from taichifab import simulator
from taichifab.cli import main
from taichifab.config import load_config

from conftest import shipped_config

CONFIGS = sorted((Path(__file__).resolve().parents[1] / "configs").glob("*.yaml"))
STUDY_SCENES = [p for p in CONFIGS if not p.name.startswith("single_ply")]  # (all validate: test_config)


@pytest.mark.slow
@pytest.mark.ci
def test_three_ply_stack_is_pierced_ply_by_ply_and_the_balance_closes():
    r = simulator.run(load_config(shipped_config("plies_3.yaml"), ["fidelity=quick", "projectile.velocities_m_s=null",
                                                           "projectile.velocity_m_s=600", "solver.end_time_us=15",
                                                           "solver.output_interval_us=0.1", "output.images=false",
                                                           "output.profile_times_us=[1, 2]",
                                                           "solver.deterministic=true"]),
                      progress=False)
    s, h = r.summary, r.history
    assert np.all(np.isfinite(h["energy/total_J"]))
    assert s["energy_balance_error"] < 0.05
    # every ply took energy from the projectile: the back ply was loaded through the front two
    assert all(h[f"energy/ply_{k}/internal_J"].max() > 0.0 for k in (1, 2, 3))
    t1, t2, t3 = s["perforation_time_per_ply_s"]
    assert np.all(np.isfinite([t1, t2, t3])) and s["residual_velocity_m_s"] > 500
    # the flat face of the FSP loads the stack together at this speed: the plies are pierced
    # together, not one after another, in an order that is NOT asserted. Pierced one after
    # another, each only once the one in front had gone, the last would follow the first by about
    # two single-ply piercing times (the first ply's time, min(t), at least); together, the
    # spread is a fraction of it. The bound splits the two: spread < 1.5 min(t). The times move
    # from run to run (contact forces summed in parallel in the default mode; in the deterministic
    # mode, which this run uses, with the summation order): five default-mode runs gave 3.3/3.6/4.2, 3.8/3.5/3.8, 3.3/3.5/4.3,
    # 3.3/3.6/4.6 and 3.3/3.6/3.1 us, one under load 2.8 to 5.0 us; deterministic 4.5/3.6/3.6 us
    # before b34272e (its candidate-list sort changed the summation order) and 5.3/2.7/3.5 us
    # after it on the development machine. The first bound, a fixed 2 us, sat inside that
    # scatter (the 2.2 and 2.6 us spreads), so it failed on the physics it meant to pass.
    assert max(t1, t2, t3) - min(t1, t2, t3) < 1.5 * min(t1, t2, t3)
    assert len(r.final["profiles"]) == 2 and r.final["profiles"][1][1]["warp"].shape[1] == 2


def test_velocity_list_table_resume_and_checks(tmp_path, capsys):
    args = ["run", "--set", "target.size_mm=14", "--set", "target.element_size_mm=0.5",
            "--set", "target.clamp.diameter_mm=12", "--set", "solver.end_time_us=60", "--set", "output.images=false",
            "--set", "projectile.velocities_m_s=[60, 300]", "--out", str(tmp_path), "--quiet",
            "--set", 'checks=[{name: stops, quantity: perforated, op: "==", value: false, velocity_m_s: 60}, '
                     '{name: perforates, quantity: perforated, op: "==", value: true, velocity_m_s: 300}, '
                     '{name: impossible, quantity: residual_velocity_m_s, op: ">", value: 1000}]']
    assert main(args + ["--check"]) == 1  # the impossible check fails
    out = capsys.readouterr().out
    assert "check PASS  stops" in out and "check PASS  perforates" in out and "check FAIL  impossible" in out
    table = (tmp_path / "velocities.csv").read_text().splitlines()
    assert len(table) == 3 and table[1].startswith("60,") and ",True," in table[2]
    with h5py.File(tmp_path / "v_300" / "result.h5") as h5:
        assert float(h5.attrs["residual_velocity_m_s"]) > 0
    # a second call finds both runs complete and does not run them again
    assert main(args) == 0
    assert capsys.readouterr().out.count("already done") == 2


def test_fidelity_overrides_and_errors(capsys):
    quick = load_config(shipped_config("yu_single_ply.yaml"), ["fidelity=quick"]).scene
    assert quick.target.size_mm == 24 and quick.projectile.velocities_m_s == [200]
    ref = load_config(shipped_config("yu_single_ply.yaml"), ["fidelity=reference", "target.meso.elements_across=4"]).scene
    assert ref.target.meso.elements_per_span == 7 and ref.target.meso.elements_across == 4  # --set wins
    assert main(["validate", shipped_config("yu_single_ply.yaml"), "--set", "fidelity=huge"]) == 2
    assert "fidelity" in capsys.readouterr().err


CI_TIER_SCENES = {"yu_single_ply", "plies_3"}  # the calibrated single ply and one multi-ply stack


@pytest.mark.slow
@pytest.mark.parametrize("path", [pytest.param(p, id=p.stem, marks=[pytest.mark.ci] if p.stem in CI_TIER_SCENES else [])
                                  for p in STUDY_SCENES])
def test_every_shipped_scene_runs_at_quick_fidelity_and_passes_its_checks(path, tmp_path, capsys):
    status = main(["run", str(path), "--set", "fidelity=quick", "--out", str(tmp_path), "--quiet", "--no-images",
                   "--check"])
    out = capsys.readouterr().out
    assert status == 0, out  # 1 = a check failed
    assert "check PASS" in out and "check FAIL" not in out  # at least one check applied to the quick run
    assert (tmp_path / "velocities.csv").exists()
