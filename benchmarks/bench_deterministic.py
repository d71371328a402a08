"""What the deterministic mode (solver.deterministic) costs: steps per second of one yarn-level
impact with it off and on.

Not a test. Each mode runs in its own process (Taichi keeps process-global state), alternated
``--rounds`` times so that the machine's drift falls on both; the step loop is timed after a
warm-up (compilation excluded). The scene is bench_meso.py's patch (the sphere at 400 m/s into a
clamped yarn-level patch, ``--size-mm`` square at ``--across`` x ``--per-span`` elements per yarn:
yarn-yarn and projectile contact, erosion). Writes benchmarks/results/deterministic_<device>.json.

    python benchmarks/bench_deterministic.py [--size-mm 20] [--across 6] [--per-span 7] [--steps 100]
                                             [--rounds 3] [--threads 2]
"""

import argparse
import json
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

_CHILD = r"""
import sys, time, json
from taichifab.build import build, finalize
from taichifab.config import load_config
from taichifab.integrator import Integrator
det, threads, size, steps = sys.argv[1] == "on", int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
across, per_span = int(sys.argv[5]), int(sys.argv[6])
loaded = load_config(None, ["target.model=meso", f"target.size_mm={size}", "target.clamp.kind=four_edges",
                            f"target.meso.elements_across={across}", f"target.meso.elements_per_span={per_span}", "output.images=false",
                            "projectile.velocity_m_s=400", "projectile.standoff_mm=0",
                            f"solver.deterministic={str(det).lower()}"])
sim = finalize(build(loaded.scene), "cpu", threads=threads)
integ = Integrator(sim.model, sim.state, sim.surface)
for step in range(20):  # compile every variant (energy steps too)
    integ.step(want_energy=(step % 10 == 0))
integ.sync()
t0 = time.perf_counter()
for step in range(steps):
    integ.step(want_energy=(step % 50 == 0))
integ.sync()
wall = time.perf_counter() - t0
print(json.dumps(dict(steps_per_s=steps / wall, elements=sim.model.quad_count, nodes=sim.model.node_count)))
"""


def run(mode: str, threads: int, size_mm: float, steps: int, across: int, per_span: int) -> dict:
    proc = subprocess.run([sys.executable, "-c", _CHILD, mode, str(threads), str(size_mm), str(steps), str(across),
                           str(per_span)],
                          capture_output=True, text=True, check=True)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--size-mm", type=float, default=20.0)
    ap.add_argument("--across", type=int, default=6)
    ap.add_argument("--per-span", type=int, default=7)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    rates = {"off": [], "on": []}
    info = {}
    for _ in range(args.rounds):
        for mode in ("off", "on"):
            result = run(mode, args.threads, args.size_mm, args.steps, args.across, args.per_span)
            rates[mode].append(result["steps_per_s"])
            info = result
    ratios = [on / off for off, on in zip(rates["off"], rates["on"])]
    device = f"cpu-{platform.machine()}"
    record = dict(benchmark="deterministic_mode", device=device, date=time.strftime("%Y-%m-%d"),
                  threads=args.threads, size_mm=args.size_mm, across=args.across, per_span=args.per_span,
                  steps=args.steps, elements=info["elements"],
                  nodes=info["nodes"], steps_per_s_off=rates["off"], steps_per_s_on=rates["on"],
                  median_ratio_on_over_off=statistics.median(ratios), ratios=ratios)
    out = Path(__file__).parent / "results" / f"deterministic_{device}.json"
    out.write_text(json.dumps(record, indent=2) + "\n")
    print(json.dumps(record, indent=2))


if __name__ == "__main__":
    main()
