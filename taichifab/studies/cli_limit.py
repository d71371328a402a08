"""``taichifab limit``: the options read and checked, the search run, the result printed.

Exit status: 0 a limit found; 1 no bracket, or a run failed (the message names the velocity);
2 a bad option or scene (the message names it).
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import TaichifabError


class OptionError(TaichifabError):
    """A ``taichifab limit`` option is invalid; the message names it."""

    exit_status = 2


def parse_residual_points(text: str) -> int | list[float]:
    """--residual-points: a count, 'none' (0), or comma-separated velocities in m/s."""
    t = str(text).strip().lower()
    if t in ("none", "0", ""):
        return 0
    try:
        if "," not in t and "." not in t:
            n = int(t)
            if n < 0:
                raise ValueError
            return n
        speeds = [float(x) for x in t.split(",") if x.strip()]
    except ValueError:
        raise OptionError(f"--residual-points: expected a count, 'none' or velocities like 300,350; "
                          f"got {text!r}") from None
    if not speeds or min(speeds) <= 0:
        raise OptionError(f"--residual-points: velocities must be positive, m/s; got {text!r}")
    return speeds


def parse_bracket(text: str | None, loaded=None) -> list[float] | None:
    """--bracket: comma-separated positive velocities, m/s, or 'scene': the lowest and highest of
    the scene's projectile.velocities_m_s (``loaded``, the validated scene)."""
    if text is None:
        return None
    if text.strip() == "scene":
        listed = loaded.scene.projectile.velocities_m_s if loaded is not None else None
        if not listed or len(listed) < 2:
            raise OptionError("--bracket scene: the scene has no projectile.velocities_m_s list of two or more "
                              "velocities; give velocities (e.g. --bracket 80,150) or leave --bracket out "
                              "(a first guess from Cunniff's scaling)")
        return [float(min(listed)), float(max(listed))]
    try:
        speeds = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise OptionError(f"--bracket: expected velocities like 80,150 (m/s); got {text!r}") from None
    if not speeds or min(speeds) <= 0:
        raise OptionError(f"--bracket: velocities must be positive, m/s; got {text!r}")
    return speeds


def limit_command(args) -> int:
    """Run ``taichifab limit`` for parsed ``args`` (cli.py's parser)."""
    from ..io import prepare_out_dir
    from ..config import load_config
    from .ballistic_limit import ballistic_limit
    from .factory import make_executor
    from .limit import SearchError
    from .store import RunStore

    if not args.tol_m_s > 0:
        raise OptionError(f"--tol-m-s must be positive, m/s; got {args.tol_m_s:g}")
    residual = parse_residual_points(args.residual_points)
    loaded = load_config(args.config, list(args.overrides))  # a bad scene or --set fails here, named
    bracket = parse_bracket(args.bracket, loaded)
    out = prepare_out_dir(args.out or Path("out") / f"limit_{loaded.scene.name}")
    executor = make_executor(RunStore(out), args.workers, dask=args.dask, threads_per_worker=args.threads)
    try:
        report = ballistic_limit(args.config, list(args.overrides), executor, tol_m_s=args.tol_m_s,
                                 residual_points=residual, bracket=bracket, progress=not args.quiet,
                                 arch=args.arch, fit_a=args.fit_a, out=out)
    except SearchError as exc:
        print(f"taichifab limit: {exc}", file=sys.stderr)
        return 1
    except RuntimeError as exc:  # a run failed: the executor's message names the velocity
        print(f"taichifab limit: {exc}", file=sys.stderr)
        return 1
    print(summary_text(report, out))
    return 0


def _ci(interval, digits: int) -> str:
    return f"[{interval[0]:.{digits}f}, {interval[1]:.{digits}f}]"


def summary_text(report, out: Path) -> str:
    """The lines printed at the end."""
    from .limit_output import runs_time_loop_s

    s, fit = report.search, report.fit
    lines = [f"{report.scene}: V0 {s.v0_m_s:.1f} m/s (highest stopped), V100 {s.v100_m_s:.1f} m/s (lowest "
             f"perforating), V100 - V0 = {s.width_m_s:.1f} m/s (tol {s.tol_m_s:g}); {s.runs} runs in "
             f"{len(s.rounds)} rounds, {report.wall_time_s:.0f} s "
             f"(the runs' time loops: {runs_time_loop_s(report):.0f} s)"]
    if fit is not None:
        lines.append(f"  Recht-Ipson: V_bl {fit.v_bl_m_s:.1f} m/s {_ci(fit.v_bl_ci_m_s, 1)}, p {fit.p:.2f} "
                     f"{_ci(fit.p_ci, 2)}, a {fit.a:.2f}" + (f" {_ci(fit.a_ci, 2)}" if fit.a_free else " (fixed)")
                     + f" ({fit.confidence * 100:.0f}% bootstrap, {fit.n_points} points, rms {fit.rms_m_s:.1f} m/s)")
    near = report.nearest
    energy = ", ".join(f"{e:.3g}" for e in report.ply_energy_J)
    lines.append(f"  at {float(near['impact_velocity_m_s']):g} m/s (run nearest V_bl, {near['outcome']}): ply energy "
                 f"[{energy}] J" + (f", broken yarns per ply {report.broken_yarns_per_ply}"
                                     if report.broken_yarns_per_ply is not None else ""))
    for note in report.notes:
        lines.append(f"  note: {note}")
    lines.append(f"  wrote {out / 'limit.json'}, limit.csv, limit.png; runs in {out / 'runs'}")
    return "\n".join(lines)
