"""``taichifab study STUDY.yaml``: the study file read and expanded (every cell validated before
any run), one executor and one run store under ``OUT/runs/``, the study run, a summary printed.

Exit status: 0 every cell done; 1 a cell's search found no bracket (the other cells are done and
reported) or a run failed (the message names the velocity; the finished cells are reported);
2 a bad study file, ``--set`` item or option (the message names the key or option).
"""

from __future__ import annotations

import sys
from contextlib import nullcontext
from pathlib import Path


def study_command(args) -> int:
    """Run ``taichifab study`` for parsed ``args`` (cli.py's parser)."""
    from ..io import prepare_out_dir
    from .factory import make_executor
    from .spec import expand, load_study
    from .store import RunStore
    from .study import run_study
    from .study_progress import QuietProgress, StudyProgress

    spec = load_study(args.study)
    cells = expand(spec, list(args.overrides))  # a bad cell or --set fails here, named, before any run
    out = prepare_out_dir(Path(args.out) if args.out is not None else Path("out") / f"study_{spec.name}")
    executor = make_executor(RunStore(out), args.workers, dask=args.dask, threads_per_worker=args.threads)
    progress = QuietProgress() if args.quiet else StudyProgress()
    with (executor if hasattr(executor, "close") else nullcontext()):
        try:
            result = run_study(spec, cells, executor, out, arch=args.arch, progress=progress)
        except RuntimeError as exc:  # a run failed: the executor's message names the velocity
            print(f"taichifab study: {exc}; the finished cells are in {out / 'report.md'}", file=sys.stderr)
            return 1
    print(summary_text(spec, result, out))
    for label, why in result.failures:
        print(f"taichifab study: cell {label!r}: {why}", file=sys.stderr)
    return 1 if result.failures else 0


def summary_text(spec, result, out: Path) -> str:
    """The lines printed at the end: a line per cell, the runs, the files."""
    longer = result.executed - (result.runs - result.from_store)
    extra = f", {longer} of them longer runs of undecided ones" if longer > 0 else ""
    lines = [f"{spec.name}: {len(result.cells)} cells, {result.runs} runs ({result.executed} run now{extra}, "
             f"{result.from_store} read from the store), {result.wall_time_s:.0f} s"]
    for c in result.cells:
        lim = c.limits()
        if c.compute == "velocities":
            lines.append(f"  {c.label}: " + ", ".join(f"{float(r['impact_velocity_m_s']):g} -> "
                                                      f"{float(r['residual_velocity_m_s']):.1f} m/s" for r in c.runs))
        elif lim.get("v0_m_s") is not None or lim.get("v100_m_s") is not None:
            ci = lim.get("v_bl_ci_m_s")
            lines.append(f"  {c.label}: V0 {_m_s(lim.get('v0_m_s'))}, V100 {_m_s(lim.get('v100_m_s'))}, "
                         f"V_bl {_m_s(lim.get('v_bl_m_s'))}" + (f" [{ci[0]:.1f}, {ci[1]:.1f}]" if ci else "")
                         + f" m/s; {lim['runs']} runs")
        else:
            lines.append(f"  {c.label}: no limit ({len(c.runs)} runs)")
        lines += [f"    note: {note}" for note in lim.get("notes") or []]
    lines.append(f"  wrote {out / 'report.md'}, study.csv, limits.csv and the plots; runs in {out / 'runs'}")
    return "\n".join(lines)


def _m_s(value) -> str:
    return "-" if value is None else f"{float(value):.1f}"
