"""``taichifab limit``: option errors (fast), and one real search end to end (slow, ci)."""

import csv
import json
import time

import h5py
import pytest

from taichifab.cli import main
from taichifab.studies.cli_limit import parse_residual_points

TINY_LIMIT = ["--set", "target.size_mm=14", "--set", "target.element_size_mm=0.5",
              "--set", "target.clamp.diameter_mm=12", "--set", "solver.end_time_us=150"]


@pytest.mark.parametrize("args, message", [
    (["--tol-m-s", "0"], "--tol-m-s must be positive"),
    (["--residual-points", "many"], "--residual-points"),
    (["--bracket", "80,fast"], "--bracket"),
    (["--bracket", "0,100"], "--bracket: velocities must be positive"),
    (["--set", "target.plies=0"], "target.plies"),
    (["--bracket", "scene"], "--bracket scene: the scene has no projectile.velocities_m_s"),
])
def test_bad_options_are_named(args, message, tmp_path, capsys):
    assert main(["limit", "--out", str(tmp_path)] + args) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()  # nothing ran


def test_workers_must_be_positive(capsys):
    assert main(["limit", "--workers", "0"]) == 2
    assert "--workers" in capsys.readouterr().err


def test_threads_reach_the_executor(tmp_path, monkeypatch, capsys):
    from taichifab.studies import factory

    seen = {}

    def capture(store, workers, dask=None, threads_per_worker=None, **_):
        seen.update(workers=workers, threads=threads_per_worker)
        raise SystemExit(0)  # stop before any run

    monkeypatch.setattr(factory, "make_executor", capture)
    with pytest.raises(SystemExit):
        main(["limit", "--workers", "2", "--threads", "1", "--out", str(tmp_path)])
    assert seen == {"workers": 2, "threads": 1}
    assert main(["limit", "--threads", "0"]) == 2 and "--threads" in capsys.readouterr().err


def test_bracket_from_the_scene_list():
    from taichifab.config import load_config
    from taichifab.studies.cli_limit import parse_bracket
    from conftest import shipped_config

    loaded = load_config(shipped_config("yu_single_ply.yaml"))
    listed = loaded.scene.projectile.velocities_m_s
    assert parse_bracket("scene", loaded) == [min(listed), max(listed)]
    assert parse_bracket("80, 150") == [80.0, 150.0]


def test_residual_points_option():
    assert parse_residual_points("none") == 0 and parse_residual_points("4") == 4
    assert parse_residual_points("300,350.5") == [300.0, 350.5]


@pytest.mark.slow
@pytest.mark.ci
def test_limit_end_to_end_on_a_tiny_scene(tmp_path, capsys):
    """The default scene shrunk to a 12 mm aperture, tol 20 m/s, two residual points: 5 runs of a
    few seconds each (34 s on a 2-core machine, 55-80 s when it is loaded, 250 s with three other
    jobs on it); then the same command again reads every run from the store (no run's summary is
    rewritten)."""
    tol = 20.0
    args = ["limit"] + TINY_LIMIT + ["--tol-m-s", str(tol), "--residual-points", "2", "--out", str(tmp_path)]
    start = time.perf_counter()
    assert main(args) == 0
    first = time.perf_counter() - start  # reported below, not asserted: a timed test fails on a loaded machine
    out = capsys.readouterr().out
    assert "V0" in out and "Recht-Ipson" in out
    data = json.loads((tmp_path / "limit.json").read_text())
    v0, v100 = data["v0_m_s"], data["v100_m_s"]
    assert v0 < v100 and v100 - v0 <= tol and data["converged"] and data["monotone"]
    rows = list(csv.DictReader(open(tmp_path / "limit.csv")))
    assert len(rows) == data["runs"] >= 3
    for row in rows:  # each row is its stored run, and the outcomes are ordered by velocity
        v, perforated = float(row["impact_velocity_m_s"]), row["perforated"] == "True"
        with h5py.File(row["result"]) as h5:
            assert bool(h5.attrs["perforated"]) == perforated
            assert float(h5.attrs["impact_velocity_m_s"]) == pytest.approx(v, rel=1e-6)
        assert perforated == (v >= v100) and (not perforated) == (v <= v0)
    assert [r["kind"] for r in rows].count("residual") == 2
    assert (tmp_path / "limit.png").stat().st_size > 10_000
    at = data["at_limit"]
    assert len(at["ply_energy_J"]) == 1 and at["ply_energy_J"][0] > 0 and at["images"]
    assert all((tmp_path / "runs").joinpath(p.split("/runs/")[1]).exists() for p in at["images"])
    assert data["recht_ipson"]["v_bl_m_s"] >= v0
    # again: every run comes from the store, and the answer is the same
    stored = {p: p.stat().st_mtime_ns for p in (tmp_path / "runs").glob("*/summary.json")}
    assert main(args) == 0
    assert {p: p.stat().st_mtime_ns for p in (tmp_path / "runs").glob("*/summary.json")} == stored  # none rerun
    again = json.loads((tmp_path / "limit.json").read_text())
    assert (again["v0_m_s"], again["v100_m_s"], again["runs"]) == (v0, v100, data["runs"])
    print(f"limit end to end: {first:.0f} s, {data['runs']} runs")
