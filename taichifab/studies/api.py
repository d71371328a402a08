"""The contracts of the study layer: one run, its outcome, and how runs are executed.

A *run* is one scene at one impact velocity, run in its own process (Taichi keeps process-global
state). It is named by :meth:`RunRequest.key`, which hashes the fully resolved scene (every default
filled in, the velocity included; names, fidelity tables and checks left out) together with the
taichifab version, so a stored result from another scene or another version is never reused.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from typing import Iterable, Iterator, Protocol


@dataclass(frozen=True)
class RunRequest:
    """One run: ``config`` scene YAML path (None: the embedded default scene); ``overrides`` the
    ``--set KEY=VALUE`` items applied in order (the velocity is added by :meth:`run_overrides`);
    ``velocity_m_s`` impact speed, m/s; ``arch`` 'cpu' / 'cuda' (None: the scene's);
    ``images`` write the damage PNGs of the run; ``label`` a free name for progress displays;
    ``keep_end_state`` keep the run's state when it ends undecided (``taichifab run
    --keep-end-state``), ``continue_from`` a shorter run's end state to go on from
    (``--continue-from``; used when the file is there, and removed once this run is complete).
    The last four do not change what is run: :meth:`key` leaves them out."""

    config: str | None
    overrides: tuple[str, ...]
    velocity_m_s: float
    arch: str | None = None
    images: bool = False
    label: str = ""
    keep_end_state: bool = False
    continue_from: str | None = None

    def run_overrides(self) -> list[str]:
        """The overrides of the run: the request's, then the single velocity (a scene's velocity
        list is switched off)."""
        return list(self.overrides) + [f"projectile.velocity_m_s={float(self.velocity_m_s)!r}",
                                       "projectile.velocities_m_s=null"]

    def key(self) -> str:
        """16 hex digits naming this run: SHA-256 of the resolved scene's physics hash (labels,
        fidelity tables and checks left out), the arch and the taichifab version."""
        from .. import __version__
        from ..config import load_config

        loaded = load_config(self.config, self.run_overrides())
        text = f"{loaded.physics_hash}|{self.arch or loaded.scene.solver.arch}|taichifab {__version__}"
        return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class RunOutcome:
    """What a ballistic-limit search reads from one finished run: impact and residual velocity
    (m/s, both along the initial velocity direction), perforated or stopped, and the whole run
    summary (``taichifab run --json``'s fields, result path included) for reports."""

    velocity_m_s: float
    residual_velocity_m_s: float
    perforated: bool
    summary: dict = field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def from_summary(cls, summary: dict) -> "RunOutcome":
        return cls(float(summary["impact_velocity_m_s"]), float(summary["residual_velocity_m_s"]),
                   bool(summary["perforated"]), dict(summary))


class RunFailed(RuntimeError):
    """A run that failed (its process exited with an error, or printed no summary, or its Dask task
    was lost): the message names the velocity, the exit status and the last line of stderr;
    ``request`` is the failed :class:`RunRequest`, so a caller can tell which of a batch failed."""

    def __init__(self, message: str, request: "RunRequest | None" = None):
        super().__init__(message)
        self.request = request


def same_run(a: RunRequest, b: RunRequest) -> bool:
    """Whether two requests ask for the same run (their labels and images aside)."""
    return (a.config, tuple(a.overrides), float(a.velocity_m_s), a.arch) == \
        (b.config, tuple(b.overrides), float(b.velocity_m_s), b.arch)


class Executor(Protocol):
    """Runs requests and yields each with its summary as it completes (any order).

    Implementations (local process pool, Dask) read a finished run from the run store instead of
    running it again, write each finished run to the store before yielding it, and raise
    :class:`RunFailed` (a ``RuntimeError``) naming the velocity and the exit status when a run fails. ``workers`` is how
    many runs proceed at once (a search evaluates that many velocities per round)."""

    workers: int

    def run(self, requests: Iterable[RunRequest]) -> Iterator[tuple[RunRequest, dict]]: ...
