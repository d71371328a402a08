"""The run store and the local executor: completion marker, version, kill -9, failures, caching.

The runs here are a stand-in process (``fake_run`` below: it writes a result.h5 and prints a
JSON summary like ``taichifab run --json``), so the tests take seconds and start no Taichi; the
real command line is covered by tests/test_limit_cli.py.
"""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from taichifab import __version__
from taichifab.studies import executor as executor_module
from taichifab.studies.api import RunRequest
from taichifab.studies.executor import LocalExecutor, default_workers, run_command
from taichifab.studies.factory import ExecutorError, make_executor
from taichifab.studies.store import MARKER, RunStore

FAKE_RUN = textwrap.dedent('''
    import json, os, sys, time
    args = sys.argv[1:]
    out = args[args.index("--out") + 1]
    v = [float(a.split("=")[1]) for a in args if a.startswith("projectile.velocity_m_s=")][0]
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "started"), "w") as fh:
        fh.write(str(os.getpid()))
    time.sleep(float(os.environ.get("FAKE_SLEEP_S", "0")))
    if v == float(os.environ.get("FAKE_FAIL_AT", "-1")):
        print("taichifab: the run went unstable at step 12", file=sys.stderr)
        sys.exit(3)
    open(os.path.join(out, "result.h5"), "wb").write(b"fake")
    with open(os.path.join(os.environ["FAKE_LOG"], f"{v:g}.{time.time_ns()}"), "w") as fh:
        fh.write(" ".join(args))
    print(json.dumps(dict(impact_velocity_m_s=v, residual_velocity_m_s=max(v - 100.0, -10.0), perforated=v > 100,
                          outcome="perforated" if v > 100 else "rebounded", wall_time_s=0.1,
                          result=os.path.join(out, "result.h5"), images=[])))
''')


@pytest.fixture
def fake(tmp_path, monkeypatch):
    """Replace the run command by the stand-in; returns the folder where each run logs itself."""
    script = tmp_path / "fake_run.py"
    script.write_text(FAKE_RUN)
    log = tmp_path / "log"
    log.mkdir()
    monkeypatch.setenv("FAKE_LOG", str(log))
    real = run_command

    def fake_command(request, out, threads):
        return [sys.executable, str(script)] + real(request, out, threads)[3:]

    monkeypatch.setattr(executor_module, "run_command", fake_command)
    return log


def req(v, **kw):
    return RunRequest(None, ("target.size_mm=14",), float(v), **kw)


def test_store_put_get_path_and_the_marker(tmp_path):
    store = RunStore(tmp_path)
    r = req(120)
    assert store.path(r) == tmp_path / "runs" / r.key() and store.get(r) is None
    store.path(r).mkdir(parents=True)
    (store.path(r) / "result.h5").write_bytes(b"x")  # a result but no marker: incomplete
    assert store.get(r) is None
    (store.path(r) / f".{MARKER}.partial.123").write_text('{"summary": {')  # a torn temporary
    assert store.get(r) is None
    store.put(r, dict(impact_velocity_m_s=120.0, result="/elsewhere/result.h5", images=["/elsewhere/a.png"]))
    got = store.get(r)
    assert got["impact_velocity_m_s"] == 120.0
    assert got["result"] == str(store.path(r) / "result.h5") and got["images"] == [str(store.path(r) / "a.png")]
    record = json.loads((store.path(r) / MARKER).read_text())
    assert record["taichifab_version"] == __version__ and record["key"] == r.key()
    assert record["request"] == dict(config=None, overrides=["target.size_mm=14"], velocity_m_s=120.0, arch=None,
                                     images=False, label="")
    assert not list(store.path(r).glob(".*partial*"))[1:]  # only the torn one we planted is left
    with pytest.raises(RuntimeError, match="refusing"):
        store.clear(r)


def test_the_key_names_scene_velocity_and_arch_not_images(tmp_path):
    assert req(120).key() == req(120, images=True, label="x").key()
    assert len({req(120).key(), req(121).key(), req(120, arch="cuda").key()}) == 3


def test_the_key_ignores_labels_other_fidelities_and_checks_but_not_physics(tmp_path):
    """Editing the quick table of a scene, its checks or its name keeps its standard runs."""
    import yaml

    from conftest import shipped_config

    scene = yaml.safe_load(Path(shipped_config("yu_single_ply.yaml")).read_text())
    edited = dict(scene, name="renamed", description="other words", checks=[],
                  fidelities=dict(scene["fidelities"], quick={"target.size_mm": 30}))
    other = tmp_path / "edited.yaml"
    other.write_text(yaml.safe_dump(edited))
    key = lambda path, *sets: RunRequest(str(path), sets, 100.0).key()
    assert key(shipped_config("yu_single_ply.yaml")) == key(other)
    assert key(shipped_config("yu_single_ply.yaml"), "fidelity=quick") != key(other, "fidelity=quick")
    assert key(shipped_config("yu_single_ply.yaml")) != key(other, "target.meso.strength_scale=1.2")


def test_executor_runs_caches_and_reruns_another_version(tmp_path, fake):
    store = RunStore(tmp_path)
    ex = LocalExecutor(store, workers=2, threads_per_worker=1)
    got = dict(ex.run([req(50), req(150), req(150)]))  # the duplicate is one run
    assert got[req(150)]["perforated"] and not got[req(50)]["perforated"] and len(list(fake.iterdir())) == 2
    assert "--threads 1" in next(fake.glob("150.*")).read_text()
    assert "--no-images" in next(fake.glob("150.*")).read_text()
    assert dict(ex.run([req(50), req(150)])) == got and len(list(fake.iterdir())) == 2  # from the store
    marker = store.path(req(150)) / MARKER
    record = json.loads(marker.read_text())
    marker.write_text(json.dumps(dict(record, taichifab_version="0.0.0-other")))
    assert store.get(req(150)) is None
    dict(ex.run([req(150)]))
    assert len(list(fake.glob("150.*"))) == 2  # the other version's run was run again


