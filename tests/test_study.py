"""The study runner (studies/study.py) and `taichifab study`, over a stand-in executor: no runs, no
Taichi. Each cell's runs answer from a known Recht-Ipson law whose V_bl depends on the cell's ply
count, so the report must recover every cell's V_bl."""

import csv
import io

import h5py
import numpy as np
import pytest

from taichifab.cli import main
from taichifab.studies import factory
from taichifab.studies.recht_ipson import residual_velocity
from taichifab.studies.spec import StudyError, expand, parse_study
from taichifab.studies.store import RunStore
from taichifab.studies.study import run_study
from taichifab.studies.study_progress import StudyProgress, estimate_runs

P = 2.0
NEVER = 9  # a ply count whose target is never perforated (the search cannot bracket it)


def true_v_bl(request) -> float:
    """The stand-in's ballistic limit of a request, m/s: 60 + 40 x plies (1e9 for NEVER plies)."""
    plies = [int(o.split("=", 1)[1]) for o in request.overrides if o.startswith("target.plies=")]
    n = plies[-1] if plies else 1
    return 1e9 if n == NEVER else 60.0 + 40.0 * n


class FakeExecutor:
    """Answers from the law above through a real RunStore (stored runs are read back, never rerun),
    writing the files a report reads: result.h5 with per-ply energies, yarn_damage.png."""

    def __init__(self, folder, workers=2):
        self.store = RunStore(folder)
        self.workers = workers
        self.executed = []

    def run(self, requests):
        for r in requests:
            if self.store.get(r) is None:
                self.executed.append(r)
                self.store.put(r, self._summary(r, self.store.path(r)))
            yield r, self.store.get(r)

    @staticmethod
    def _summary(r, folder) -> dict:
        import matplotlib.pyplot as plt

        folder.mkdir(parents=True, exist_ok=True)
        plies = 2
        with h5py.File(folder / "result.h5", "w") as h5:
            for k in range(1, plies + 1):
                for part in ("kinetic_J", "internal_J", "hourglass_J"):
                    h5.create_dataset(f"history/energy/ply_{k}/{part}", data=np.linspace(0, 1.0 / k, 4))
            h5.create_dataset("history/energy/eroded_J", data=np.zeros(4))
            h5.create_dataset("history/energy/friction_J", data=np.zeros(4))
        images = []
        if r.images:
            plt.imsave(folder / "yarn_damage.png", np.random.default_rng(0).random((8, 16)))
            images = [str(folder / "yarn_damage.png")]
        v, v_bl = r.velocity_m_s, true_v_bl(r)
        perf = v > v_bl
        return dict(impact_velocity_m_s=v, residual_velocity_m_s=float(residual_velocity(v, v_bl, P)) if perf else -3.0,
                    perforated=perf, outcome="perforated" if perf else "rebounded", projectile_mass_kg=0.0011,
                    wall_time_s=2.0, broken_yarns_per_ply=[4, 2], eroded_per_ply=[1, 0], images=images)


def study(tmp_path, compute, plies=(1, 2), **extra):
    spec = parse_study(dict(name="s", axes={"target.plies": list(plies)}, compute=compute, **extra), folder=tmp_path)
    return spec, expand(spec, ["output.images=false"])


def read_csv(path):
    return list(csv.DictReader(open(path)))


def test_limit_study_recovers_each_cells_limit_and_resumes_without_running_again(tmp_path):
    spec, cells = study(tmp_path, {"kind": "limit", "tol_m_s": 2, "residual_points": 3})
    ex = FakeExecutor(tmp_path / "out")
    result = run_study(spec, cells, ex, tmp_path / "out")
    assert not result.failures and result.executed == result.runs == len(ex.executed)
    limits = read_csv(tmp_path / "out" / "limits.csv")
    assert [r["cell"] for r in limits] == ["plies=1", "plies=2"]
    for row, truth in zip(limits, (100.0, 140.0)):
        v0, v100, v_bl = float(row["v0_m_s"]), float(row["v100_m_s"]), float(row["v_bl_m_s"])
        assert v0 <= truth < v100 and v100 - v0 <= 2.0
        assert v_bl == pytest.approx(truth, abs=0.05) and float(row["p"]) == pytest.approx(P, rel=1e-2)
        assert float(row["v_bl_lo_m_s"]) <= v_bl <= float(row["v_bl_hi_m_s"])
        assert row["energy_per_ply_J"] == "3.0;1.5" and row["broken_yarns_per_ply"] == "4;2"
        assert row["first_ply_image"].endswith("yarn_damage.png")
    runs = read_csv(tmp_path / "out" / "study.csv")
    assert len(runs) == len(ex.executed) == sum(int(r["runs"]) for r in limits)
    assert {r["role"] for r in runs} == {"bracket", "residual"}
    assert (tmp_path / "out" / "report.md").is_file() and (tmp_path / "out" / "residual_vs_impact.png").is_file()
    assert (tmp_path / "out" / "cells" / "01_plies_1" / "limit.json").is_file()

    before = (tmp_path / "out" / "study.csv").read_text()
    again = FakeExecutor(tmp_path / "out")  # a restart: every run is in the store
    result = run_study(spec, cells, again, tmp_path / "out")
    assert again.executed == [] and result.executed == 0 and result.runs == len(runs)
    assert (tmp_path / "out" / "study.csv").read_text() == before


