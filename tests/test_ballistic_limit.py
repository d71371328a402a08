"""ballistic_limit() and its files over a stand-in executor (no runs, no Taichi): the report, the
energy per ply read from result.h5, limit.json / limit.csv / limit.png."""

import csv
import json

import h5py
import numpy as np
import pytest

from taichifab.studies.ballistic_limit import ballistic_limit, ply_energies_J
from taichifab.studies.recht_ipson import residual_velocity
from taichifab.studies.store import RunStore

V_BL, P = 97.0, 2.5


class FakeExecutor:
    """Answers every request from a known Recht-Ipson target, writing a small result.h5 per run."""

    def __init__(self, folder, workers=2):
        self.store = RunStore(folder)
        self.workers = workers
        self.requests = []

    def run(self, requests):
        for r in requests:
            self.requests.append(r)
            v = r.velocity_m_s
            perf = v > V_BL
            folder = self.store.path(r)
            folder.mkdir(parents=True, exist_ok=True)
            with h5py.File(folder / "result.h5", "w") as h5:
                for k, scale in ((1, 1.0), (2, 0.5)):
                    for part in ("kinetic_J", "internal_J", "hourglass_J"):
                        h5.create_dataset(f"history/energy/ply_{k}/{part}", data=np.linspace(0, scale, 5))
                h5.create_dataset("history/energy/eroded_J", data=np.linspace(0, 0.2, 5))
                h5.create_dataset("history/energy/friction_J", data=np.linspace(0, 0.1, 5))
            (folder / "damage.png").write_bytes(b"png")
            summary = dict(impact_velocity_m_s=v, residual_velocity_m_s=float(residual_velocity(v, V_BL, P)) if perf
                           else -5.0, perforated=perf, outcome="perforated" if perf else "rebounded",
                           projectile_mass_kg=0.000692, wall_time_s=1.0, broken_yarns_per_ply=[3, 1],
                           images=[str(folder / "damage.png")])
            self.store.put(r, summary)
            yield r, self.store.get(r)


def test_report_files_and_energy(tmp_path):
    ex = FakeExecutor(tmp_path)
    rep = ballistic_limit(None, ["target.plies=2"], ex, tol_m_s=2.0, residual_points=3, progress=False, n_boot=200)
    s = rep.search
    assert s.converged and s.v0_m_s <= V_BL < s.v100_m_s and s.v100_m_s - s.v0_m_s <= 2.0
    assert all(r.images for r in ex.requests)  # every run asks for its images
    assert all(len(r.velocities_m_s) <= 2 for r in s.rounds if r.kind != "residual")
    assert [len(r.velocities_m_s) for r in s.rounds if r.kind == "residual"] == [3]
    assert rep.fit.v_bl_m_s == pytest.approx(V_BL, abs=0.05) and rep.fit.p == pytest.approx(P, rel=1e-3)
    assert abs(float(rep.nearest["impact_velocity_m_s"]) - rep.v_bl_m_s) <= 2.0
    assert rep.ply_energy_J == pytest.approx([3.0, 1.5]) and rep.eroded_J == pytest.approx(0.2)
    assert rep.broken_yarns_per_ply == [3, 1] and rep.images[0].endswith("damage.png")
    data = json.loads((tmp_path / "limit.json").read_text())
    assert data["runs"] == s.runs and data["v_bl_from"] == "recht_ipson"
    assert data["at_limit"]["ply_energy_J"] == pytest.approx([3.0, 1.5])
    rows = list(csv.DictReader(open(tmp_path / "limit.csv")))
    assert len(rows) == s.runs and rows[0]["kind"] == "bracket" and rows[-1]["kind"] == "residual"
    assert (tmp_path / "limit.png").read_bytes()[:4] == b"\x89PNG"


