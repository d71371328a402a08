"""Cost per element-update over model size: the yarn-level step with contact at four sizes.

Not a test. Runs bench_meso.py's measurement (reference-fidelity 6 x 7 yarn patch, four edges
clamped, the rigid sphere pressed in; yarn-yarn and projectile contact; every phase synced and
timed, the contact build amortised over the rebuild interval of a 250 m/s impact) for each
``--sizes-mm`` square patch, each in its own process, and writes
benchmarks/results/scaling_<device>.json and media/scaling_meso.png (nanoseconds per
element-update by phase against the element count; flat lines mean O(n)).

    python benchmarks/bench_scaling.py [--sizes-mm 8 20 40 80] [--steps 30] [--precision f32] [--replot]
"""

import argparse
import json
import platform
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).parent

_CHILD = r"""
import json, sys
sys.path.insert(0, %r)
from bench_meso import bench
row = bench("cpu", sys.argv[1], float(sys.argv[2]), 6, 7, int(sys.argv[3]), True, "one_point")
print(json.dumps(row))
""" % (str(HERE),)


def measure(precision: str, size_mm: float, steps: int) -> dict:
    proc = subprocess.run([sys.executable, "-c", _CHILD, precision, str(size_mm), str(steps)],
                          capture_output=True, text=True, check=True)
    row = json.loads(proc.stdout.strip().splitlines()[-1])
    row["size_mm"] = size_mm
    return row


def plot(rows: list, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = [r["elements"] for r in rows]
    fig, ax = plt.subplots(figsize=(7.5, 4.6))
    phases = list(rows[0]["phase_seconds_per_step"])
    bottom = [0.0] * len(rows)
    for phase in phases:
        ns = [r["phase_seconds_per_step"][phase] / r["elements"] * 1e9 for r in rows]
        ax.plot(n, [b + v for b, v in zip(bottom, ns)], marker="o", label=phase)
        ax.fill_between(n, bottom, [b + v for b, v in zip(bottom, ns)], alpha=0.15)
        bottom = [b + v for b, v in zip(bottom, ns)]
    ax.set_xscale("log")
    ax.set_xlabel("yarn elements (6 x 7 per yarn, patch of 8-80 mm)")
    ax.set_ylabel("ns per element-update (stacked by phase)")
    ax.set_title("Yarn-level step with contact, f32, 2 CPU cores: cost per element against size")
    ax.set_ylim(0, max(bottom) * 1.6)
    for x, total in zip(n, bottom):
        ax.annotate(f"{total:.0f} ns\n{1e3 / total:.1f} M/s", (x, total), textcoords="offset points",
                    xytext=(0, 6), ha="center", fontsize=8)
    ax.legend(fontsize=8, ncol=2, loc="upper right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes-mm", type=float, nargs="+", default=[8.0, 20.0, 40.0, 80.0])
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--precision", default="f32")
    ap.add_argument("--replot", action="store_true", help="redraw the PNG from the JSON kept, no measurement")
    args = ap.parse_args()
    device = f"cpu-{platform.machine()}"
    if args.replot:
        plot(json.loads((HERE / "results" / f"scaling_{device}.json").read_text())["results"],
             HERE.parent / "media" / "scaling_meso.png")
        return
    rows = []
    for size in args.sizes_mm:
        row = measure(args.precision, size, args.steps)
        rows.append(row)
        print(f"{size:5.0f} mm: {row['elements']:8d} elements, {row['step_element_updates_per_s'] / 1e6:5.2f} M "
              "element-updates/s", flush=True)
    per_update = [r["step_seconds"] / r["elements"] for r in rows]
    record = dict(benchmark="meso_scaling", device=device, date=time.strftime("%Y-%m-%d"), precision=args.precision,
                  steps=args.steps, results=rows,
                  spread_of_cost_per_update=max(per_update) / min(per_update))
    (HERE / "results" / f"scaling_{device}.json").write_text(json.dumps(record, indent=2) + "\n")
    plot(rows, HERE.parent / "media" / "scaling_meso.png")
    print(f"cost per element-update, largest / smallest: {record['spread_of_cost_per_update']:.2f}")


if __name__ == "__main__":
    main()
