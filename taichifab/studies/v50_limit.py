"""V50 of one scene with stochastic yarn strength: a campaign (v50_campaign.py) run through an
executor, its files (``v50.json``, ``v50.csv``, ``v50.png``) in a :class:`V50Report`.

Each shot is the scene at its velocity with ``target.meso.strength_statistics.seed`` set to the
shot's seed, so it is one run of the run store like any other: a campaign interrupted and started
again reads its finished shots back and, the placement being a function of the outcomes, asks
again for the same shots. A shot that ends still pushing the fabric is run again with its end
time doubled, as the deterministic search does (ballistic_limit.UNDECIDED_EXTENSIONS).
"""

from __future__ import annotations

import csv
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from ..errors import ConfigError
from .api import RunOutcome, RunRequest
from .ballistic_limit import UNDECIDED_EXTENSIONS, extended_request
from .v50_campaign import V50Campaign, run_campaign

SEED_KEY = "target.meso.strength_statistics.seed"
"""The scene key each shot sets to its own seed."""

BRACKET_SPREAD = 1.1
"""Without a bracket the campaign starts at the Cunniff guess / and x this factor (cunniff.py)."""


@dataclass
class V50Report:
    """One scene's V50: scene name, config, overrides, arch; the campaign; bracket_m_s the first
    round's ends; files written; wall_time_s; notes."""

    scene: str
    config: str | None
    overrides: list[str]
    arch: str | None
    campaign: V50Campaign
    bracket_m_s: tuple[float, float]
    files: list[Path] = field(default_factory=list)
    wall_time_s: float = 0.0
    notes: list[str] = field(default_factory=list)


def shot_request(config, overrides, velocity_m_s: float, seed: int, arch, images: bool = False) -> RunRequest:
    """The run of one shot: the scene with its own strength seed, at its velocity."""
    return RunRequest(config, tuple(overrides) + (f"{SEED_KEY}={int(seed)}",), float(velocity_m_s), arch=arch,
                      images=images, label=f"{velocity_m_s:g} m/s seed {seed}")


def check_statistics(loaded) -> None:
    """Refuse a scene whose yarns have no strength statistics: every shot would be the same run."""
    from ..build.materials import target_has_yarns

    tgt = loaded.scene.target
    if tgt.meso.strength_statistics == "none" or not target_has_yarns(tgt):
        raise ConfigError([("target.meso.strength_statistics",
                            "a V50 campaign needs scatter: give the yarn-level scene (target.model meso, multiscale "
                            "or a mesh with yarn parts) strength statistics, e.g. --set "
                            "'target.meso.strength_statistics={distribution: weibull, modulus: 12}'; with one "
                            "strength every shot at a velocity is the same run (the deterministic search, "
                            "compute: limit, finds its V0 and V100)")])


def v50_limit(config: str | None, overrides: Sequence[str], executor, velocities: int = 6, replicates: int = 4,
              placement: str = "adaptive", bracket: Sequence[float] | None = None, seed0: int = 1,
              arch: str | None = None, out: str | Path | None = None, progress: bool = False) -> V50Report:
    """Fire a V50 campaign on one scene and write its files into ``out`` (default: the executor's
    store folder). ``bracket`` [low, high] m/s (None: the Cunniff guess / and x BRACKET_SPREAD)."""
    from ..config import load_config
    from .cunniff import guess_limit_m_s

    start = time.perf_counter()
    loaded = load_config(config, list(overrides) + ["projectile.velocities_m_s=null"])
    check_statistics(loaded)
    notes = []
    if bracket is None:
        guess = guess_limit_m_s(loaded.scene)
        bracket = (round(guess / BRACKET_SPREAD, 2), round(guess * BRACKET_SPREAD, 2))
        notes.append(f"bracket {bracket[0]:g}-{bracket[1]:g} m/s from the Cunniff guess {guess:.0f} m/s")
    say = _printer(loaded.scene.name) if progress else None
    campaign = run_campaign(_evaluator(config, overrides, arch, executor), bracket, velocities=velocities,
                            replicates=replicates, placement=placement, seed0=seed0,
                            on_round=(lambda new, n: say(new, n)) if say else None)
    undecided = [s.velocity_m_s for s in campaign.shots if s.summary.get("outcome") == "in_contact_at_end"]
    if undecided:
        notes.append(f"{len(undecided)} shot(s) still pushing the fabric after {UNDECIDED_EXTENSIONS} doublings of "
                     f"the end time, counted as stopped: at {', '.join(f'{v:g}' for v in undecided)} m/s")
    report = V50Report(loaded.scene.name, config, list(overrides), arch, campaign, tuple(bracket),
                       notes=notes + campaign.notes)
    report.wall_time_s = time.perf_counter() - start
    folder = Path(out) if out is not None else Path(executor.store.folder)
    report.files = write_v50_files(report, folder)
    return report


