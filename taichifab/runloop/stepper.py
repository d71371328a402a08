"""The time loop: steps in batches between output samples, and the guards that stop an unstable run.

The stepper knows neither what is recorded at an output sample nor what decides the outcome:
it calls ``at_output(t)`` once a sample is due (right after an energy step) and stops early
when that returns True.
"""

from __future__ import annotations

import time as wallclock
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import SimulationError

OUTPUT_TIME_TOLERANCE_S = 1e-15
"""s. A sample is due once the clock is within this of the next output time (the clock is a sum
of steps, so it lands on an output time only up to rounding)."""


@dataclass
class Stepped:
    """How the time loop ended: wall_time_s (s, the loop itself), stopped_early (at_output said so)."""

    wall_time_s: float
    stopped_early: bool


class Stepper:
    """Advances the integrator to end_time_s (s), an energy step at every output sample
    (output_interval_s apart, s) and plain steps in batches in between."""

    def __init__(self, integrator, state, end_time_s: float, output_interval_s: float):
        self.integrator, self.state = integrator, state
        self.end_time_s = end_time_s
        self.output_interval_s = output_interval_s

    def run(self, at_output: Callable[[float], bool], progress: bool = True, resume: tuple[float, float] | None = None,
            checkpoint: Callable[[float, float], None] | None = None, checkpoint_every_s: float | None = None,
            at_end: Callable[[float, float], None] | None = None) -> Stepped:
        """Step until the end time or until ``at_output(t)`` (t: the sample time, s) returns True.

        ``resume`` (next output time, wall time so far; s) goes on from a restored state
        (runloop.checkpoint); ``checkpoint(next_output_s, wall_s)`` is called after an output
        sample once ``checkpoint_every_s`` of wall time passed since the last one (or the start);
        ``at_end(next_output_s, wall_s)`` once the loop reached the end time (not after an early
        stop), before anything else touches the state: where a longer run's loop would go on."""
        next_out, wall_before = resume if resume is not None else (0.0, 0.0)
        t = float(self.state.time[None]) if resume is not None else 0.0
        stopped = False
        started = wallclock.perf_counter()
        last_checkpoint = started
        with Progress(progress, self.end_time_s) as bar:
            bar.update(t, self.state.step[None])
            while t < self.end_time_s:
                if t >= next_out - OUTPUT_TIME_TOLERANCE_S:
                    self.integrator.step(want_energy=True)
                    stopped = at_output(t)
                    next_out += self.output_interval_s
                    bar.update(t, self.state.step[None])
                    if stopped:
                        break
                    now = wallclock.perf_counter()
                    if checkpoint is not None and checkpoint_every_s is not None and now - last_checkpoint >= checkpoint_every_s:
                        checkpoint(next_out, wall_before + now - started)
                        last_checkpoint = wallclock.perf_counter()
                else:
                    self._batch(next_out - t)
                t = float(self.state.time[None])
            if at_end is not None and not stopped:
                at_end(next_out, wall_before + wallclock.perf_counter() - started)
            self.integrator.sync()
        return Stepped(wall_before + wallclock.perf_counter() - started, stopped)

    def _batch(self, until_output: float) -> None:
        """Plain steps (no energies) stopping one step short of the next output, at least one;
        until_output: time left to it, s."""
        dt = float(self.state.dt[None])
        batch = int(until_output / dt) - 1 if dt > 0 else 0
        for _ in range(max(1, batch)):
            self.integrator.step(want_energy=False)


class StabilityGuard:
    """Raises SimulationError on a contact candidate list overflow, a fixed time step
    (solver.time_step_us) above the stable element step, a NaN/inf in the solution, or an energy
    balance error above energy_error_limit (fraction of the initial energy)."""

    def __init__(self, model, state, surface, energy_error_limit: float):
        self.model, self.state, self.surface = model, state, surface
        self.energy_error_limit = energy_error_limit

    def check(self, t: float, total_energy_J: float, position_m: np.ndarray, balance_error: float) -> None:
        """Check one output sample: time t s, total energy J, projectile position m, balance error fraction."""
        if self.surface is not None and int(self.surface.overflow[None]):
            raise SimulationError(
                f"contact candidate list overflow at t = {t * 1e6:.3f} us: raise contact.candidates_per_node "
                f"(now {self.surface.capacity})")
        if self.model.features.fixed_time_step:
            ratio = float(self.state.dt_ratio_max[None])
            if ratio > 1.0:
                raise SimulationError(
                    f"solver.time_step_us ({self.model.fixed_time_step * 1e6:.4g} us) is above the stable element "
                    f"step (by {ratio:.3g}x, at t = {t * 1e6:.3f} us): lower it below "
                    f"{self.model.fixed_time_step / ratio * 1e6:.4g} us, or set it to null (the computed stable step)")
        if not np.isfinite(total_energy_J) or not np.all(np.isfinite(position_m)):
            raise SimulationError(
                f"NaN/inf in the solution at t = {t * 1e6:.3f} us; lower solver.time_step_safety "
                "or solver.time_step_us")
        if abs(balance_error) > self.energy_error_limit:
            stable = float(self.state.dt[None]) / self.model.time_step_safety
            hint = ("solver.time_step_us is larger than the stable step "
                    f"({stable * 1e6:.4g} us)" if self.model.features.fixed_time_step
                    else "lower solver.time_step_safety")
            raise SimulationError(
                f"energy balance error {balance_error * 100:.1f}% of the initial energy at "
                f"t = {t * 1e6:.3f} us exceeds solver.energy_error_limit "
                f"({self.energy_error_limit * 100:.0f}%): the integration is unstable; {hint}")


class Progress:
    """A rich progress bar: simulated time, steps, ETA. One line when stdout is not a terminal."""

    def __init__(self, enabled: bool, end_time: float):
        self.enabled = enabled
        self.end_us = end_time * 1e6
        self._progress = None

    def __enter__(self):
        if self.enabled:
            from rich.progress import BarColumn, TextColumn, TimeRemainingColumn
            from rich.progress import Progress as RichProgress

            self._progress = RichProgress(
                TextColumn("simulating"), BarColumn(),
                TextColumn("{task.completed:7.2f}/{task.total:.1f} us"),
                TextColumn("{task.fields[steps]} steps"), TimeRemainingColumn(), transient=False)
            self._progress.__enter__()
            self._task = self._progress.add_task("run", total=self.end_us, steps=0)
        return self

    def update(self, t: float, steps: int):
        if self._progress is not None:
            self._progress.update(self._task, completed=min(t * 1e6, self.end_us), steps=steps)

    def __exit__(self, *exc):
        if self._progress is not None:
            self._progress.__exit__(*exc)
        return False
