"""Command line: ``taichifab run | validate | verify`` (also ``python -m taichifab``).

Exit status: 0 success; 2 invalid scene or arguments (message names the key path); 3 the
simulation had to stop (instability, NaN; the message names the knob to change).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .errors import TaichifabError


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

    val = sub.add_parser("validate", help="check a scene without running it")
    val.add_argument("config", help="scene YAML file")
    val.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")

    ver = sub.add_parser("verify", help="run the closed-form verification cases")
    ver.add_argument("--arch", choices=["cpu", "cuda"], default="cpu")
    ver.add_argument("--json", dest="json_file", type=Path, default=None, help="write the results as JSON")
    ver.add_argument("--case", action="append", default=None, help="run only these cases")
    return p




def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse already printed its message; keep status 2 for bad usage
        return int(exc.code or 0)
    try:
        if args.command == "run":
            return _run(args)
        if args.command == "validate":
            return _validate(args)
        if args.command == "verify":
            return _verify(args)
    except TaichifabError as exc:
        print(f"taichifab: {exc}", file=sys.stderr)
        return exc.exit_status
    except KeyboardInterrupt:
        print("taichifab: interrupted", file=sys.stderr)
        return 130
    return 2


def _run(args) -> int:
    from . import io, render, simulator
    from .config import load_config

    loaded = load_config(args.config, args.overrides)
    setup = simulator.plan(loaded.scene)  # scene-level checks before Taichi starts
    out = args.out or Path("out") / loaded.scene.name
    want_images = loaded.scene.output.images and not args.no_images
    frames, on_frame = [], None
    if loaded.scene.output.frames:
        series = io.MeshSeries(out, setup.mesh)

        def record_frame(t, disp, alive):
            series.add(t, disp, alive)
            if want_images:
                frames.append((t, disp, alive))

        on_frame = record_frame

    result = simulator.run(loaded, arch=args.arch, progress=not args.quiet, setup=setup, on_frame=on_frame)
    path = io.write_result(out, result)
    io.write_vtu(out, result)
    images = []
    if want_images:
        images = render.write_images(out, result)
        if frames:
            images.append(render.animation(result, frames, out / "animation.gif"))
    if args.json:
        print(json.dumps(dict(result.summary, result=str(path), images=[str(i) for i in images],
                              notes=result.notes)))
    else:
        print(simulator.summary_line(result))
        for note in result.notes:
            print(f"  note: {note}")
        print(f"  wrote {path}" + (f" and {len(images)} images" if images else ""))
    return 0


def _validate(args) -> int:
    from . import simulator
    from .config import load_config

    loaded = load_config(args.config, args.overrides)
    setup = simulator.plan(loaded.scene)
    print(f"{args.config}: valid scene '{loaded.scene.name}' (config hash {loaded.config_hash}); "
          f"{setup.mesh.quad_count} elements, {setup.mesh.node_count} nodes, {setup.mesh.ply_count} plies")
    return 0


def _verify(args) -> int:
    from .verification import run_cases

    report = run_cases(arch=args.arch, only=args.case)
    print(report.table())
    if args.json_file is not None:
        args.json_file.write_text(json.dumps(report.as_json(), indent=2))
    return 0 if report.all_passed else 1


if __name__ == "__main__":
    sys.exit(main())