def test_at_limit_reports_the_run_nearest_the_limit_with_its_images(tmp_path):
    spec, cells = study(tmp_path, {"kind": "at_limit", "tol_m_s": 4, "residual_points": 0}, plies=(2,))
    run_study(spec, cells, FakeExecutor(tmp_path / "out", workers=1), tmp_path / "out")
    (row,) = read_csv(tmp_path / "out" / "limits.csv")
    assert row["compute"] == "at_limit" and float(row["v0_m_s"]) <= 140.0 < float(row["v100_m_s"])
    assert float(row["v0_m_s"]) <= float(row["v_bl_m_s"]) <= float(row["v100_m_s"])
    at = [r for r in read_csv(tmp_path / "out" / "study.csv") if r["role"] == "at_limit"]
    assert len(at) == 1 and float(at[0]["impact_velocity_m_s"]) == float(row["v_at_limit_m_s"])
    assert row["first_ply_image"] == row["last_ply_image"] != ""
    assert (tmp_path / "out" / "damage_first_last.png").is_file()


def test_velocity_cells_run_their_list_once_each(tmp_path):
    spec, cells = study(tmp_path, {"kind": "velocities", "velocities_m_s": [80, 120, 160]})
    ex = FakeExecutor(tmp_path / "out", workers=3)
    result = run_study(spec, cells, ex, tmp_path / "out")
    assert result.runs == len(ex.executed) == 6 and not any(r.images for r in ex.executed)
    runs = read_csv(tmp_path / "out" / "study.csv")
    assert [(r["cell"], float(r["impact_velocity_m_s"]), r["perforated"]) for r in runs] == [
        ("plies=1", 80.0, "false"), ("plies=1", 120.0, "true"), ("plies=1", 160.0, "true"),
        ("plies=2", 80.0, "false"), ("plies=2", 120.0, "false"), ("plies=2", 160.0, "true")]
    assert {r["role"] for r in runs} == {"list"} and all(r["v_bl_m_s"] == "" for r in
                                                         read_csv(tmp_path / "out" / "limits.csv"))


class BatchRecordingExecutor(FakeExecutor):
    """Records the size of each batch it is handed. With ``fail`` = (velocity, V_bl of its cell),
    that run fails first and, as the local pool does, the runs still in flight are killed: the
    batch yields nothing more."""

    def __init__(self, folder, workers=2, fail=None):
        super().__init__(folder, workers)
        self.batches, self.fail = [], fail

    def run(self, requests):
        from taichifab.studies.api import RunFailed

        requests = list(requests)
        self.batches.append(len(requests))
        failing = [r for r in requests if (r.velocity_m_s, true_v_bl(r)) == self.fail]
        if failing:
            raise RunFailed(f"the run at {failing[0].velocity_m_s:g} m/s failed (exit 1)", failing[0])
        yield from super().run(requests)


def test_the_velocity_lists_of_all_cells_go_to_the_workers_as_one_batch(tmp_path):
    # a seed-like axis of one-velocity cells: run one cell at a time, the second worker would idle
    spec, cells = study(tmp_path, {"kind": "velocities", "velocities_m_s": [120]}, plies=(1, 2, 3, 4))
    ex = BatchRecordingExecutor(tmp_path / "out", workers=2)
    result = run_study(spec, cells, ex, tmp_path / "out")
    assert ex.batches == [4] and result.runs == result.executed == 4
    runs = read_csv(tmp_path / "out" / "study.csv")
    assert [(r["cell"], r["perforated"]) for r in runs] == [
        ("plies=1", "true"), ("plies=2", "false"), ("plies=3", "false"), ("plies=4", "false")]


