"""Result-file contract (README, "Results file"), images, the CLI run and the outcome logic."""

import json

import h5py
import numpy as np
import pytest
import yaml

from taichifab.runloop.outcome import Outcome, OutcomeTracker
from taichifab.cli import main
from taichifab.config import load_config_text

from conftest import TINY


def test_run_writes_the_result_contract(tmp_path, capsys):
    out = tmp_path / "run"
    status = main(["run", "--quiet", "--out", str(out), "--set", "projectile.velocity_m_s=400",
                   "--set", "output.images=true"] + [a for o in TINY if not o.startswith("output.")
                                                      for a in ("--set", o)])
    assert status == 0
    line = capsys.readouterr().out
    assert "residual" in line and "m/s" in line
    from taichifab.render3d import vulkan_problem

    views = (["damage_first_last.png"] if vulkan_problem() else  # the plan view stands in without Vulkan
             ["damage_3d.png", "damage_3d_deflection.png", "damage_3d_stress.png", "damage_first_last.png"])
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["back_face.png", "displacement.png", "final.vtu", "history.png", "result.h5", "energy_per_ply.png",
         "deflection_per_ply.png", "wave_front.png"] + views)
    with h5py.File(out / "result.h5") as h5:
        a = h5.attrs
        for key in ("impact_velocity_m_s", "residual_velocity_m_s", "perforated", "config_yaml", "config_hash",
                    "taichifab_version", "arch", "precision", "wall_time_s", "steps"):
            assert key in a, key
        assert a["impact_velocity_m_s"] == 400.0 and bool(a["perforated"])
        assert a["arch"] == "cpu" and a["precision"] == "f32" and a["steps"] > 0
        # the stored config is the validated one and reproduces the hash
        again = load_config_text(a["config_yaml"])
        assert again.config_hash == a["config_hash"]
        n = h5["history/time_s"].shape[0]
        assert n > 2
        assert h5["history/projectile/velocity_m_s"].shape == (n, 3)
        assert h5["history/projectile/position_m"].shape == (n, 3)
        for part in ("ply_1", "projectile"):
            for kind in ("kinetic_J", "internal_J"):
                assert h5[f"history/energy/{part}/{kind}"].shape == (n,)
        for name in ("total_J", "hourglass_J", "contact_J", "eroded_J"):
            assert h5[f"history/energy/{name}"].shape == (n,)
        eroded = h5["damage/eroded_elements"][:]
        assert len(eroded) > 0 and h5["damage/failure_time_s"].shape == eroded.shape
        assert h5["damage/ply_1"].attrs["eroded_count"] == len(eroded)
        assert not h5["final/quad_alive"][:][eroded].any()
        assert np.isclose(h5["history/projectile/velocity_m_s"][-1, 2], a["residual_velocity_m_s"], rtol=1e-6)
        # the back-face snapshot is the state the summary's peak deflection was read from
        x = h5["final/node_reference_m"][:]
        on_axis = int(np.argmin(np.hypot(x[:, 0], x[:, 1])))
        peak = h5["peak_deflection"]
        assert np.isclose(peak["node_displacement_m"][on_axis, 2], a["max_deflection_m"], rtol=1e-6)
        assert 0.0 < peak.attrs["time_s"] <= a["decision_time_s"]
    assert not list(out.glob(".*partial*"))
    # the summary carries the energies a study's report needs, the same as result.h5's last sample
    from taichifab.studies.ballistic_limit import ply_energies_J

    with h5py.File(out / "result.h5") as h5:
        carried = (list(h5.attrs["energy_per_ply_J"]), h5.attrs["eroded_energy_J"], h5.attrs["friction_energy_J"])
    per_ply, eroded, friction = ply_energies_J(out / "result.h5")
    assert carried[0] == pytest.approx(per_ply, rel=1e-12) and carried[1] == pytest.approx(eroded, rel=1e-12)
    assert carried[2] == pytest.approx(friction, rel=1e-12) and eroded > 0.0


