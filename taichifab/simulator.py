"""Run a validated scene: build -> finalize -> run loop.

:func:`run` builds the scene (:func:`taichifab.build.build`, numpy only), finalizes it into the
Taichi model, state and contact (:func:`taichifab.build.finalize`) and hands them to the run loop
(package ``runloop``: stepper, recorder, outcome, results). ``plan`` and ``Setup`` are the
builder's :func:`~taichifab.build.build` and :class:`~taichifab.build.BuiltScene` under their
former names; ``RunResult`` and ``summary_line`` are re-exported from ``runloop.results``.
"""

from __future__ import annotations

from .build import BuiltScene, build, finalize
from .config.loader import LoadedScene
from .runloop.results import RunResult, summary_line  # noqa: F401  (re-exported: simulator.RunResult)

Setup = BuiltScene
"""The former name of :class:`taichifab.build.BuiltScene`."""

plan = build
"""The former name of :func:`taichifab.build.build` (scene -> BuiltScene, numpy only)."""


def run(loaded: LoadedScene, arch: str | None = None, progress: bool = True,
        threads: int | None = None, setup: BuiltScene | None = None, on_frame=None, view=None,
        checkpoint: str | None = None, checkpoint_every_s: float | None = None, end_state: str | None = None,
        continue_from: str | None = None) -> RunResult:
    """Run a validated scene; ``arch`` overrides solver.arch; ``threads`` caps the CPU threads;
    ``setup`` is :func:`build`'s result when the caller already has it; ``on_frame(frame)``
    is called with a runloop.recorder.Frame output.frames times over the run (and at the end);
    ``view``: a render3d.RunView that draws from the run's fields (its finish(result) after);
    ``checkpoint``: a file the run goes on from when it holds this run's state, and writes every
    ``checkpoint_every_s`` seconds of wall time (runloop.checkpoint); ``end_state``: a file the run
    writes its state to once it reaches its end time, ``continue_from`` such a file of the same
    scene with a shorter end time to go on from (runloop.checkpoint.END_STATE_NAME)."""
    scene = loaded.scene
    built = setup or build(scene)
    sim = finalize(built, arch or scene.solver.arch, threads=threads)
    from .runloop.runner import Runner

    return Runner(sim.model, sim.state, built, scene, sim.arch, sim.surface, on_frame, view).run(
        loaded, progress=progress, checkpoint=checkpoint, checkpoint_every_s=checkpoint_every_s, end_state=end_state,
        continue_from=continue_from)
