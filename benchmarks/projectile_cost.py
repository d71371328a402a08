"""What the projectile representation costs and changes: analytic vs meshed rigid vs elastic
(fully integrated, the default, and one-point hexahedra).

Runs the same scene with each representation and records the residual velocity, the outcome,
the wall time and the step count (the elastic solid's own stable step can set the time step).
Writes benchmarks/results/projectile_cost_<machine>.json and prints a table.

    python benchmarks/projectile_cost.py            # the three comparisons below (about 10 min here)
    python benchmarks/projectile_cost.py --quick    # the macro sphere comparison only
    python benchmarks/projectile_cost.py --scene meso_fsp22_300   # one comparison (its own JSON)
"""

import argparse
import json
import platform
from pathlib import Path

from taichifab import simulator
from taichifab.config import load_config

MESO = ["target.model=meso", "target.size_mm=14", "target.clamp.kind=four_edges", "target.meso.elements_across=2",
        "target.meso.elements_per_span=3", "solver.end_time_us=60"]
STUDY = ["projectile.mass_g=1.1", "projectile.diameter_mm=null"]

COMPARISONS = {
    "macro_sphere_250": (["projectile.velocity_m_s=250"], ["analytic", "mesh_rigid", "mesh_elastic"]),
    "meso_rcc22_300": (MESO + STUDY + ["projectile.shape=rcc", "projectile.caliber=.22", "projectile.velocity_m_s=300"],
                       ["analytic", "mesh_rigid", "mesh_elastic", "mesh_elastic_one_point"]),
    "meso_fsp22_300": (MESO + STUDY + ["projectile.shape=fsp", "projectile.caliber=.22", "projectile.velocity_m_s=300"],
                       ["mesh_rigid", "mesh_elastic", "mesh_elastic_one_point"]),
}


def representation(kind: str) -> list[str]:
    return {"analytic": ["projectile.representation=analytic", "projectile.rigid=true"],
            "mesh_rigid": ["projectile.representation=mesh", "projectile.rigid=true"],
            "mesh_elastic": ["projectile.representation=mesh", "projectile.rigid=false"],
            "mesh_elastic_one_point": ["projectile.representation=mesh", "projectile.rigid=false",
                                       "projectile.formulation=one_point"]}[kind]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--scene", choices=list(COMPARISONS), help="run this comparison only")
    args = ap.parse_args()
    names = [args.scene] if args.scene else ["macro_sphere_250"] if args.quick else list(COMPARISONS)
    rows = []
    for name in names:
        overrides, kinds = COMPARISONS[name]
        for kind in kinds:
            scene = overrides + representation(kind) + ["output.images=false"]
            # warm-up: compiles (or loads from Taichi's offline cache) every kernel variant, so
            # the timed run below measures stepping, not compilation
            simulator.run(load_config(None, scene + ["solver.end_time_us=0.5"]), progress=False)
            r = simulator.run(load_config(None, scene), progress=False)
            s = r.summary
            rows.append(dict(scene=name, projectile=kind, residual_velocity_m_s=s["residual_velocity_m_s"],
                             outcome=s["outcome"], wall_time_s=s["wall_time_s"], steps=s["steps"],
                             projectile_elements=s["projectile_elements"],
                             wall_per_step_ms=1e3 * s["wall_time_s"] / s["steps"],
                             decision_time_us=1e6 * s["decision_time_s"],
                             energy_balance_error=s["energy_balance_error"]))
            print(f"{name:18s} {kind:13s} residual {s['residual_velocity_m_s']:7.1f} m/s  {s['outcome']:18s} "
                  f"{s['wall_time_s']:6.1f} s  {s['steps']:6d} steps  {1e3 * s['wall_time_s'] / s['steps']:6.2f} ms/step",
                  flush=True)
    suffix = f"_{args.scene}" if args.scene else "_quick" if args.quick else ""
    out = Path(__file__).parent / "results" / f"projectile_cost_{platform.machine()}{suffix}.json"
    out.write_text(json.dumps({"machine": platform.processor() or platform.machine(), "rows": rows}, indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