def _evaluator(config, overrides, arch, executor):
    """``evaluate([(velocity, seed), ...]) -> outcomes`` in the order asked, through the executor;
    an undecided shot is run again with its end time doubled, going on from its end state
    (ballistic_limit's rule)."""
    import dataclasses

    store = getattr(executor, "store", None)

    def evaluate(shots: list[tuple[float, int]]) -> list[RunOutcome]:
        requests = [dataclasses.replace(shot_request(config, overrides, v, seed, arch),
                                        keep_end_state=UNDECIDED_EXTENSIONS > 0) for v, seed in shots]
        got = dict(executor.run(requests))
        for round_ in range(UNDECIDED_EXTENSIONS):
            todo = [r for r in requests if got[r].get("outcome") == "in_contact_at_end"]
            if not todo:
                break
            last = round_ == UNDECIDED_EXTENSIONS - 1
            longer = {r: extended_request(r, store, keep_end_state=not last) for r in todo}
            done = dict(executor.run(list(longer.values())))
            requests = [longer.get(r, r) for r in requests]
            got.update(done)
        return [RunOutcome.from_summary(got[r]) for r in requests]

    return evaluate


def _printer(name: str):
    from rich.console import Console

    console = Console(stderr=True, highlight=False, soft_wrap=True)
    start = time.perf_counter()

    def say(new, shots: int) -> None:
        fired = ", ".join(f"{s.velocity_m_s:g} ({'P' if s.perforated else 'S'})" for s in new)
        console.print(f"{name}: V50 shots {fired}; {shots} shots, {time.perf_counter() - start:.0f} s")

    return say


def report_dict(report: V50Report) -> dict:
    """The report as JSON values: the fits (probit, logit), the gap, every shot."""
    from .. import __version__

    c = report.campaign
    return dict(scene=report.scene, config=report.config, overrides=report.overrides, arch=report.arch,
                taichifab_version=__version__, placement=c.placement, bracket_m_s=list(report.bracket_m_s),
                shots=c.runs, v0_m_s=c.v0_m_s, v100_m_s=c.v100_m_s,
                probit=c.probit.as_dict() if c.probit else None, logit=c.logit.as_dict() if c.logit else None,
                fit_note=c.fit_note, rounds=c.rounds, wall_time_s=report.wall_time_s,
                runs_time_loop_s=float(sum(float(s.summary.get("wall_time_s", 0.0)) for s in c.shots)),
                shot_list=[dict(impact_velocity_m_s=s.velocity_m_s, strength_seed=s.seed, perforated=s.perforated,
                                residual_velocity_m_s=s.residual_velocity_m_s, outcome=s.summary.get("outcome"),
                                result=s.summary.get("result")) for s in c.shots],
                notes=report.notes)


SHOT_COLUMNS = ["impact_velocity_m_s", "strength_seed", "perforated", "residual_velocity_m_s", "outcome",
                "broken_yarns_per_ply", "wall_time_s", "result"]
"""v50.csv: a row per shot, in firing order."""


def write_v50_files(report: V50Report, folder: str | Path) -> list[Path]:
    """v50.json, v50.csv and (with a fit) v50.png into ``folder``, each complete when it appears."""
    from .report import write_text
    from .v50 import plot_v50

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = [write_text(folder / "v50.json", json.dumps(report_dict(report), indent=1))]
    rows = []
    for s in report.campaign.shots:
        row = dict(s.summary, impact_velocity_m_s=s.velocity_m_s, strength_seed=s.seed, perforated=s.perforated,
                   residual_velocity_m_s=s.residual_velocity_m_s)
        rows.append([";".join(map(str, v)) if isinstance(v, list) else ("" if v is None else v)
                     for v in (row.get(k) for k in SHOT_COLUMNS)])
    import io

    text = io.StringIO()
    w = csv.writer(text)
    w.writerow(SHOT_COLUMNS)
    w.writerows(rows)
    written.append(write_text(folder / "v50.csv", text.getvalue()))
    if report.campaign.probit is not None:
        written.append(Path(plot_v50(report.campaign.probit, folder / "v50.png")))
    return written
