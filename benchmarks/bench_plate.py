"""Small-model throughput: the macro plate of issue 13, whole steps through the real run loop.

Not a test. An 80 x 80 element macro plate (20 mm square, 0.25 mm elements, four edges clamped)
struck by the 5.56 mm sphere at 100 m/s. A small model: kernel launches and the host work at the
output samples dominate, so it is timed through ``simulator.run`` (stepper, recorder, outcome),
not phase by phase. Compilation is excluded by difference: each repetition runs the scene to
``--short-us`` and to ``--long-us`` in two fresh processes, and the extra steps of the longer run
over its extra loop time are the steps per second (compilation and the first samples cancel).

    python benchmarks/bench_plate.py [--repeat 3] [--threads N]

Writes benchmarks/results/plate_<device>.json with ``whole_step_element_updates_per_s`` (median).
"""

import argparse
import json
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

SCENE = ["target.size_mm=20", "target.element_size_mm=0.25", "target.clamp.kind=four_edges",
         "projectile.velocity_m_s=100", "projectile.standoff_mm=0", "output.images=false"]

_RUN = r"""
import json, sys
from taichifab import simulator
from taichifab.config import load_config
threads = int(sys.argv[2]) if sys.argv[2] != "all" else None
r = simulator.run(load_config(None, json.loads(sys.argv[1])), progress=False, threads=threads)
print(json.dumps(dict(steps=r.summary["steps"], loop_s=r.summary["wall_time_s"],
                      elements=r.summary["element_count"], outcome=r.summary["outcome"])))
"""


def one_run(end_us: float, threads: str) -> dict:
    sets = SCENE + [f"solver.end_time_us={end_us}", "solver.early_stop=false"]
    proc = subprocess.run([sys.executable, "-c", _RUN, json.dumps(sets), threads], capture_output=True, text=True,
                          check=True)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--short-us", type=float, default=10.0)
    ap.add_argument("--long-us", type=float, default=30.0)
    ap.add_argument("--threads", default="all")
    args = ap.parse_args()
    rates, rows = [], []
    one_run(args.short_us, args.threads)  # warm-up: fills Taichi's offline cache, so no repetition compiles
    for _ in range(args.repeat):
        short, long = one_run(args.short_us, args.threads), one_run(args.long_us, args.threads)
        steps = long["steps"] - short["steps"]
        seconds = long["loop_s"] - short["loop_s"]
        rate = long["elements"] * steps / seconds
        rates.append(rate)
        rows.append(dict(short=short, long=long, steps_per_s=steps / seconds, element_updates_per_s=rate))
        print(f"{long['elements']} elements: {steps} steps in {seconds:.3f} s -> {steps / seconds:.0f} steps/s, "
              f"{rate / 1e6:.2f} M element-updates/s")
    device = f"cpu-{platform.machine()}"
    out = Path(__file__).parent / "results" / f"plate_{device}.json"
    out.write_text(json.dumps(dict(benchmark="macro_plate_whole_step", device=device, date=time.strftime("%Y-%m-%d"),
                                   scene=SCENE, threads=args.threads, runs=rows,
                                   whole_step_element_updates_per_s=statistics.median(rates)), indent=2))
    print(f"median {statistics.median(rates) / 1e6:.2f} M element-updates/s; wrote {out}")


if __name__ == "__main__":
    main()
