"""Command line: ``taichifab run | limit | study | bench | validate | verify | export`` (also ``python -m taichifab``).

Exit status: 0 success; 1 a scene check failed (``run --check``); 2 invalid scene or arguments
(message names the key path); 3 the simulation had to stop (instability, NaN; the message names
the knob to change).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from .errors import ConfigError, TaichifabError
from .runloop.checkpoint import CHECKPOINT_NAME, END_STATE_NAME


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="taichifab", description="Ballistic impact on woven fabric armour.")
    sub = p.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run one scene (no CONFIG: the embedded default scene)")
    run.add_argument("config", nargs="?", help="scene YAML file")
    run.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                     help="override a config key, e.g. --set projectile.velocity_m_s=300")
    run.add_argument("--out", type=Path, default=None, help="output folder (default: out/<scene name>)")
    run.add_argument("--arch", choices=["cpu", "cuda"], default=None, help="override solver.arch")
    run.add_argument("--no-images", action="store_true", help="skip the PNG images")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--json", action="store_true", help="print the summary as JSON instead of one line")
    run.add_argument("--check", action="store_true", help="evaluate the scene's checks: block (exit 1 on a failure)")
    run.add_argument("--threads", type=_positive_int, default=None, metavar="N",
                     help="CPU threads of the run (default: all cores; ignored on cuda)")
    run.add_argument("--checkpoint-min", type=_positive_float, default=None, metavar="M",
                     help="write OUT/checkpoint.h5 every M minutes of wall time and go on from it when it "
                          "holds this run's state (a run killed and started again resumes; a single run only)")
    run.add_argument("--keep-end-state", action="store_true",
                     help=f"when the run reaches its end time undecided (in_contact_at_end), keep its state in "
                          f"OUT/{END_STATE_NAME}, for the same run with a longer end time to go on from")
    run.add_argument("--continue-from", type=Path, default=None, metavar="FILE",
                     help=f"go on from FILE (another run's {END_STATE_NAME} of the same scene with a shorter "
                          "end time) instead of from t = 0; a file of another scene is not used (the notes say so)")

    lim = sub.add_parser("limit", help="find a scene's ballistic limit (V0, V100, Recht-Ipson V_bl)")
    lim.add_argument("config", nargs="?", help="scene YAML file (none: the embedded default scene)")
    lim.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                     help="override a config key of every run, e.g. --set fidelity=quick")
    lim.add_argument("--tol-m-s", type=float, default=2.0, metavar="TOL",
                     help="stop when V100 - V0 <= TOL, m/s (default 2)")
    lim.add_argument("--out", type=Path, default=None, help="output folder and run store (default: out/limit_<scene>)")
    lim.add_argument("--workers", type=_positive_int, default=None, metavar="N",
                     help="runs at once, = velocities per round (default: cores // 2, at least 1)")
    lim.add_argument("--threads", type=_positive_int, default=None, metavar="N",
                     help="CPU threads of each run (default: cores // workers, at least 1)")
    lim.add_argument("--dask", default=None, metavar="ADDRESS|local",
                     help="run on a Dask cluster (scheduler address, or 'local' for a LocalCluster)")
    lim.add_argument("--residual-points", default="3", metavar="N|none|V1,V2",
                     help="residual-velocity points above V100 for the Recht-Ipson fit: a count (default 3: "
                          "1.1, 1.28, 1.5 x V100), 'none', or velocities in m/s")
    lim.add_argument("--bracket", default=None, metavar="V1,V2,...",
                     help="velocities of the first round, m/s, or 'scene': the lowest and highest of the "
                          "scene's projectile.velocities_m_s (default: a Cunniff-scaling guess)")
    lim.add_argument("--fit-a", action="store_true", help="fit a in v_r = a (v_i^p - v_bl^p)^(1/p) (default a = 1)")
    lim.add_argument("--arch", choices=["cpu", "cuda"], default=None, help="override solver.arch of the runs")
    lim.add_argument("--quiet", action="store_true", help="no progress lines")

    st = sub.add_parser("study", help="run a study file: ballistic limits or velocity lists over cells of scenes")
    st.add_argument("study", help="study YAML file (shipped ones in studies/)")
    st.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="override a key of every cell's base scene, e.g. --set fidelity=quick")
    st.add_argument("--out", type=Path, default=None, help="output folder and run store (default: out/study_<name>)")
    st.add_argument("--workers", type=_positive_int, default=None, metavar="N",
                    help="runs at once, = velocities per search round (default: cores // 2, at least 1; "
                         "with --dask local: its worker processes, default 2)")
    st.add_argument("--threads", type=_positive_int, default=None, metavar="N",
                    help="CPU threads of each run (default: cores // workers, at least 1)")
    st.add_argument("--dask", default=None, metavar="ADDRESS|local",
                    help="run on a Dask cluster (scheduler address, or 'local' for a LocalCluster)")
    st.add_argument("--arch", choices=["cpu", "cuda"], default=None, help="override solver.arch of the runs")
    st.add_argument("--quiet", action="store_true", help="no progress display")

    bn = sub.add_parser("bench", help="a scene's accuracy/cost ladder: error against the finest rung vs wall time")
    bn.add_argument("config", nargs="?", help="scene YAML file (none: the embedded default scene)")
    bn.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="override a scene key for every rung")
    bn.add_argument("--rung", dest="rungs", action="append", default=None, metavar="NAME:KEY=VALUE,...",
                    help="a rung (repeat; cheapest first); default: the model's ladder (docs/bench.md)")
    bn.add_argument("--reference", default=None, metavar="NAME", help="the finest rung (default: the last)")
    bn.add_argument("--velocity", type=float, default=None, metavar="V",
                    help="impact velocity, m/s (default: the scene's projectile.velocity_m_s)")
    bn.add_argument("--out", type=Path, default=None, help="output folder and run store (default: out/bench_<scene>)")
    bn.add_argument("--workers", type=_positive_int, default=None, metavar="N", help="runs at once")
    bn.add_argument("--threads", type=_positive_int, default=None, metavar="N", help="CPU threads of each run")
    bn.add_argument("--dask", default=None, metavar="ADDRESS|local", help="run the rungs on a Dask cluster")
    bn.add_argument("--arch", choices=["cpu", "cuda"], default=None, help="override solver.arch of the runs")
    bn.add_argument("--quiet", action="store_true", help="no progress lines")

    val = sub.add_parser("validate", help="check a scene without running it")
    val.add_argument("config", help="scene YAML file")
    val.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")

    ex = sub.add_parser("export", help="write a scene's model as an LS-DYNA keyword deck (mm, ms, kg, kN, GPa)")
    ex.add_argument("config", nargs="?", help="scene YAML file (no CONFIG: the embedded default scene)")
    ex.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    ex.add_argument("--format", choices=["k"], default="k", help="k: LS-DYNA keyword deck (OpenRadioss reads it too)")
    ex.add_argument("-o", "--output", type=Path, default=None, help="the deck file (default: out/<scene name>.k)")

    ver = sub.add_parser("verify", help="run the closed-form verification cases")
    ver.add_argument("--arch", choices=["cpu", "cuda"], default="cpu")
    ver.add_argument("--json", dest="json_file", type=Path, default=None, help="write the results as JSON")
    ver.add_argument("--case", action="append", default=None, help="run only these cases")
    ver.add_argument("--jobs", type=_positive_int, default=None, metavar="N",
                     help="processes at once, each with its share of the cores (default: one per core)")
    ver.add_argument("--hard", action="store_true",
                     help="run the hard-case suite (hypervelocity, obliquity, 20 plies, ...; "
                          "taichifab/verification/hard.py) instead of the closed-form cases")
    ver.add_argument("--size", choices=["small", "full"], default="small",
                     help="with --hard: each case on its scene's quick mesh (small, default) or at standard fidelity")
    ver.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                     help="with --hard: a scene override added to every case after its own (e.g. "
                          "contact.edge_contact=true, to see what an option does to the suite)")
    return p




def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected at least 1, got {value}")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0 or value != value or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse already printed its message; keep status 2 for bad usage
        return int(exc.code or 0)
    try:
        if args.command == "run":
            return _run(args)
        if args.command == "limit":
            from .studies.cli_limit import limit_command

            return limit_command(args)
        if args.command == "study":
            from .studies.cli_study import study_command

            return study_command(args)
        if args.command == "bench":
            from .ladder.cli_bench import bench_command

            return bench_command(args)
        if args.command == "validate":
            return _validate(args)
        if args.command == "verify":
            return _verify(args)
        if args.command == "export":
            return _export(args)
    except TaichifabError as exc:
        print(f"taichifab: {exc}", file=sys.stderr)
        return exc.exit_status
    except KeyboardInterrupt:
        print("taichifab: interrupted", file=sys.stderr)
        return 130
    return 2


def _run(args) -> int:
    from . import io, render, simulator
    from .build import build
    from .config import load_config

    loaded = load_config(args.config, args.overrides)
    out = io.prepare_out_dir(args.out or Path("out") / loaded.scene.name)
    if loaded.scene.projectile.velocities_m_s:
        for flag, given in (("--checkpoint-min", args.checkpoint_min), ("--keep-end-state", args.keep_end_state),
                            ("--continue-from", args.continue_from)):
            if given:
                raise ConfigError([(flag, "applies to a single run; this scene has projectile.velocities_m_s "
                                          "(set it to null and give projectile.velocity_m_s)")])
        return _run_list(args, loaded, out)
    setup = build(loaded.scene)  # scene-level checks before Taichi starts
    want_images = loaded.scene.output.images and not args.no_images
    frames, on_frame, closing = [], None, []
    output = loaded.scene.output
    if output.frames:
        series = io.MeshSeries(out, setup.mesh)
        xdmf = io.XdmfSeries(out, setup.mesh) if output.xdmf else None
        d3plot = None
        if output.d3plot:
            from .interop.d3plot import D3plotSeries

            d3plot = D3plotSeries(out, loaded, setup)
        closing = [s for s in (xdmf, d3plot) if s is not None]

        def record_frame(frame):
            series.add(frame.time_s, frame.displacement, frame.quad_alive)
            if xdmf is not None:
                xdmf.add(frame.time_s, frame.displacement, frame.quad_alive)
            if d3plot is not None:
                d3plot.add(frame)
            if want_images:
                frames.append((frame.time_s, frame.displacement, frame.quad_alive))

        on_frame = record_frame

    view = None
    if want_images:
        from .render3d import RunView

        view = RunView(out, tuple(output.image_size), animate=bool(output.frames))
    checkpoint = out / CHECKPOINT_NAME if args.checkpoint_min else None
    end_state = out / END_STATE_NAME
    end_state.unlink(missing_ok=True)  # a stale one must not pass for this run's
    result = simulator.run(loaded, arch=args.arch, progress=not args.quiet, threads=args.threads, setup=setup,
                           on_frame=on_frame, view=view, checkpoint=checkpoint,
                           checkpoint_every_s=args.checkpoint_min * 60.0 if args.checkpoint_min else None,
                           end_state=end_state if args.keep_end_state else None,
                           continue_from=args.continue_from)
    if result.summary.get("outcome") != "in_contact_at_end":  # decided: nothing to go on from
        end_state.unlink(missing_ok=True)
    images = []
    if view is not None:  # from the run's fields, before anything else starts Taichi again
        images = view.finish(result)
        result.notes.extend(view.notes)
    path = io.write_result(out, result)
    io.write_vtu(out, result)
    written = [p for p in (s.close() for s in closing) if p is not None]
    if want_images:
        images = render.write_images(out, result) + images
        if frames:
            images.append(render.animation(result, frames, out / "animation.gif"))
    if checkpoint is not None:  # the result is complete: the checkpoint has done its work
        checkpoint.unlink(missing_ok=True)
    if args.json:
        print(json.dumps(dict(result.summary, result=str(path), images=[str(i) for i in images],
                              series=[str(p) for p in written], notes=result.notes)))
    else:
        print(simulator.summary_line(result))
        for note in result.notes:
            print(f"  note: {note}")
        print(f"  wrote {path}" + (f" and {len(images)} images" if images else "")
              + "".join(f", {p}" for p in written))
    if args.check:
        return _report_checks(loaded.scene.checks, [result.summary])
    return 0


def _run_list(args, loaded, out: Path) -> int:
    from .velocity_list import run_velocity_list

    build_check(loaded)
    rows = run_velocity_list(loaded, args.config, list(args.overrides), out, args.quiet, args.arch, args.no_images)
    print(f"{loaded.scene.name}: {len(rows)} velocities, table in {out / 'velocities.csv'}")
    for s in rows:
        print(f"  {float(s['impact_velocity_m_s']):7.1f} m/s -> {float(s['residual_velocity_m_s']):7.1f} m/s  {s['outcome']}")
    if args.check:
        return _report_checks(loaded.scene.checks, rows)
    return 0


def build_check(loaded) -> None:
    """Scene-level checks (mesh, projectile) before any run of a list starts."""
    from .build import build

    build(loaded.scene)


def _report_checks(checks, summaries) -> int:
    from .velocity_list import evaluate_checks

    if not checks:
        print("  no checks: in this scene")
        return 0
    failed = 0
    for s in summaries:
        for name, passed, detail in evaluate_checks(checks, s):
            failed += not passed
            print(f"  check {'PASS' if passed else 'FAIL'}  {name}: {detail}")
    return 1 if failed else 0


def _validate(args) -> int:
    from .build import build
    from .config import load_config

    from .config.usage import unread_notes

    loaded = load_config(args.config, args.overrides)
    setup = build(loaded.scene)
    print(f"{args.config}: valid scene '{loaded.scene.name}' (config hash {loaded.config_hash}); "
          f"{setup.mesh.quad_count} elements, {setup.mesh.node_count} nodes, {setup.mesh.ply_count} plies "
          f"of {loaded.scene.target.fabric.name}"
          + (f" (per ply: {setup.layout['meso_elements_per_ply']} meso + {setup.layout['macro_elements_per_ply']} "
             f"macro elements, {2 * setup.layout['primary_yarns_per_side'] + 1} primary yarns each way)"
             if setup.layout else ""))
    for note in unread_notes(loaded.scene):
        print(f"  note: {note}")
    return 0


def _export(args) -> int:
    from .build import build
    from .config import load_config
    from .interop.deck import deck_summary, write_deck

    loaded = load_config(args.config, args.overrides)
    built = build(loaded.scene)
    path = args.output or Path("out") / f"{loaded.scene.name}.k"
    path.parent.mkdir(parents=True, exist_ok=True)
    write_deck(loaded, path, built)
    s = deck_summary(loaded, built)
    masses = ", ".join(f"{name} {1e3 * m:.4g} g" for name, m in s["part_mass_kg"].items())
    print(f"{path}: LS-DYNA keyword deck of '{loaded.scene.name}' (mm, ms, kg, kN, GPa): {s['nodes']} nodes, "
          f"{s['shells']} shells, {s['solids']} solids, {s['clamped_nodes']} clamped nodes; parts: {masses}")
    return 0


def _verify(args) -> int:
    from .verification import run_cases

    if args.hard:
        return _verify_hard(args)
    if args.overrides:
        raise ConfigError([("--set", "only with --hard (the closed-form cases build their own models)")])
    report = run_cases(arch=args.arch, only=args.case, jobs=args.jobs or os.cpu_count() or 1)
    print(report.table())
    if args.json_file is not None:
        args.json_file.write_text(json.dumps(report.as_json(), indent=2))
    return 0 if report.all_passed else 1


def _verify_hard(args) -> int:
    from .verification.hard import run_hard, table

    def progress(r):
        print(f"  {r.name}: {'passed' if r.passed else 'FAILED: ' + '; '.join(r.failures)} ({r.wall_s:.0f} s)",
              flush=True)

    results = run_hard(args.case, size=args.size, arch=args.arch, jobs=args.jobs or 1, progress=progress,
                       extra=tuple(args.overrides))
    print(table(results))
    if args.json_file is not None:
        args.json_file.write_text(json.dumps({"size": args.size, "overrides": list(args.overrides),
                                              "cases": [r.as_json() for r in results]}, indent=2))
    return 0 if all(r.passed for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