def test_without_a_fit_the_middle_of_the_bracket_is_reported(tmp_path):
    ex = FakeExecutor(tmp_path, workers=1)
    rep = ballistic_limit(None, [], ex, tol_m_s=5.0, residual_points=None, bracket=[96.0, 99.0],
                          progress=False, n_boot=50)
    assert [r.velocities_m_s for r in rep.search.rounds] == [[96.0, 99.0]]  # within tol at once
    assert rep.fit is None and "at least 2 perforating points" in rep.fit_note  # one perforation only
    assert rep.v_bl_m_s == 97.5 and json.loads((tmp_path / "limit.json").read_text())["v_bl_from"] == "bracket_middle"


def test_ply_energies_read_the_last_sample(tmp_path):
    path = tmp_path / "r.h5"
    with h5py.File(path, "w") as h5:
        for k in (1, 2, 10):
            for part in ("kinetic_J", "internal_J", "hourglass_J"):
                h5.create_dataset(f"history/energy/ply_{k}/{part}", data=[0.0, float(k)])
        h5.create_dataset("history/energy/eroded_J", data=[0.0, 0.5])
        h5.create_dataset("history/energy/friction_J", data=[0.0, 0.25])
    assert ply_energies_J(path) == ([3.0, 6.0, 30.0], 0.5, 0.25)  # ply order 1, 2, 10 (not 1, 10, 2)


def test_energies_come_from_the_summary_then_result_h5_then_none(tmp_path):
    from taichifab.studies.ballistic_limit import run_energies_J

    carried = dict(energy_per_ply_J=[1.0, 2.0], eroded_energy_J=0.5, friction_energy_J=0.25,
                   result=str(tmp_path / "absent.h5"))
    assert run_energies_J(carried) == ([1.0, 2.0], 0.5, 0.25)
    path = tmp_path / "r.h5"
    with h5py.File(path, "w") as h5:
        for part in ("kinetic_J", "internal_J", "hourglass_J"):
            h5.create_dataset(f"history/energy/ply_1/{part}", data=[0.0, 1.0])
        h5.create_dataset("history/energy/eroded_J", data=[0.0, 0.5])
        h5.create_dataset("history/energy/friction_J", data=[0.0, 0.25])
    assert run_energies_J(dict(result=str(path))) == ([3.0], 0.5, 0.25)  # stored before summaries had them
    per_ply, eroded, friction = run_energies_J(dict(result=str(tmp_path / "absent.h5")))
    assert per_ply is None and np.isnan(eroded) and np.isnan(friction)


class StoreFirst(FakeExecutor):
    """What every executor does (RunStore.partition): stored runs are read, not run again."""

    def run(self, requests):
        stored, to_run = self.store.partition(requests)
        yield from stored
        yield from super().run([group[0] for group in to_run.values()])


def test_a_search_reads_the_scenes_runs_already_in_its_store(tmp_path):
    first = StoreFirst(tmp_path, workers=2)
    ballistic_limit(None, ["target.plies=2"], first, tol_m_s=2.0, residual_points=None, bracket=[90.0, 130.0],
                    progress=False, n_boot=50)
    ballistic_limit(None, ["target.plies=3"], first, tol_m_s=50.0, residual_points=None, bracket=[60.0, 99.0],
                    progress=False, n_boot=50)  # another scene in the same store: not this search's runs
    again = StoreFirst(tmp_path, workers=2)
    # a bracket below the limit, as a user restarting a search by hand might give: it must not expand
    rep = ballistic_limit(None, ["target.plies=2"], again, tol_m_s=2.0, residual_points=None, bracket=[70.0, 80.0],
                          progress=False, n_boot=50)
    assert not again.requests and rep.search.rounds[0].kind == "stored" and len(rep.search.rounds) == 1
    assert rep.search.converged and rep.search.v0_m_s <= V_BL < rep.search.v100_m_s
    assert {o.velocity_m_s for o in rep.search.outcomes}.isdisjoint({60.0, 99.0})  # the 3-ply runs
    rows = list(csv.DictReader(open(tmp_path / "limit.csv")))
    assert {r["kind"] for r in rows} == {"stored"}


