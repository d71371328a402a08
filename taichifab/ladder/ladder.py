"""Run a ladder (its rungs through a study executor) and measure each rung against the finest.

Every rung is one run of the scene at one velocity, through the same executors and run store as
the studies (local processes or Dask), so an interrupted ladder resumes and a ladder can go to a
cluster. Per rung: the residual velocity (or, where the finest rung stops the projectile, the
peak deflection and the time of arrest), the energy the projectile lost, broken yarns,
perforation time per ply, wall time (the run's time loop), steps, elements, element-updates per
second; and the error of each against the finest rung.

Importing this module never imports Taichi.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..studies.api import RunRequest
from ..velocity_list import energy_lost_J
from .spec import Ladder


@dataclass
class RungResult:
    """What one rung measured (SI units) and its errors against the finest rung: ``error`` the
    relative error of the compared quantity (``compared``: residual velocity, or peak deflection
    for a stopping scene), ``error_abs`` its difference in the quantity's unit,
    ``energy_error`` the relative error of the energy absorbed."""

    rung: str
    overrides: tuple
    outcome: str
    perforated: bool
    residual_velocity_m_s: float
    max_deflection_m: float
    decision_time_s: float
    energy_absorbed_J: float
    broken_yarns: int
    perforation_time_per_ply_s: list
    wall_time_s: float
    steps: int
    element_count: int
    element_updates_per_s: float
    compared: str = ""
    error: float = math.nan
    error_abs: float = math.nan
    energy_error: float = math.nan
    pareto: bool = False
    summary: dict = field(default_factory=dict, repr=False)


def rung_result(rung, summary: dict) -> RungResult:
    """A rung's measurements from its run summary (``taichifab run --json``)."""
    wall = float(summary["wall_time_s"])
    steps = int(summary["steps"])
    elements = int(summary["element_count"])
    return RungResult(
        rung=rung.name, overrides=tuple(rung.overrides), outcome=str(summary["outcome"]),
        perforated=bool(summary["perforated"]), residual_velocity_m_s=float(summary["residual_velocity_m_s"]),
        max_deflection_m=float(summary["max_deflection_m"]), decision_time_s=float(summary["decision_time_s"]),
        energy_absorbed_J=float(energy_lost_J(summary)), broken_yarns=int(sum(summary.get("broken_yarns_per_ply") or [])),
        perforation_time_per_ply_s=[float(t) for t in summary.get("perforation_time_per_ply_s") or []],
        wall_time_s=wall, steps=steps, element_count=elements,
        element_updates_per_s=elements * steps / wall if wall > 0 else math.nan, summary=dict(summary))


def _relative(value: float, reference: float) -> float:
    return abs(value - reference) / abs(reference) if reference else (0.0 if value == reference else math.inf)


def measure_errors(results: list[RungResult], reference: str) -> None:
    """Each rung's errors against the rung named ``reference``, and which rungs lie on the
    Pareto front of (wall time, error): none cheaper is also more accurate."""
    ref = next(r for r in results if r.rung == reference)
    key = "residual_velocity_m_s" if ref.perforated else "max_deflection_m"
    for r in results:
        value, target = getattr(r, key), getattr(ref, key)
        r.compared = key
        r.error_abs = value - target
        r.error = _relative(value, target)
        r.energy_error = _relative(r.energy_absorbed_J, ref.energy_absorbed_J)
    for r in results:
        r.pareto = not any((o.wall_time_s <= r.wall_time_s and o.error <= r.error)
                           and (o.wall_time_s < r.wall_time_s or o.error < r.error) for o in results)


def run_ladder(config: str | None, overrides: list[str], velocity_m_s: float, ladder: Ladder, executor,
               arch: str | None = None, on_result=None) -> list[RungResult]:
    """Run every rung of ``ladder`` at ``velocity_m_s`` (m/s) through ``executor``; results in
    ladder order with their errors. ``on_result(rung_result)`` is called as each finishes."""
    requests = {rung.name: RunRequest(config, tuple(overrides) + tuple(rung.overrides), float(velocity_m_s),
                                      arch=arch, label=rung.name) for rung in ladder.rungs}
    by_label = {rung.name: rung for rung in ladder.rungs}
    done: dict[str, RungResult] = {}
    for request, summary in executor.run(list(requests.values())):
        result = rung_result(by_label[request.label], summary)
        done[request.label] = result
        if on_result is not None:
            on_result(result)
    results = [done[r.name] for r in ladder.rungs]
    measure_errors(results, ladder.reference)
    return results