def test_a_failed_run_names_velocity_status_and_message(tmp_path, fake, monkeypatch):
    monkeypatch.setenv("FAKE_FAIL_AT", "77")
    store = RunStore(tmp_path)
    with pytest.raises(RuntimeError, match=r"at 77 m/s failed \(exit 3\): taichifab: the run went unstable"):
        dict(LocalExecutor(store, workers=1).run([req(77)]))
    assert store.get(req(77)) is None and not (store.path(req(77)) / MARKER).exists()


def test_kill_9_leaves_no_complete_marker_and_the_restart_loses_no_finished_run(tmp_path, fake):
    """A parent killed with SIGKILL while its second run is in flight: the first run stays
    complete, the second has no marker (and its process died with the parent); a restart runs
    only the second."""
    driver = tmp_path / "driver.py"
    driver.write_text(textwrap.dedent(f'''
        import sys
        sys.path[:0] = {[str(Path(__file__).parent), *sys.path]!r}
        from taichifab.studies import executor as m
        from taichifab.studies.store import RunStore
        from test_run_store import req, run_command
        script = {str(tmp_path / "fake_run.py")!r}
        m.run_command = lambda r, out, t: [sys.executable, script] + run_command(r, out, t)[3:]
        for r, s in m.LocalExecutor(RunStore({str(tmp_path)!r}), workers=1).run([req(60), req(160)]):
            print("done", s["impact_velocity_m_s"], flush=True)
    '''))
    env = dict(os.environ, FAKE_SLEEP_S="30", PYTHONPATH=os.pathsep.join(sys.path))
    store = RunStore(tmp_path)
    dict(LocalExecutor(store, workers=1).run([req(60)]))  # the first run is finished beforehand
    proc = subprocess.Popen([sys.executable, str(driver)], env=env, stdout=subprocess.PIPE, text=True)
    started = store.path(req(160)) / "started"
    deadline = time.time() + 60
    while not started.exists() and time.time() < deadline:
        time.sleep(0.1)
    assert started.exists(), "the second run never started"
    child = int(started.read_text())
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert store.get(req(60)) is not None and store.get(req(160)) is None
    for _ in range(100):  # the run process follows its parent (PR_SET_PDEATHSIG)
        if not _alive(child):
            break
        time.sleep(0.05)
    assert not _alive(child)
    before = len(list(fake.iterdir()))
    got = dict(LocalExecutor(store, workers=1).run([req(60), req(160)]))  # the restart, without the sleep
    assert set(got) == {req(60), req(160)} and len(list(fake.iterdir())) == before + 1  # only 160 ran


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as fh:  # a zombie is dead
        return fh.read().split(")")[-1].split()[0] != "Z"


def test_defaults_and_the_factory(tmp_path, monkeypatch):
    assert default_workers(2) == 1 and default_workers(1) == 1 and default_workers(16) == 8
    ex = make_executor(RunStore(tmp_path), 2)
    assert isinstance(ex, LocalExecutor) and ex.workers == 2 and ex.threads_per_worker >= 1
    with pytest.raises(ExecutorError, match="--workers"):
        make_executor(RunStore(tmp_path), 0)
    monkeypatch.setitem(sys.modules, "dask", None)  # as if dask were not installed
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    with pytest.raises(ExecutorError, match=r"pip install taichifab\[cluster\]"):
        make_executor(RunStore(tmp_path), 2, dask="local")
    cmd = run_command(req(120, arch="cuda", images=True), tmp_path, 3)
    assert cmd[1:4] == ["-m", "taichifab", "run"] and "--no-images" not in cmd
    assert cmd[-4:] == ["--arch", "cuda", "--threads", "3"]


def test_a_study_finds_the_runs_a_limit_search_stored_under_another_path_to_the_same_scene(tmp_path, monkeypatch):
    """`taichifab limit configs/rabb_4ply.yaml` stores its request's config as typed; a study names
    the same scene by its resolved path. Both are one scene: the store lists the marker's velocity
    for either (the key, checked after, is the physics hash of the resolved scene); a copy of the
    file's bytes is the same scene too, another scene is not."""
    from conftest import shipped_config

    scene = Path(shipped_config("rabb_2ply.yaml")).resolve()
    monkeypatch.chdir(scene.parent.parent)
    typed = f"{scene.parent.name}/{scene.name}"  # configs/rabb_2ply.yaml, from the repository root
    store = RunStore(tmp_path)
    stored = RunRequest(typed, (), 175.0)
    store.path(stored).mkdir(parents=True)
    store.put(stored, dict(impact_velocity_m_s=175.0, residual_velocity_m_s=-7.1, perforated=False))
    assert store.velocities(RunRequest(str(scene), (), 0.0)) == [175.0]
    copy = tmp_path / "copy.yaml"
    copy.write_bytes(scene.read_bytes())
    assert store.velocities(RunRequest(str(copy), (), 0.0)) == [175.0]
    assert store.get(RunRequest(str(scene), (), 175.0))["residual_velocity_m_s"] == -7.1
    assert store.velocities(RunRequest(str(scene.parent / "rabb_4ply.yaml"), (), 0.0)) == []
    assert store.velocities(RunRequest(str(scene), ("target.plies=3",), 0.0)) == []
