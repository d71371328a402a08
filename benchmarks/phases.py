"""Shared timing helper of the benchmark scripts."""

import time


def time_phases(phases: dict, steps: int, sync) -> dict:
    """Seconds spent in each phase over ``steps`` steps, with a device sync around every phase."""
    totals = dict.fromkeys(phases, 0.0)
    for _ in range(steps):
        for name, fn in phases.items():
            t0 = time.perf_counter()
            fn()
            sync()
            totals[name] += time.perf_counter() - t0
    return totals