def test_a_failed_run_of_the_batch_raises_after_the_cells_before_it_are_reported(tmp_path):
    spec, cells = study(tmp_path, {"kind": "velocities", "velocities_m_s": [80, 120]}, plies=(1, 2, 3))
    ex = BatchRecordingExecutor(tmp_path / "out", fail=(120.0, 140.0))  # 120 m/s on 2 plies fails first
    with pytest.raises(RuntimeError, match="120 m/s failed"):
        run_study(spec, cells, ex, tmp_path / "out")
    # the batch was cut short before any run finished; the first cell's runs were run again on their own
    assert ex.batches == [6, 2]
    assert [r["cell"] for r in read_csv(tmp_path / "out" / "study.csv")] == ["plies=1", "plies=1"]
    again = BatchRecordingExecutor(tmp_path / "out")  # fixed and started again: the first cell is not rerun
    run_study(spec, cells, again, tmp_path / "out")
    assert sorted((r.velocity_m_s, true_v_bl(r)) for r in again.executed) == [
        (80.0, 140.0), (80.0, 180.0), (120.0, 140.0), (120.0, 180.0)]


def test_a_run_two_cells_share_is_counted_once(tmp_path):
    spec = parse_study(dict(name="s", axes={"target.plies": [2, 2]}, compute={"kind": "velocities",
                                                                               "velocities_m_s": [120]}),
                       folder=tmp_path)
    cells = expand(spec, ["output.images=false"])
    result = run_study(spec, cells, BatchRecordingExecutor(tmp_path / "out"), tmp_path / "out")
    assert result.runs == result.executed == 1
    assert len(read_csv(tmp_path / "out" / "study.csv")) == 2


def test_a_cell_without_a_bracket_is_reported_and_the_others_still_run(tmp_path):
    spec, cells = study(tmp_path, {"kind": "limit", "tol_m_s": 5, "residual_points": 0}, plies=(NEVER, 1))
    result = run_study(spec, cells, FakeExecutor(tmp_path / "out"), tmp_path / "out")
    assert [label for label, _ in result.failures] == [f"plies={NEVER}"]
    limits = read_csv(tmp_path / "out" / "limits.csv")
    assert limits[0]["v100_m_s"] == "" and float(limits[1]["v0_m_s"]) <= 100.0 < float(limits[1]["v100_m_s"])


def test_the_progress_display_counts_runs_and_shows_each_cells_bracket(tmp_path):
    from rich.console import Console

    spec, cells = study(tmp_path, {"kind": "limit", "tol_m_s": 2, "residual_points": 2})
    assert estimate_runs(cells[0], 2) >= 2 + 2  # at least a bracket round and the residual points
    buf = io.StringIO()
    progress = StudyProgress(Console(file=buf, width=160, force_terminal=False))
    result = run_study(spec, cells, FakeExecutor(tmp_path / "out"), tmp_path / "out", progress=progress)
    text = buf.getvalue()
    assert "cell 1/2 plies=1 done: V0" in text and "tol 2" in text
    assert f"{result.runs} / {result.runs} runs" in progress.header()  # every cell done: planned is exact


class UndecidedFirstExecutor(FakeExecutor):
    """Every run at the scene's own end time ends undecided (in_contact_at_end, not perforated);
    the run with its end time doubled answers from the law: what a short quick scene does."""

    @staticmethod
    def _summary(r, folder) -> dict:
        summary = FakeExecutor._summary(r, folder)
        if not any(o.startswith("solver.end_time_us=") for o in r.overrides):
            summary.update(outcome="in_contact_at_end", perforated=False, residual_velocity_m_s=r.velocity_m_s - 1.0)
        return summary


def test_an_extended_run_supersedes_its_undecided_run_in_the_progress_and_the_counts(tmp_path):
    from rich.console import Console

    spec, cells = study(tmp_path, {"kind": "limit", "tol_m_s": 10, "residual_points": 0}, plies=(1,))
    buf = io.StringIO()
    executor = UndecidedFirstExecutor(tmp_path / "out")
    result = run_study(spec, cells, executor, tmp_path / "out", progress=StudyProgress(Console(file=buf, width=160)))
    row = read_csv(tmp_path / "out" / "limits.csv")[0]
    v0, v100 = float(row["v0_m_s"]), float(row["v100_m_s"])
    assert v0 < true_v_bl(executor.executed[0]) < v100  # the search read the extended runs
    # the progress line tells the same bracket (it told the undecided first runs' before)
    assert f"done: V0 {v0:.1f}, V100 {v100:.1f} m/s" in buf.getvalue(), buf.getvalue()
    assert result.executed == len(executor.executed) == 2 * result.runs  # every velocity ran twice
    assert result.from_store == 0
    from taichifab.studies.cli_study import summary_text

    assert f"{result.runs} runs ({result.executed} run now, {result.runs} of them longer runs of undecided ones, " \
           "0 read from the store)" in summary_text(spec, result, tmp_path / "out")


