"""Checkpoint and restart (runloop/checkpoint.py, `taichifab run --checkpoint-min`): a run killed
with SIGKILL part way and started again goes on from its last checkpoint and ends bit for bit
where the run without the interruption ends (deterministic mode); a checkpoint of another scene
is not used; the run store keeps a checkpoint when it clears an incomplete run's folder."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENE = [str(ROOT / "configs" / "yu_single_ply.yaml"), "--set", "fidelity=quick", "--set", "projectile.velocities_m_s=null",
         "--set", "projectile.velocity_m_s=150", "--set", "solver.deterministic=true", "--set", "solver.end_time_us=8",
         "--no-images", "--quiet", "--json", "--threads", "1"]


def command(out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "taichifab", "run", *SCENE, "--out", str(out), *extra]


def summary(proc: subprocess.CompletedProcess) -> dict:
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def checkpoint_time_s(path: Path) -> float:
    try:
        with h5py.File(path, "r") as h5:
            return float(h5.attrs["time_s"])
    except (OSError, KeyError):
        return -1.0


def assert_the_same_run(straight_out: Path, expected: dict, out: Path, got: dict) -> None:
    """The run in ``out`` (summary ``got``) is the straight run's: figures and histories bit for bit."""
    for key in ("residual_velocity_m_s", "steps", "outcome", "max_deflection_m", "energy_balance_error",
                "broken_yarns_per_ply", "eroded_per_ply", "contact_builds"):
        assert got[key] == expected[key], key
    with h5py.File(straight_out / "result.h5", "r") as a, h5py.File(out / "result.h5", "r") as b:
        for name in ("history/time_s", "history/energy/total_J", "history/projectile/velocity_m_s"):
            assert np.array_equal(a[name][()], b[name][()]), name


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    out = tmp_path_factory.mktemp("straight")
    return out, summary(subprocess.run(command(out), capture_output=True, text=True, cwd=ROOT))


@pytest.mark.slow
@pytest.mark.ci  # about 100 s with the straight run: the CI tier (README, "Tests")
def test_a_run_killed_and_started_again_ends_bit_for_bit_where_the_straight_run_ends(straight, tmp_path):
    straight_out, expected = straight
    out = tmp_path / "resumed"
    proc = subprocess.Popen(command(out, "--checkpoint-min", "0.0001"), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, cwd=ROOT)
    deadline = time.monotonic() + 300
    while checkpoint_time_s(out / "checkpoint.h5") < 3e-6:  # past a third of the run's 8 us
        assert proc.poll() is None, "the run ended before it was killed: make the scene longer"
        assert time.monotonic() < deadline
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (out / "result.h5").exists()
    killed_at = checkpoint_time_s(out / "checkpoint.h5")
    got = summary(subprocess.run(command(out, "--checkpoint-min", "0.0001"), capture_output=True, text=True, cwd=ROOT))
    assert any(n.startswith("resumed from the checkpoint at") for n in got["notes"]), got["notes"]
    assert 3.0 <= killed_at * 1e6 < 8.0
    assert_the_same_run(straight_out, expected, out, got)
    assert not (out / "checkpoint.h5").exists()  # the finished run removes it


