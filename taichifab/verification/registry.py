"""The ordered registry of the verification cases and the run of them (``taichifab verify``).

Each family module holds its cases; this module imports them all and lists the cases in the
table's order. No family module imports this one.
"""

from __future__ import annotations

from typing import Callable

from . import (bending, contact, energy, friction, mass, multiscale, patch, penalty, projectile, waves,
               yarn)
from .case import CaseResult, Report

CASES: dict[str, Callable[[str], CaseResult]] = {
    "membrane_wave_speed": waves.case_membrane_wave_speed,
    "membrane_wave_speed_matched": waves.case_membrane_wave_speed_matched,
    "yarn_wave_speed": waves.case_yarn_wave_speed,
    "areal_density": mass.case_areal_density,
    "energy_conservation": energy.case_energy_conservation,
    "energy_conservation_weave": energy.case_energy_conservation_weave,
    "weave_at_rest": contact.case_weave_at_rest,
    "shell_patch_test": patch.case_shell_patch_test,
    "friction_coefficient": friction.case_friction_coefficient,
    "crossing_yarns_no_penetration": contact.case_crossing_yarns_no_penetration,
}


for _v in (100.0, 200.0, 300.0):
    _strain, _kink = yarn._smith_cases(_v)
    CASES[f"smith_strain_{_v:.0f}"] = _strain
    CASES[f"smith_kink_speed_{_v:.0f}"] = _kink


CASES["hex_patch_test"] = projectile.case_hex_patch_test
CASES["steel_bar_wave_speed"] = projectile.case_steel_bar_wave_speed
CASES["hertz_contact_time"] = projectile.case_hertz_contact_time

CASES["interface_reflection_matched"] = multiscale.case_interface_reflection_matched
CASES["interface_reflection_seed"] = multiscale.case_interface_reflection_seed

for _module in (mass, friction, bending, penalty):
    CASES.update(_module.CASES)


def run_cases(arch: str = "cpu", only: list[str] | None = None, jobs: int = 1) -> Report:
    """Run the cases ``only`` (default: all), in the table's order. ``jobs`` > 1 runs the families
    in that many processes at once, each with its share of the CPU threads: the cases are mostly
    one-threaded kernel compiles and small models, so on 2 cores two jobs take about 0.6 of the
    time. The cases of one family module stay in one process (they share cached studies)."""
    from ..errors import ConfigError

    names = list(CASES) if not only else only
    unknown = [n for n in names if n not in CASES]
    if unknown:
        raise ConfigError([("--case", f"unknown case(s) {unknown}; allowed: {', '.join(CASES)}")])
    groups: dict[str, list[str]] = {}
    for name in names:
        groups.setdefault(CASES[name].__module__, []).append(name)
    jobs = max(1, min(int(jobs), len(groups)))
    if jobs == 1:
        return Report([CASES[n](arch) for n in names])
    import multiprocessing
    import os
    from concurrent.futures import ProcessPoolExecutor

    threads = max(1, (os.cpu_count() or 1) // jobs)
    done: dict[str, CaseResult] = {}
    with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"),
                             initializer=_job_threads, initargs=(threads,)) as pool:
        for results in pool.map(_run_family, [(arch, g) for g in sorted(groups.values(), key=len, reverse=True)]):
            done.update((r.name, r) for r in results)
    return Report([done[n] for n in names])


def _job_threads(threads: int) -> None:
    """In a job process, before Taichi starts: its share of the CPU threads (ti.init reads it)."""
    import os

    os.environ.setdefault("TI_CPU_MAX_NUM_THREADS", str(threads))


def _run_family(job: tuple) -> list[CaseResult]:
    arch, names = job
    return [CASES[n](arch) for n in names]

