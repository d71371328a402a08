"""Time per step of a shipped scene's time loop: the reference scenes' figure of issue 13.

Not a test. Builds CONFIG (at its own fidelity unless --set says otherwise), steps ``--warm``
steps (compilation, the first contact builds), then times ``--steps`` steps and counts the
contact builds among them. Energy is not summed in the timed steps. To compare two versions of
the code, run this script from each checkout in the same hour, with the machine otherwise
idle. Writes benchmarks/results/scene_step_<config>_<device>.json.

    python benchmarks/bench_scene_step.py configs/rabb_2ply.yaml [--set KEY=VALUE ...]
                                          [--warm 30] [--steps 40] [--threads 2]
"""

import argparse
import json
import platform
import time
from pathlib import Path


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("config")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--warm", type=int, default=30)
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--global-rebuild", action="store_true",
                    help="the contact rule before 0.2.0.dev2: every candidate list rebuilt once any node moved "
                         "half the margin (default: per-node validity)")
    ap.add_argument("--no-write", action="store_true", help="print only; leave the JSON as it is")
    args = ap.parse_args()

    from taichifab.build import build, finalize
    from taichifab.config import load_config
    from taichifab.integrator import Integrator

    loaded = load_config(args.config, args.set + ["projectile.standoff_mm=0"])
    sim = finalize(build(loaded.scene), "cpu", threads=args.threads)
    surface = sim.surface
    if args.global_rebuild and surface is not None:
        from taichifab.contact.surface import SurfaceContact

        surface = SurfaceContact(sim.model, surface.identity, surface.capacity, surface.penalty_scale,
                                 surface.friction, surface.margin, per_node_validity=False)
    integ = Integrator(sim.model, sim.state, surface)
    for _ in range(args.warm):
        integ.step(want_energy=False)
    integ.sync()
    builds0 = surface.builds if surface is not None else 0
    lists0 = surface.lists_built if surface is not None else 0
    t0 = time.perf_counter()
    for _ in range(args.steps):
        integ.step(want_energy=False)
    integ.sync()
    wall = time.perf_counter() - t0
    builds = (surface.builds if surface is not None else 0) - builds0
    lists = (surface.lists_built if surface is not None else 0) - lists0
    row = dict(config=Path(args.config).name, overrides=args.set, threads=args.threads, warm=args.warm,
               steps=args.steps, elements=sim.model.quad_count, nodes=sim.model.node_count,
               ms_per_step=1e3 * wall / args.steps, contact_builds=builds,
               rebuild_rule="global" if args.global_rebuild else "per_node", lists_gathered=lists,
               element_updates_per_s=sim.model.quad_count * args.steps / wall)
    print(f"{row['config']}: {row['ms_per_step']:.1f} ms a step on {args.threads} threads, {builds} contact builds in "
          f"{args.steps} steps ({lists / max(sim.model.node_count, 1):.1f} node lists per node), {row['element_updates_per_s'] / 1e6:.2f} M element-updates/s")
    if args.no_write:
        return
    out = Path(__file__).resolve().parent / "results" / f"scene_step_{Path(args.config).stem}_cpu-{platform.machine()}.json"
    out.write_text(json.dumps(row, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