def write_study(tmp_path, text):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    return str(path)


def test_the_command_runs_a_study_through_the_executor_it_is_given(tmp_path, monkeypatch, capsys):
    made = {}

    def fake_make(store, workers=None, dask=None, threads_per_worker=None, quiet=True):
        made.update(workers=workers, dask=dask, threads=threads_per_worker)
        made["ex"] = FakeExecutor(store.folder, workers or 1)
        return made["ex"]

    monkeypatch.setattr(factory, "make_executor", fake_make)
    path = write_study(tmp_path, "axes: {target.plies: [1]}\ncompute: {kind: limit, tol_m_s: 3, residual_points: 2}\n")
    out = tmp_path / "o"
    assert main(["study", path, "--out", str(out), "--workers", "2", "--threads", "1", "--quiet",
                 "--set", "output.images=false"]) == 0
    assert made["workers"] == 2 and made["threads"] == 1 and made["dask"] is None
    assert all("output.images=false" in r.overrides for r in made["ex"].executed)
    printed = capsys.readouterr().out
    assert "plies=1: V0 " in printed and "V_bl 100.0" in printed and (out / "report.md").is_file()


@pytest.mark.parametrize("text, args, named", [
    ("axes: {target.plies: [1, 2]}\n", ["--set", "target.plies=0"], "target.plies"),
    ("axes: {target.plies: [1, 200]}\n", [], "axes.target.plies[1]"),
    ("compute: {kind: limit, tol: 3}\n", [], "compute.tol: unknown key"),
    ("compute: {kind: guess}\n", [], "kind must be one of limit, at_limit, velocities"),
    ("base: nowhere.yaml\n", [], "base: scene 'nowhere.yaml' not found"),
])
def test_a_bad_study_fails_before_any_run_naming_the_key(tmp_path, monkeypatch, capsys, text, args, named):
    monkeypatch.setattr(factory, "make_executor", lambda *a, **k: pytest.fail("an executor was made"))
    assert main(["study", write_study(tmp_path, text), "--out", str(tmp_path / "o"), "--quiet"] + args) == 2
    assert named in capsys.readouterr().err and not (tmp_path / "o").exists()


def test_bad_options_exit_2(tmp_path, capsys):
    path = write_study(tmp_path, "axes: {target.plies: [1]}\n")
    assert main(["study", path, "--workers", "0"]) == 2
    assert "--workers" in capsys.readouterr().err
    with pytest.raises(StudyError, match="file not found"):
        from taichifab.studies.spec import load_study

        load_study(tmp_path / "missing.yaml")


def test_make_executor_passes_the_dask_address_on(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    from taichifab.studies import dask_executor

    seen = {}
    monkeypatch.setattr(dask_executor, "DaskExecutor", lambda store, address, workers, threads_per_run=None:
                        seen.update(address=address, workers=workers, threads=threads_per_run) or "dask")
    assert factory.make_executor(RunStore(tmp_path), 3, dask="tcp://10.0.0.1:8786", threads_per_worker=2) == "dask"
    assert seen == dict(address="tcp://10.0.0.1:8786", workers=3, threads=2)


def test_a_dask_address_without_a_scheduler_is_a_clear_error(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    from taichifab.studies import dask_executor

    def refuse(*a, **k):
        raise OSError("Timed out trying to connect to tcp://127.0.0.1:1")

    monkeypatch.setattr(dask_executor, "DaskExecutor", refuse)
    with pytest.raises(factory.ExecutorError, match=r"--dask tcp://127.0.0.1:1: cannot reach a Dask scheduler"):
        factory.make_executor(RunStore(tmp_path), dask="tcp://127.0.0.1:1")


def test_the_study_report_takes_the_3d_first_last_panels_before_the_plan_view(tmp_path):
    from taichifab.studies.study import damage_images

    plan, panels = tmp_path / "yarn_damage.png", tmp_path / "damage_first_last.png"
    plan.write_bytes(b"png")
    assert damage_images([str(plan)]) == dict(first_ply=str(plan), last_ply=str(plan))
    panels.write_bytes(b"png")
    assert damage_images([str(plan), str(panels)])["first_ply"] == str(panels)
    assert damage_images([str(tmp_path / "missing.png")]) == {}