@pytest.mark.slow
def test_a_checkpoint_of_another_scene_is_not_used(straight, tmp_path):
    _, expected = straight
    other = tmp_path / "other"
    proc = subprocess.Popen([sys.executable, "-m", "taichifab", "run", *SCENE, "--set", "projectile.velocity_m_s=120",
                             "--out", str(other), "--checkpoint-min", "0.0001"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
    while checkpoint_time_s(other / "checkpoint.h5") < 1e-6:
        assert proc.poll() is None
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    got = summary(subprocess.run(command(other, "--checkpoint-min", "60"), capture_output=True, text=True, cwd=ROOT))
    assert any("not used: its physics_hash" in n for n in got["notes"]), got["notes"]
    assert got["residual_velocity_m_s"] == expected["residual_velocity_m_s"] and got["steps"] == expected["steps"]


@pytest.mark.slow
def test_a_damaged_checkpoint_is_not_used(straight, tmp_path):
    _, expected = straight
    out = tmp_path / "damaged"
    out.mkdir()
    (out / "checkpoint.h5").write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(range(256)) * 8)  # a truncated file
    got = summary(subprocess.run(command(out, "--checkpoint-min", "60"), capture_output=True, text=True, cwd=ROOT))
    assert any(n.startswith(f"checkpoint {out / 'checkpoint.h5'} not used") for n in got["notes"]), got["notes"]
    assert got["residual_velocity_m_s"] == expected["residual_velocity_m_s"] and got["steps"] == expected["steps"]


def test_the_store_keeps_a_checkpoint_when_it_clears_an_incomplete_run(tmp_path):
    from taichifab.studies.api import RunRequest
    from taichifab.studies.executor import run_command
    from taichifab.studies.store import RunStore

    store = RunStore(tmp_path)
    request = RunRequest(None, (), 100.0)
    folder = store.path(request)
    (folder / "sub").mkdir(parents=True)
    (folder / "checkpoint.h5").write_bytes(b"state")
    (folder / "result.h5").write_bytes(b"half")
    (folder / "sub" / "x.png").write_bytes(b"png")
    assert store.clear(request) == folder
    assert sorted(p.name for p in folder.iterdir()) == ["checkpoint.h5"]
    assert "--checkpoint-min" in run_command(request, folder, 1)


def test_a_request_goes_on_from_an_end_state_only_when_it_is_there_and_removes_it_once_complete(tmp_path):
    from taichifab.studies.api import RunRequest
    from taichifab.studies.executor import consume_end_state, run_command

    end_state = tmp_path / "base" / "end_state.h5"
    request = RunRequest(None, (), 100.0, keep_end_state=True, continue_from=str(end_state))
    cmd = run_command(request, tmp_path / "out", 1)
    assert "--keep-end-state" in cmd and "--continue-from" not in cmd  # not there (yet): from t = 0
    end_state.parent.mkdir()
    end_state.write_bytes(b"state")
    cmd = run_command(request, tmp_path / "out", 1)
    assert cmd[cmd.index("--continue-from") + 1] == str(end_state)
    assert "--keep-end-state" not in run_command(RunRequest(None, (), 100.0), tmp_path / "out", 1)
    consume_end_state(request)
    assert not end_state.exists()


def test_checkpoint_min_refuses_a_velocity_list_and_bad_values(tmp_path):
    from taichifab.cli import main

    assert main(["run", str(ROOT / "configs" / "yu_single_ply.yaml"), "--set", "fidelity=quick",
                 "--out", str(tmp_path), "--checkpoint-min", "5"]) == 2
    assert main(["run", "--checkpoint-min", "-1"]) == 2


@pytest.mark.slow
@pytest.mark.ci  # about 60 s beside the straight run: the study engine's extensions stand on it
def test_a_run_continued_from_a_shorter_runs_end_state_ends_bit_for_bit_where_the_straight_run_ends(straight, tmp_path):
    """The same scene to 4 us (--keep-end-state: it ends in contact, undecided, and keeps its
    end state), then to 8 us from that end state (--continue-from): the straight 8 us run's
    figures and history, bit for bit (deterministic mode); the short run's end state of another
    velocity is refused, and a decided run keeps none."""
    straight_out, expected = straight
    short = tmp_path / "short"
    first = summary(subprocess.run(command(short, "--set", "solver.end_time_us=4", "--keep-end-state"),
                                   capture_output=True, text=True, cwd=ROOT))
    assert first["outcome"] == "in_contact_at_end"
    end_state = short / "end_state.h5"
    assert 4.0e-6 <= checkpoint_time_s(end_state) < 4.1e-6  # the step that reached the end time
    out = tmp_path / "continued"
    got = summary(subprocess.run(command(out, "--continue-from", str(end_state)), capture_output=True, text=True,
                                 cwd=ROOT))
    assert any(n.startswith("continued from the end state") for n in got["notes"]), got["notes"]
    assert_the_same_run(straight_out, expected, out, got)
    other = summary(subprocess.run(command(tmp_path / "other", "--set", "projectile.velocity_m_s=120",
                                           "--set", "solver.end_time_us=5", "--continue-from", str(end_state)),
                                   capture_output=True, text=True, cwd=ROOT))
    assert any(n.startswith("end state") and "not used" in n for n in other["notes"]), other["notes"]
    assert other["steps"] > 0 and not (tmp_path / "other" / "end_state.h5").exists()  # no --keep-end-state