def test_a_store_kept_without_result_files_still_reports(tmp_path):
    ex = FakeExecutor(tmp_path)
    ballistic_limit(None, ["target.plies=2"], ex, tol_m_s=2.0, residual_points=3, progress=False, n_boot=50)
    for h5 in (tmp_path / "runs").glob("*/result.h5"):  # as a store copied with its summaries only
        h5.unlink()

    again = StoreFirst(tmp_path)
    rep = ballistic_limit(None, ["target.plies=2"], again, tol_m_s=2.0, residual_points=3, progress=False, n_boot=50)
    assert not again.requests  # nothing rerun: the summaries are the completion markers
    assert rep.ply_energy_J == [] and any("no energy per ply" in n for n in rep.notes)


class ShortRunExecutor(FakeExecutor):
    """Like FakeExecutor, but a stopping run (v <= V_BL) ends undecided (in_contact_at_end, still
    moving in) unless its end time is at least ``factor`` x the scene's: a scene whose end time
    is too short."""

    factor = 4

    def run(self, requests):
        for r, summary in super().run(requests):
            long_enough = any(o.startswith("solver.end_time_us=") and float(o.split("=")[1]) >= self.factor * 150.0
                              for o in r.overrides)
            if not summary["perforated"] and not long_enough:
                summary = dict(summary, outcome="in_contact_at_end", residual_velocity_m_s=0.3 * r.velocity_m_s)
                self.store.put(r, summary)
            yield r, summary


@pytest.mark.parametrize("factor, end_times", [(4, {300, 600}), (8, {300, 600, 1200})])
def test_undecided_runs_are_run_longer_not_counted_as_stops(tmp_path, factor, end_times):
    ex = ShortRunExecutor(tmp_path)
    ex.factor = factor
    rep = ballistic_limit(None, [], ex, tol_m_s=2.0, residual_points=0, progress=False, n_boot=50)
    s = rep.search
    # every stop in the search is a decided one, from a run of `factor` x the end time (150 us)
    stops = [o for o in s.outcomes if not o.perforated]
    assert stops and all(o.summary["outcome"] == "rebounded" for o in stops)
    assert s.v0_m_s <= V_BL < s.v100_m_s
    extended = [r for r in ex.requests if any(o.startswith("solver.end_time_us=") for o in r.overrides)]
    assert {o for r in extended for o in r.overrides if o.startswith("solver.end_time_us=")} == {
        f"solver.end_time_us={t}" for t in end_times}




def test_each_longer_run_goes_on_from_the_shorter_runs_end_state_in_the_store(tmp_path):
    """The search asks every run to keep its end state when it ends undecided, and each longer
    run to go on from the end state in the store folder of the run it extends (only the last
    extension keeps none: nothing extends it); what is run is the same (the key leaves both out)."""
    from taichifab.runloop.checkpoint import END_STATE_NAME
    from taichifab.studies.ballistic_limit import UNDECIDED_EXTENSIONS
    from taichifab.studies.api import RunRequest

    ex = ShortRunExecutor(tmp_path)
    ex.factor = 8
    ballistic_limit(None, [], ex, tol_m_s=2.0, residual_points=0, progress=False, n_boot=50)
    by_end = {}
    for r in ex.requests:
        end = [float(o.split("=")[1]) for o in r.overrides if o.startswith("solver.end_time_us=")]
        by_end.setdefault(end[-1] if end else 150.0, []).append(r)
    assert sorted(by_end) == [150.0, 300.0, 600.0, 1200.0] and UNDECIDED_EXTENSIONS == 3
    assert all(r.keep_end_state and r.continue_from is None for r in by_end[150.0])
    for shorter, longer in ((150.0, 300.0), (300.0, 600.0), (600.0, 1200.0)):
        for r in by_end[longer]:
            base = next(b for b in by_end[shorter] if b.velocity_m_s == r.velocity_m_s)
            assert r.continue_from == str(ex.store.path(base) / END_STATE_NAME)
            assert r.keep_end_state == (longer < 1200.0)
            plain = RunRequest(r.config, r.overrides, r.velocity_m_s, arch=r.arch)
            assert r.key() == plain.key()
