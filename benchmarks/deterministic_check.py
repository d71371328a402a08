"""Two runs of the deterministic mode on one arch must give the same bits: the check a GPU machine
runs (benchmarks/gpu_check.sh), where thread order changes from run to run far more than on a CPU.

Not a test (tests/test_deterministic.py is the CPU one: one thread against two). Steps the
yarn-level impact of that test (the sphere at 400 m/s into a clamped 8 mm patch: yarn-yarn and
projectile contact, erosion) ``--steps`` steps, twice, each in its own process, and compares every
state array bit for bit; ``--default`` does the same in the default mode, to show what the mode
removes. Exit 0 when the deterministic runs agree.

    python benchmarks/deterministic_check.py [--arch cuda] [--steps 500] [--default]
"""

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

_CHILD = r"""
import sys, numpy as np
from taichifab.build import build, finalize
from taichifab.config import load_config
from taichifab.integrator import Integrator
out, arch, steps, mode = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
loaded = load_config(None, ["target.model=meso", "target.size_mm=8", "target.clamp.kind=four_edges",
                            "target.meso.elements_across=2", "target.meso.elements_per_span=3", "output.images=false",
                            "projectile.velocity_m_s=400", "projectile.standoff_mm=0", "solver.deterministic=" + mode])
sim = finalize(build(loaded.scene), arch)
integ = Integrator(sim.model, sim.state, sim.surface)
for step in range(steps):
    integ.step(want_energy=(step % 50 == 0))
integ.sync()
s = sim.state
np.savez(out, disp=s.node_disp.to_numpy(), vel=s.node_vel.to_numpy(), alive=s.quad_alive.to_numpy(),
         projectile=np.concatenate([s.projectile_pos.to_numpy(), s.projectile_vel.to_numpy()]),
         energy=np.array([s.contact_work[None], s.friction_work[None], s.eroded_energy[None]]),
         eroded=s.eroded_count[None])
"""


def two_runs(arch: str, steps: int, mode: str, folder: Path) -> list[str]:
    """Keys whose arrays differ between two runs (empty: the same bits)."""
    paths = []
    for k in range(2):
        path = folder / f"{mode}_{k}.npz"
        subprocess.run([sys.executable, "-c", _CHILD, str(path), arch, str(steps), mode], check=True)
        paths.append(path)
    a, b = (np.load(p) for p in paths)
    print(f"{mode}: eroded {int(a['eroded'])} elements, projectile v_z {a['projectile'][5]:.6f} / "
          f"{b['projectile'][5]:.6f} m/s")
    return [key for key in a.files if not np.array_equal(a[key], b[key])]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--arch", default="cpu", choices=["cpu", "cuda"])
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--default", action="store_true", help="also two runs of the default mode")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        differ = two_runs(args.arch, args.steps, "true", Path(tmp))
        print(f"deterministic mode on {args.arch}: " + ("the same bits" if not differ else f"DIFFER in {differ}"))
        if args.default:
            d = two_runs(args.arch, args.steps, "false", Path(tmp))
            print(f"default mode on {args.arch}: " + ("the same bits" if not d else f"differ in {d}"))
    sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
