"""``taichifab bench``: a scene's accuracy/cost ladder, run and reported.

Exit status: 0 the ladder ran; 1 a run failed (the message names it); 2 a bad option or scene.
"""

from __future__ import annotations

import sys
from pathlib import Path


def bench_command(args) -> int:
    """Run ``taichifab bench`` for parsed ``args`` (cli.py's parser)."""
    from ..config import load_config
    from ..errors import ConfigError
    from ..io import prepare_out_dir
    from ..studies.factory import make_executor
    from ..studies.store import RunStore
    from .ladder import run_ladder
    from .report import write_report
    from .spec import ladder_from_options

    loaded = load_config(args.config, list(args.overrides))
    ladder = ladder_from_options(loaded.scene, args.rungs, args.reference)
    for rung in ladder.rungs:  # every rung's scene must be valid before any runs
        try:
            load_config(args.config, list(args.overrides) + list(rung.overrides))
        except ConfigError as err:
            raise ConfigError([(f"--rung {rung.name}: {p}", m) for p, m in err.problems]) from None
    bench = loaded.scene.bench
    velocity = (float(args.velocity) if args.velocity is not None
                else bench.velocity_m_s if bench is not None and bench.velocity_m_s is not None
                else loaded.scene.projectile.velocity_m_s)
    if not velocity > 0:
        raise ConfigError([("--velocity", f"must be positive, m/s; got {velocity:g}")])
    out = prepare_out_dir(args.out or Path("out") / f"bench_{loaded.scene.name}")
    executor = make_executor(RunStore(out), args.workers, dask=args.dask, threads_per_worker=args.threads)

    def progress(r):
        if not args.quiet:
            print(f"  {r.rung}: {r.outcome}, residual {r.residual_velocity_m_s:.1f} m/s, {r.wall_time_s:.0f} s",
                  flush=True)

    try:
        results = run_ladder(args.config, list(args.overrides), velocity, ladder, executor, arch=args.arch,
                             on_result=progress)
    except RuntimeError as err:
        print(f"taichifab bench: {err}; the finished rungs are kept in {out / 'runs'}", file=sys.stderr)
        return 1
    meta = dict(scene=loaded.scene.name, config=str(args.config) if args.config else None,
                overrides=list(args.overrides), velocity_m_s=velocity, reference=ladder.reference)
    written = write_report(out, results, meta)
    print((out / "bench.md").read_text())
    print(f"  wrote {', '.join(p.name for p in written)} in {out}")
    return 0