def test_run_json_summary(tmp_path, capsys):
    status = main(["run", "--quiet", "--json", "--out", str(tmp_path), "--set", "projectile.velocity_m_s=30",
                   "--set", "solver.end_time_us=150"] + [a for o in TINY for a in ("--set", o)])
    assert status == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["perforated"] is False and summary["residual_velocity_m_s"] < 0


def test_instability_exits_with_status_3_and_no_result(tmp_path, capsys):
    status = main(["run", "--quiet", "--out", str(tmp_path), "--set", "solver.time_step_us=0.3",
                   "--set", "projectile.velocity_m_s=100"] + [a for o in TINY for a in ("--set", o)])
    assert status == 3
    assert "solver.time_step_us" in capsys.readouterr().err
    assert not (tmp_path / "result.h5").exists()


def test_outcome_tracker():
    t = OutcomeTracker(window=1e-6)
    assert t.update(0.0, False, 100.0, 50) is None  # not touched yet
    assert t.update(1e-6, True, 90.0, 50) is None
    assert t.update(1.5e-6, False, 80.0, 0) is None  # window not closed
    assert t.update(2.5e-6, False, 80.0, 0) == Outcome.PERFORATED
    assert t.residual_velocity == 80.0
    t = OutcomeTracker(window=1e-6)
    t.update(1e-6, True, 10.0, 50)
    assert t.update(3e-6, False, -5.0, 50) == Outcome.REBOUNDED and t.residual_velocity == -5.0
    t = OutcomeTracker(window=1e-6)
    t.update(1e-6, True, 10.0, 50)
    assert t.finish(2e-6, True, 3.0, 50) == Outcome.IN_CONTACT_AT_END and t.notes


def test_shipped_default_scene_is_valid_yaml():
    from taichifab.config.loader import DEFAULT_SCENE

    assert yaml.safe_load(DEFAULT_SCENE.read_text())["target"]["model"] == "macro"


def test_verify_writes_the_json_contract(tmp_path, capsys):
    path = tmp_path / "verify.json"
    assert main(["verify", "--case", "areal_density", "--case", "areal_density_macro", "--json", str(path)]) == 0
    cases = json.loads(path.read_text())["cases"]
    assert [c["name"] for c in cases] == ["areal_density", "areal_density_macro"]
    for c in cases:
        assert set(c) >= {"name", "expected", "measured", "rel_error", "tolerance", "passed"}
        assert c["passed"] is True
    assert "2 passed, 0 failed" in capsys.readouterr().out
    assert main(["verify", "--case", "no_such_case"]) == 2


def test_verify_jobs_run_families_in_processes_and_keep_the_order():
    from taichifab.verification import run_cases

    names = ["yarn_wave_speed", "areal_density", "projectile_mass_sphere"]  # two families: two jobs
    serial = run_cases(only=names, jobs=1)
    parallel = run_cases(only=names, jobs=2)
    assert [c.name for c in parallel.cases] == names
    for a, b in zip(serial.cases, parallel.cases):
        assert b.passed and b.measured == pytest.approx(a.measured, rel=1e-4), (a, b)


def test_frames_give_a_paraview_series_and_an_animation(tmp_path):
    out = tmp_path / "frames"
    status = main(["run", "--quiet", "--out", str(out), "--set", "output.frames=3", "--set", "output.images=true",
                   "--set", "projectile.velocity_m_s=400"] + [a for o in TINY if not o.startswith("output.")
                                                                for a in ("--set", o)])
    assert status == 0
    vtus = sorted((out / "frames").glob("frame_*.vtu"))
    assert len(vtus) >= 2
    index = (out / "series.pvd").read_text()
    assert all(f"frames/{v.name}" in index for v in vtus)
    assert (out / "animation.gif").stat().st_size > 0
    assert not list(out.rglob(".*partial*"))
    import meshio

    last = meshio.read(vtus[-1])
    assert last.points.shape[1] == 3 and "displacement_m" in last.point_data
