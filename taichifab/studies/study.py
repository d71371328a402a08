"""Run a study: every cell of a :class:`~taichifab.studies.spec.StudySpec` through ONE executor and
ONE run store (``OUT/runs/``), its results mapped into the report's rows (report.py), the report
rewritten after every finished cell.

Per cell, by its ``compute``:

- ``limit``: :func:`~taichifab.studies.ballistic_limit.ballistic_limit` (bracket, k-section,
  residual points, Recht–Ipson) with the cell's scene and overrides; its files (limit.json,
  limit.csv, limit.png) go to ``OUT/cells/<n>_<label>/``;
- ``at_limit``: the same search, and the report at the limit is that of the run nearest V_bl
  (its energy per ply, broken yarns per ply and damage images), which is ballistic_limit's own
  report; that run's row has the role ``at_limit``;
- ``velocities``: the cell's velocity list through the executor, in one batch;
- ``v50``: a V50 campaign (v50_limit.py, stochastic yarn strength): a row per shot, role
  ``shot``, and the probit V50 with its interval; v50.json, v50.csv and v50.png in the cell's
  folder.

The velocity lists of every ``velocities`` cell go to the executor first, as ONE batch, so a
study of many small cells (a seed axis of one velocity each, say) keeps every worker busy; then
the cells are reported one after the other, the searches and campaigns running in turn, each
round using all the executor's workers. Every run goes through the store, so a study killed at any point
(SIGKILL included) and started again reads every finished run back instead of running it: the
searches are deterministic in their outcomes, so they ask again for the same velocities.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass, field
from pathlib import Path

from .api import RunOutcome, RunRequest
from .report import CellResult, write_report
from .spec import Cell, StudySpec

SEARCH_ROLES = {"stored": "bracket", "bracket": "bracket", "expand": "bracket", "section": "bracket", "residual": "residual"}
"""Run role in study.csv for each kind of search round (limit.py)."""


@dataclass
class StudyResult:
    """What a study did: ``cells`` the report's cell results (in study order); ``failures``
    (label, why) of cells whose search found no bracket; ``written`` the report files; ``runs``
    distinct runs the study used (one a velocity: a longer run of an undecided one supersedes it);
    ``executed`` processes run by this call (the longer runs included); ``from_store`` of the
    ``runs``, those read whole from the store (none of their runs run now); ``wall_time_s`` of
    this call."""

    cells: list[CellResult]
    failures: list[tuple[str, str]] = field(default_factory=list)
    written: dict = field(default_factory=dict)
    runs: int = 0
    executed: int = 0
    from_store: int = 0
    wall_time_s: float = 0.0


def run_study(spec: StudySpec, cells: list[Cell], executor, out: str | Path, arch: str | None = None,
              progress=None) -> StudyResult:
    """Run ``cells`` (:func:`~taichifab.studies.spec.expand` of ``spec``, validated) through
    ``executor`` (whose store should be ``OUT``'s) and write the report into ``out``; ``arch``
    'cpu' / 'cuda' for every run (None: each scene's); ``progress`` a
    :class:`~taichifab.studies.study_progress.StudyProgress` (None: silent). A failed run raises
    its RuntimeError after the report of the finished cells was written."""
    from .limit import SearchError
    from .study_progress import QuietProgress

    out = Path(out)
    progress = progress or QuietProgress()
    tracked = TrackingExecutor(executor, progress)
    result = StudyResult(cells=[])
    start = time.perf_counter()
    progress.start(spec.name, cells, executor.workers)
    try:
        listed, batch_error = run_velocity_lists(cells, tracked, arch, progress)
        for n, cell in enumerate(cells):
            tracked.cell = n
            try:
                if cell.compute.kind == "velocities":
                    done = listed_cell(cell, listed, batch_error, tracked, arch)
                else:
                    progress.cell_started(n)
                    done = run_cell(cell, tracked, cell_folder(out, n, cell), arch)
            except SearchError as exc:
                result.failures.append((cell.label, str(exc)))
                done = CellResult.of(cell, [dict(s, role="bracket") for s in tracked.seen(n)])
            result.cells.append(done)
            result.written = write_report(out, result.cells, spec.name, spec.description)
            progress.cell_finished(n, done)
    finally:
        progress.stop()
    result.runs, result.executed = tracked.runs, tracked.executed
    result.from_store = tracked.runs - len(tracked.ran)
    result.wall_time_s = time.perf_counter() - start
    return result


def cell_folder(out: Path, n: int, cell: Cell) -> Path:
    """``OUT/cells/<n>_<label as a file name>/``: where a search cell's limit files go."""
    slug = re.sub(r"[^A-Za-z0-9._-]+", "_", cell.label).strip("_") or "cell"
    return out / "cells" / f"{n + 1:02d}_{slug}"


def run_cell(cell: Cell, executor, folder: Path, arch: str | None) -> CellResult:
    """One cell's results, by its compute kind."""
    if cell.compute.kind == "velocities":
        return velocity_cell(cell, executor, arch)
    if cell.compute.kind == "v50":
        return v50_cell(cell, executor, folder, arch)
    return limit_cell(cell, executor, folder, arch)


def run_velocity_lists(cells: list[Cell], tracked: "TrackingExecutor", arch: str | None,
                       progress) -> tuple[dict[RunRequest, dict], Exception | None]:
    """Every ``velocities`` cell's runs through ``tracked`` in one batch (each run recorded for
    every cell that lists it): ({request: summary} of the runs that finished, the RuntimeError
    that stopped the batch or None). A failed run does not raise here: :func:`listed_cell`
    reports the cells before it and raises it at its own cell."""
    owners: dict[RunRequest, list[int]] = {}
    for n, cell in enumerate(cells):
        if cell.compute.kind == "velocities":
            for v in cell.velocities_m_s:
                owners.setdefault(cell.request(v, arch=arch), []).append(n)
    for n in sorted({n for cells_of in owners.values() for n in cells_of}):
        progress.cell_started(n)
    got: dict[RunRequest, dict] = {}
    try:
        for request, summary in tracked.run(list(owners), owners=owners):
            got[request] = summary
    except RuntimeError as exc:
        return got, exc
    return got, None


def listed_cell(cell: Cell, got: dict[RunRequest, dict], batch_error: Exception | None, executor,
                arch: str | None) -> CellResult:
    """A ``velocities`` cell's result from the batch's runs (:func:`run_velocity_lists`). When the
    batch stopped on a failed run before this cell's runs all finished: the failure is raised at
    the cell that holds the failed run; another cell's runs that the stop cut short (the local
    pool kills the runs in flight) are run now, through ``executor`` (from their checkpoints)."""
    from .api import same_run

    requests = [cell.request(v, arch=arch) for v in cell.velocities_m_s]
    missing = [r for r in requests if r not in got]
    if missing:
        failed = getattr(batch_error, "request", None)
        if batch_error is not None and (failed is None or any(same_run(failed, r) for r in missing)):
            raise batch_error
        got = {**got, **dict(executor.run(missing))}
    return CellResult.of(cell, [dict(got[r], role="list") for r in requests])


def v50_cell(cell: Cell, executor, folder: Path, arch: str | None) -> CellResult:
    """The cell's V50 campaign (v50_limit.py; its files in the cell's folder): a run row per shot
    (role 'shot', with its strength seed) and a limit row with V50, its interval, V10 and V90."""
    from .v50_limit import v50_limit

    c = cell.compute
    report = v50_limit(cell.config, list(cell.overrides), executor, velocities=c.velocities,
                       replicates=c.replicates, placement=c.placement, bracket=c.bracket_m_s, seed0=c.seed0,
                       arch=arch, out=folder)
    camp = report.campaign
    rows = [dict(s.summary, role="shot", strength_seed=s.seed) for s in camp.shots]
    row = dict(v0_m_s=camp.v0_m_s, v100_m_s=camp.v100_m_s, runs=camp.runs, notes=list(report.notes))
    if camp.probit is not None:
        f = camp.probit
        row.update(v50_m_s=f.v50_m_s, v50_ci_m_s=list(f.v50_ci_profile_m_s), v10_m_s=f.v10_m_s, v90_m_s=f.v90_m_s,
                   sigma_m_s=f.sigma_m_s, v50_logit_m_s=camp.logit.v50_m_s if camp.logit else None)
    else:  # no zone of mixed results: V50 lies in the gap, reported as its middle with the gap as bounds
        row.update(v50_ci_m_s=[camp.v0_m_s, camp.v100_m_s])
    return CellResult.of(cell, rows, row)


def velocity_cell(cell: Cell, executor, arch: str | None) -> CellResult:
    """The cell's velocity list, one batch through the executor, without images."""
    got = dict(executor.run([cell.request(v, arch=arch) for v in cell.velocities_m_s]))
    return listed_cell(cell, got, None, executor, arch)


def limit_cell(cell: Cell, executor, folder: Path, arch: str | None) -> CellResult:
    """The cell's ballistic limit (ballistic_limit's search, fit and report at the run nearest
    V_bl), as run rows and a limit row."""
    from .ballistic_limit import ballistic_limit

    c = cell.compute
    report = ballistic_limit(cell.config, list(cell.overrides), executor, tol_m_s=c.tol_m_s,
                             residual_points=c.residual_points, bracket=c.bracket_m_s, progress=False,
                             arch=arch, fit_a=c.free_a, out=folder)
    at_limit = c.kind == "at_limit"
    rows = search_rows(report, at_limit)
    return CellResult.of(cell, rows, limit_row(report, images=not at_limit or c.images))


def search_rows(report, at_limit: bool) -> list[dict]:
    """One run row per run of the search, with its role (the run nearest V_bl: 'at_limit' when
    the cell asks for the report at its limit)."""
    roles = {}
    for r in report.search.rounds:
        for v in r.velocities_m_s:
            roles.setdefault(round(float(v), 2), SEARCH_ROLES.get(r.kind, r.kind))
    nearest = float(report.nearest["impact_velocity_m_s"])
    rows = []
    for o in report.search.outcomes:
        role = roles.get(round(o.velocity_m_s, 2), "bracket")
        if at_limit and o.velocity_m_s == nearest:
            role = "at_limit"
        rows.append(dict(o.summary, role=role))
    return rows


def limit_row(report, images: bool = True) -> dict:
    """The report's limit row (report.py's schema) of a :class:`LimitReport`, with its ``notes``
    (the search's and the fit's, e.g. runs that ended still in contact), which the command prints."""
    s, fit = report.search, report.fit
    row = dict(v0_m_s=s.v0_m_s, v100_m_s=s.v100_m_s, v_bl_m_s=report.v_bl_m_s, runs=s.runs,
               v_at_limit_m_s=float(report.nearest["impact_velocity_m_s"]),
               energy_per_ply_J=list(report.ply_energy_J), broken_yarns_per_ply=report.broken_yarns_per_ply,
               damage_per_ply=report.nearest.get("damage_per_ply"),
               notes=list(report.notes))
    if fit is not None:
        row.update(v_bl_ci_m_s=list(fit.v_bl_ci_m_s), p=fit.p, p_ci=list(fit.p_ci), a=fit.a,
                   a_ci=list(fit.a_ci) if fit.a_free else None, band=fit_band(fit, s))
    damage = damage_images(report.images)
    if images and damage:
        row["images"] = damage
    return row


def fit_band(fit, search, points: int = 60) -> dict:
    """The fit's bootstrap band of residual velocities from V_bl's lower bound to the highest
    impact velocity, m/s (report.py's ``band``)."""
    import numpy as np

    lo_v = min(fit.v_bl_ci_m_s[0], fit.v_bl_m_s)
    hi_v = max(o.velocity_m_s for o in search.outcomes)
    v = np.linspace(lo_v, max(hi_v, lo_v * 1.01), points)
    lo, hi = fit.band(v)
    return dict(v_i_m_s=v.tolist(), lo_m_s=np.asarray(lo).tolist(), hi_m_s=np.asarray(hi).tolist())


DAMAGE_IMAGES = ("damage_first_last.png", "yarn_damage.png")
"""The run images that show the first and the last ply's damage in one picture, in order of
preference: render3d's mechanism-coloured panels, else render.py's plan view of the yarns."""


def damage_images(images: list[str]) -> dict:
    """{first_ply, last_ply} image paths of a run (the same picture for both: it draws the two
    plies in one); {} when the run has none."""
    present = {Path(p).name: str(p) for p in images or [] if Path(p).is_file()}
    for name in DAMAGE_IMAGES:
        if name in present:
            return dict(first_ply=present[name], last_ply=present[name])
    return {}


def shot_key(request: RunRequest) -> tuple:
    """What makes a run another shot of its cell: its velocity and, in a V50 campaign, its strength
    seed (a longer run of the same shot, its end time doubled, is the same shot)."""
    from .v50_limit import SEED_KEY

    seeds = tuple(item for item in request.overrides if item.startswith(f"{SEED_KEY}="))
    return (request.velocity_m_s,) + seeds


class TrackingExecutor:
    """The study's executor wrapped: every run it yields is recorded for the current cell
    (``cell``) and told to the progress display, new or read from the store."""

    def __init__(self, executor, progress):
        self.inner, self.progress = executor, progress
        self.store = getattr(executor, "store", None)
        self.workers = executor.workers
        self.cell = 0
        self._seen: dict[int, dict[float, dict]] = {}
        self.runs = self.executed = 0
        self.ran: set = set()  # (cell, shot) of the runs with a process run now

    def run(self, requests, owners: dict[RunRequest, list[int]] | None = None):
        """The inner executor's (request, summary) pairs, each recorded for the current cell, or
        for the cells ``owners`` names for it (a batch of several cells' runs)."""
        from .api import same_run

        requests = list(requests)
        stored = {r for r in requests if self.store is not None and self.store.get(r) is not None}
        counted: list[RunRequest] = []  # runs already counted in this batch (another cell's request for it)
        for request, summary in self.inner.run(requests):
            cells = owners.get(request, [self.cell]) if owners else [self.cell]
            first = not any(same_run(request, c) for c in counted)
            counted.append(request)
            for n, cell in enumerate(cells):
                self._record(cell, request, summary, request in stored, counted=first and n == 0)
            yield request, summary

    def _record(self, cell: int, request: RunRequest, summary: dict, from_store: bool, counted: bool = True) -> None:
        """A velocity met again is the longer run of one that ended undecided
        (ballistic_limit.UNDECIDED_EXTENSIONS): it supersedes the earlier one, here and in the
        progress display, and is counted as executed when it ran, not as another run. A run two
        cells share is counted once (``counted`` False for the second)."""
        runs = self._seen.setdefault(cell, {})
        key = shot_key(request)
        if key not in runs and counted:
            self.runs += 1
        runs[key] = summary
        self.executed += counted and not from_store
        if counted and not from_store:
            self.ran.add((cell, key))
        self.progress.run_done(cell, RunOutcome.from_summary(summary), from_store or not counted)

    def seen(self, cell: int) -> list[dict]:
        """The summaries of the runs the cell has had so far."""
        return list(self._seen.get(cell, {}).values())
