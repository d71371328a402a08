"""The ballistic limit of one scene: the search (limit.py) run through an executor, the
Recht-Ipson fit (recht_ipson.py), and what happened at the limit, in a :class:`LimitReport`.

Every run of a search is requested with its damage images, so the images of the run nearest
V_bl are those of the run whose numbers the report gives. (Rerunning that one run with images
would cost a whole run and, multi-threaded, would not reproduce it exactly: the contact sums run
in no fixed order, and near V_bl that can change the outcome.) Rendering adds seconds a run.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from .api import RunOutcome, RunRequest
from .limit import LimitSearch, Round, residual_factors, search_limit
from .recht_ipson import RechtIpsonFit, fit_recht_ipson


@dataclass
class LimitReport:
    """One scene's ballistic limit.

    scene name; config, overrides, arch of its runs; search (:class:`LimitSearch`: V0, V100, every
    outcome, rounds); fit (:class:`RechtIpsonFit`, None when it could not be made: fit_note says
    why); v_bl_m_s the fit's V_bl, else the middle of (V0, V100); nearest the summary of the run
    nearest v_bl_m_s; ply_energy_J the energy each ply holds at the end of that run (J, see
    :func:`ply_energies_J`); eroded_J, friction_J energies of eroded elements and friction
    (whole model, J); broken_yarns_per_ply (None: no yarn-level plies); images of that run;
    wall_time_s of the whole limit; guess_m_s the first guess (None when a bracket was given)."""

    scene: str
    config: str | None
    overrides: list[str]
    arch: str | None
    search: LimitSearch
    fit: RechtIpsonFit | None
    fit_note: str
    v_bl_m_s: float
    nearest: dict
    ply_energy_J: list[float]
    eroded_J: float
    friction_J: float
    broken_yarns_per_ply: list | None
    images: list[str]
    wall_time_s: float
    guess_m_s: float | None = None
    notes: list[str] = field(default_factory=list)


def ballistic_limit(config: str | None, overrides: Sequence[str], executor, tol_m_s: float = 2.0,
                    residual_points: int | Sequence[float] | None = 3, bracket: Sequence[float] | None = None,
                    progress: bool = True, arch: str | None = None, fit_a: bool = False, n_boot: int = 1000,
                    seed: int = 0, out: str | Path | None = None) -> LimitReport:
    """Search, fit and report one scene's ballistic limit; write limit.json, limit.csv, limit.png.

    ``config`` scene YAML (None: the default scene), ``overrides`` its --set items; ``executor``
    an :class:`~taichifab.studies.api.Executor` (its ``workers`` velocities per round);
    ``tol_m_s`` the V100 - V0 to reach, m/s; ``residual_points`` how many residual points above
    V100 (or their velocities, m/s; 0 or None: none); ``bracket`` the first round's velocities
    (m/s; None: the Cunniff guess, cunniff.py); ``fit_a`` fit a too; ``n_boot``, ``seed`` the
    bootstrap; ``out`` where the files go (default: the executor's store folder)."""
    from ..config import load_config
    from .cunniff import guess_limit_m_s
    from .limit_output import write_limit_files

    start = time.perf_counter()
    loaded = load_config(config, list(overrides) + ["projectile.velocities_m_s=null"])
    guess = None if bracket else guess_limit_m_s(loaded.scene)
    residual, factors = _residual_args(residual_points)
    display = RoundPrinter(loaded.scene.name, tol_m_s) if progress else None
    if display is not None and guess is not None:
        display.say(f"first guess {guess:.0f} m/s (Cunniff scaling), {executor.workers} run(s) a round")
    known = stored_outcomes(config, overrides, arch, getattr(executor, "store", None))
    search = search_limit(_evaluator(config, overrides, arch, executor), workers=executor.workers,
                          tol_m_s=tol_m_s, bracket=bracket, guess_m_s=guess, residual=residual,
                          residual_factors=factors, on_round=display.round if display else None, known=known)
    fit, note = _fit(search, fit_a, n_boot, seed)
    report = _assemble(loaded.scene.name, config, overrides, arch, search, fit, note, guess)
    report.wall_time_s = time.perf_counter() - start
    folder = Path(out) if out is not None else Path(executor.store.folder)
    write_limit_files(report, folder)
    return report


def stored_outcomes(config, overrides, arch, store) -> list[RunOutcome]:
    """The outcomes of this scene's runs (``config`` with ``overrides``, on ``arch``) already
    complete in ``store`` (None: none), one per velocity: the search reads them when they spare
    runs (limit.py, step 0). Only runs asked for as this search asks (the same config and
    overrides in the marker's request, a velocity on the search's 0.01 m/s grid), checked against
    the key. A run that ended undecided counts through its longer runs (:func:`extended_request`,
    as the evaluator asks for them; undecided after them all: not perforated, as the evaluator
    counts it), and not at all while one of them is missing."""
    from .limit import VELOCITY_DIGITS

    if store is None:
        return []
    out = []
    for v in store.velocities(RunRequest(config, tuple(overrides), 0.0, arch=arch)):
        if round(v, VELOCITY_DIGITS) != v:
            continue
        request = RunRequest(config, tuple(overrides), float(v), arch=arch)
        summary = store.get(request)
        for _ in range(UNDECIDED_EXTENSIONS):
            if summary is None or summary.get("outcome") != "in_contact_at_end":
                break
            request = extended_request(request)
            summary = store.get(request)
        if summary is not None:
            out.append(RunOutcome(float(v), float(summary["residual_velocity_m_s"]), bool(summary["perforated"]),
                                  dict(summary)))
    return out


def _residual_args(points) -> tuple[list[float] | None, tuple[float, ...] | None]:
    """(velocities, factors) for search_limit from ``residual_points`` (count or velocities)."""
    if points is None or points == 0:
        return None, None
    if isinstance(points, int):
        if points < 0:
            raise ValueError(f"residual_points must be 0 or more, got {points}")
        return None, residual_factors(points)
    return [float(v) for v in points], None


UNDECIDED_EXTENSIONS = 3
"""How many times a run that reached its end time still pushing the fabric (outcome
in_contact_at_end: neither stopped nor through) is run again with its end time doubled before
the search counts it as not perforated (and the report says so): up to 8x the scene's end time.
Three, not two: the .22 FSP at 50 m/s on the quick single ply (70 us) pierces the ply at 78 us
and is then dragged by yarns wrapped over its edge, still at 24.3 m/s at 280 us (4x), and goes
through at 341 us (docs/failure.md, part 3 near the limit)."""


def _evaluator(config, overrides, arch, executor):
    """``evaluate(velocities) -> outcomes`` in the order asked, through the executor. A run that
    ends undecided (in_contact_at_end) is run again with solver.end_time_us doubled, up to
    UNDECIDED_EXTENSIONS times: a short end time must not pass for a stop. Each longer run goes on
    from the shorter one's end state (runloop.checkpoint.END_STATE_NAME, in the shorter run's
    store folder), so it costs only the time it adds."""
    store = getattr(executor, "store", None)

    def evaluate(velocities: list[float]) -> list[RunOutcome]:
        requests = [RunRequest(config, tuple(overrides), float(v), arch=arch, images=True, label=f"{v:g} m/s",
                               keep_end_state=UNDECIDED_EXTENSIONS > 0)
                    for v in velocities]
        got = {r.velocity_m_s: s for r, s in executor.run(requests)}
        for round_ in range(UNDECIDED_EXTENSIONS):
            last = round_ == UNDECIDED_EXTENSIONS - 1
            longer = [extended_request(r, store, keep_end_state=not last) for r in requests
                      if got[r.velocity_m_s].get("outcome") == "in_contact_at_end"]
            if not longer:
                break
            got.update({r.velocity_m_s: s for r, s in executor.run(longer)})
            requests = [next((x for x in longer if x.velocity_m_s == r.velocity_m_s), r) for r in requests]
        return [RunOutcome(r.velocity_m_s, float(got[r.velocity_m_s]["residual_velocity_m_s"]),
                           bool(got[r.velocity_m_s]["perforated"]), dict(got[r.velocity_m_s])) for r in requests]

    return evaluate


def extended_request(request: RunRequest, store=None, keep_end_state: bool = False) -> RunRequest:
    """The same run with twice its end time (solver.end_time_us, as the request resolves it);
    with the run ``store``, going on from ``request``'s end state in its store folder (when it is
    there at run time); ``keep_end_state``: the longer run keeps its own for the next extension."""
    from ..config import load_config
    from ..runloop.checkpoint import END_STATE_NAME

    end_us = load_config(request.config, request.run_overrides()).scene.solver.end_time_us
    return RunRequest(request.config, tuple(request.overrides) + (f"solver.end_time_us={2.0 * end_us:g}",),
                      request.velocity_m_s, arch=request.arch, images=request.images,
                      label=f"{request.label} (end {2.0 * end_us:g} us)", keep_end_state=keep_end_state,
                      continue_from=str(store.path(request) / END_STATE_NAME) if store is not None else None)


def _fit(search: LimitSearch, fit_a: bool, n_boot: int, seed: int) -> tuple[RechtIpsonFit | None, str]:
    """The Recht-Ipson fit of the search's outcomes, or None and why not."""
    o = search.outcomes
    try:
        fit = fit_recht_ipson([x.velocity_m_s for x in o], [x.residual_velocity_m_s for x in o],
                              [x.perforated for x in o], fit_a=fit_a, n_boot=n_boot, seed=seed)
    except ValueError as exc:
        return None, f"no Recht-Ipson fit: {exc} (ask for residual points: --residual-points 3)"
    return fit, ""


def _assemble(name, config, overrides, arch, search, fit, note, guess) -> LimitReport:
    """The report around the run nearest V_bl."""
    v0, v100 = search.v0_m_s, search.v100_m_s
    v_bl = fit.v_bl_m_s if fit is not None else 0.5 * (v0 + v100)
    nearest = min(search.outcomes, key=lambda x: abs(x.velocity_m_s - v_bl)).summary
    notes = list(search.notes) + ([note] if note else [])
    energies, eroded, friction = run_energies_J(nearest)
    if energies is None:
        energies, eroded, friction = [], math.nan, math.nan
        notes.append(f"the run nearest V_bl ({nearest.get('impact_velocity_m_s', math.nan):g} m/s) has no energies in "
                     "its summary and no result.h5 (a store kept without its result files): no energy per ply")
    undecided = [x.velocity_m_s for x in search.outcomes if x.summary.get("outcome") == "in_contact_at_end"]
    if undecided:
        notes.append(f"{len(undecided)} run(s) reached the end time still pushing the fabric (in_contact_at_end, "
                     f"after {UNDECIDED_EXTENSIONS} doublings of the end time; counted as not perforated): at {', '.join(f'{v:g}' for v in undecided)} m/s; "
                     f"a longer solver.end_time_us would decide them")
    if not nearest.get("images"):
        notes.append("the run nearest V_bl has no images (it was stored by a run without images)")
    return LimitReport(name, config, list(overrides), arch, search, fit, note, float(v_bl), nearest, energies,
                       eroded, friction, nearest.get("broken_yarns_per_ply"), list(nearest.get("images") or []),
                       0.0, guess, notes)


def run_energies_J(summary: dict) -> tuple[list[float] | None, float, float]:
    """(per-ply energy, eroded, friction), J, at the last sample of a run: from its summary
    (energy_per_ply_J, eroded_energy_J, friction_energy_J), else from its result.h5
    (:func:`ply_energies_J`; runs stored before the summary carried them), else (None, nan, nan)."""
    if summary.get("energy_per_ply_J") is not None:
        return ([float(e) for e in summary["energy_per_ply_J"]], float(summary.get("eroded_energy_J", math.nan)),
                float(summary.get("friction_energy_J", math.nan)))
    result = summary.get("result")
    if result and Path(result).is_file():
        return ply_energies_J(result)
    return None, math.nan, math.nan


def ply_energies_J(result_h5: str | Path) -> tuple[list[float], float, float]:
    """(per-ply energy, eroded, friction), J, at the last sample of a run's result.h5.

    The energy a ply absorbed is what it holds at the end: its kinetic + internal + hourglass
    energy (/history/energy/ply_k/*). The energy of eroded elements and the frictional
    dissipation are stored for the whole model only (/history/energy/eroded_J, friction_J), so
    they are returned beside the per-ply values, not split among the plies."""
    import h5py

    with h5py.File(result_h5, "r") as h5:
        energy = h5["history/energy"]
        plies = sorted((k for k in energy if k.startswith("ply_")), key=lambda k: int(k.split("_")[1]))
        per_ply = [float(sum(energy[k][part][-1] for part in ("kinetic_J", "internal_J", "hourglass_J")))
                   for k in plies]
        return per_ply, float(energy["eroded_J"][-1]), float(energy["friction_J"][-1])


class RoundPrinter:
    """Progress: one line per round (its velocities, the bracket after it, runs, time)."""

    def __init__(self, name: str, tol_m_s: float):
        from rich.console import Console

        self.console = Console(stderr=True, highlight=False, soft_wrap=True)
        self.name, self.tol, self.start = name, tol_m_s, time.perf_counter()

    def say(self, text: str) -> None:
        self.console.print(f"{self.name}: {text}")

    def round(self, r: Round, runs: int) -> None:
        speeds = ", ".join(f"{v:g}" for v in r.velocities_m_s)
        v0 = "-" if r.v0_m_s is None else f"{r.v0_m_s:g}"
        v100 = "-" if r.v100_m_s is None else f"{r.v100_m_s:g}"
        width = ("" if r.v0_m_s is None or r.v100_m_s is None
                 else f" ({r.v100_m_s - r.v0_m_s:.1f} m/s, tol {self.tol:g})")
        self.say(f"{r.kind} at {speeds} m/s -> V0 {v0}, V100 {v100}{width}; {runs} runs, "
                 f"{time.perf_counter() - self.start:.0f} s")
