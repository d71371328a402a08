"""One run of a built model: wires the stepper, the recorder and its outputs, the outcome tracker
and the result assembly together."""

from __future__ import annotations

import numpy as np

from . import results
from .outcome import OutcomeTracker
from .recorder import DamageWatch, Frames, PeakDeflection, Profiles, Recorder
from .stepper import StabilityGuard, Stepper


class Runner:
    """The host side of a run: at every output sample, record, guard, feed the outputs, decide.

    model, state: built from setup (a build.BuiltScene) and scene (config.schema.Scene); arch:
    the Taichi arch used (for the summary); surface: the contact.surface.SurfaceContact, if any;
    on_frame(frame): called with each recorder.Frame (see recorder.Frames); view: a
    render3d.RunView, attached to the fields and asked for a picture at each frame.
    """

    def __init__(self, model, state, setup, scene, arch: str, surface=None, on_frame=None, view=None):
        from ..integrator import Integrator

        self.model, self.state, self.setup, self.scene, self.arch = model, state, setup, scene, arch
        self.surface = surface
        sv = setup.solver  # build.settings.SolverSettings, SI units
        self.integrator = Integrator(model, state, surface)
        self.stepper = Stepper(self.integrator, state, sv.end_time, sv.output_interval)
        self.guard = StabilityGuard(model, state, surface, sv.energy_error_limit)
        v0 = setup.projectile_velocity
        self.recorder = Recorder(model, state, setup.projectile, 0.5 * setup.projectile.mass * float(np.dot(v0, v0)))
        self.peak = PeakDeflection(model, state)
        self.profiles = Profiles(model, state, [t * 1e-6 for t in scene.output.profile_times_us])
        self.view = view
        if view is not None:
            view.attach(model, state)
        self.frames = Frames(model, state, on_frame, scene.output.frames, sv.end_time,
                             always=view is not None and view.animate)
        self.tracker = OutcomeTracker()
        self.shot_direction = np.asarray(v0, dtype=float) / max(float(np.linalg.norm(v0)), 1e-300)
        self.damage = DamageWatch(model, state, _footprints(model, setup), _thresholds(scene), self.shot_direction)

    @property
    def history(self):
        return self.recorder.history

    def run(self, loaded, progress: bool = True, checkpoint: str | None = None,
            checkpoint_every_s: float | None = None, end_state: str | None = None,
            continue_from: str | None = None) -> results.RunResult:
        """Run to the end time (or the decision, with solver.early_stop); the RunResult of ``loaded``.

        ``checkpoint``: a file (runloop.checkpoint) the run goes on from when it holds this run's
        state, and writes every ``checkpoint_every_s`` of wall time (None: neither).
        ``end_state``: a file to write the run's state to once it reaches its end time
        (runloop.checkpoint.END_STATE_NAME); ``continue_from``: such a file of the same scene with
        a shorter end time, to go on from (when ``checkpoint`` holds nothing of this run's)."""
        resume, write, notes = None, None, []
        if checkpoint is not None or continue_from is not None:
            resume, write, notes = self._checkpointing(loaded, checkpoint, continue_from)
        at_end = self._end_state_writer(loaded, end_state, notes) if end_state is not None else None
        stepped = self.stepper.run(self._at_output, progress, resume=resume, checkpoint=write,
                                   checkpoint_every_s=checkpoint_every_s, at_end=at_end)
        self.frames.finish(float(self.state.time[None]))
        if self.view is not None:
            self.view.capture(float(self.state.time[None]))
        if not stepped.stopped_early:
            h = self.history
            self.tracker.finish(h.time_s[-1], *self._outcome_inputs())
        result = self._result(loaded, stepped.wall_time_s)
        result.notes.extend(notes)
        return result

    def _checkpointing(self, loaded, path: str | None, continue_from: str | None = None):
        """(resume, write, notes) for Stepper.run from the checkpoint file ``path``: resume from it
        when it holds this run's state, else from the end state ``continue_from`` when it holds
        this scene's up to an earlier end time; write ``path`` from now on. A run with
        output.frames keeps its frames in memory (the series writers), so it is neither resumed
        nor checkpointed."""
        from pathlib import Path

        from . import checkpoint as cp

        if self.scene.output.frames:
            return None, None, ["checkpoints are off: output.frames keeps the frames in memory, a restart would lose them"]
        ident = cp.identity(self, loaded.physics_hash)
        resume, notes = None, []
        if path is not None and Path(path).is_file():
            try:
                got = cp.read_checkpoint(path, self, ident)
                resume = (got["next_output_s"], got["wall_s"])
                notes.append(f"resumed from the checkpoint at {got['time_s'] * 1e6:.3f} us (step {got['step']})")
            except Exception as exc:  # another scene or code, or a damaged file: nothing was loaded
                notes.append(f"checkpoint {path} not used: {exc}")
        if resume is None and continue_from is not None:
            if Path(continue_from).is_file():
                try:
                    got = cp.read_checkpoint(continue_from, self,
                                             cp.identity(self, loaded.continuation_hash, "continuation_hash"),
                                             before_s=self.stepper.end_time_s)
                    resume = (got["next_output_s"], got["wall_s"])
                    notes.append(f"continued from the end state of the same scene at {got['time_s'] * 1e6:.3f} us "
                                 f"(step {got['step']}; {continue_from}): its wall time is counted in this run's")
                except Exception as exc:
                    notes.append(f"end state {continue_from} not used: {exc}")
            else:
                notes.append(f"end state {continue_from} not found: the run started from t = 0")
        if path is None:
            return resume, None, notes

        def write(next_output_s: float, wall_s: float) -> None:
            try:
                cp.write_checkpoint(path, self, ident, next_output_s, wall_s)
            except Exception as exc:  # a full disk must not end a run of hours: it goes on without
                note = f"a checkpoint could not be written ({type(exc).__name__}: {exc}); the run went on"
                if note not in notes:
                    notes.append(note)

        return resume, write, notes

    def _end_state_writer(self, loaded, path: str, notes: list[str]):
        """at_end for Stepper.run: the run's state into ``path`` (an end state, identified by the
        scene's continuation hash), or a note when it cannot be written (the run is complete
        without it). A run with output.frames writes none (its frames are in memory)."""
        from . import checkpoint as cp

        if self.scene.output.frames:
            notes.append("no end state: output.frames keeps the frames in memory")
            return None
        ident = cp.identity(self, loaded.continuation_hash, "continuation_hash")

        def at_end(next_output_s: float, wall_s: float) -> None:
            try:
                cp.write_checkpoint(path, self, ident, next_output_s, wall_s)
            except Exception as exc:
                notes.append(f"the end state could not be written ({type(exc).__name__}: {exc})")

        return at_end

    def _at_output(self, t: float) -> bool:
        """One output sample at time t, s; True once the outcome is decided (and early stop is on)."""
        self.recorder.sample(t)
        h = self.history
        self.guard.check(t, h.total_J[-1], h.position_m[-1], h.balance_error[-1])
        self.peak.observe(h)
        self.profiles.observe(t)
        if self.frames.observe(t) and self.view is not None:
            self.view.capture(t)
        self.damage.observe(h)
        if not self.setup.solver.early_stop:
            return False
        return self.tracker.update(t, *self._outcome_inputs()) is not None

    def _outcome_inputs(self) -> tuple[bool, float, int]:
        """What the outcome rules read from the last sample: the projectile in contact (its own
        contacts, not the fabric's self-contact), its velocity along the initial velocity
        direction (m/s; +z at normal incidence), and the attached fabric nodes in its way."""
        h = self.history
        return (h.projectile_contacts[-1] > 0, float(np.dot(h.velocity_m_s[-1], self.shot_direction)),
                h.blocking_nodes[-1])

    def _result(self, loaded, wall_time_s: float) -> results.RunResult:
        m, s = self.model, self.state
        dmg = results.damage(m, s, self.damage)
        summary = results.summarise(self.setup, self.scene, m, s, self.arch, self.history, self.tracker, dmg,
                                    wall_time_s, self.surface, self.recorder.debris)
        final = results.final_record(m, s, dmg, self.profiles.taken, self.peak.record())
        return results.RunResult(loaded, self.setup, self.history, final, results.summary_dict(summary),
                                 results.run_notes(self.tracker, self.scene, m, s),
                                 dict(self.integrator.launch_counts))


def _footprints(model, setup) -> dict:
    """damage.footprints of the projectile's shot line over the model's plies."""
    from ..damage import footprints

    return footprints(model.mesh, model.ply_count, np.asarray(setup.projectile_start, dtype=float),
                      np.asarray(setup.projectile_velocity, dtype=float), float(setup.projectile.radius))


def _thresholds(scene):
    """damage.Thresholds of the scene's output.damage."""
    from ..damage import Thresholds

    d = scene.output.damage
    return Thresholds(d.pull_out_pitch_fraction, d.slip_pitch_fraction)
