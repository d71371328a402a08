"""Yarn-level ply throughput: element-updates per second per phase, with and without contact.

Not a test. Builds a square woven patch (four edges clamped) with the rigid sphere pressed into
it, runs the step's phases with a device sync around each, for f32/f64, and writes JSON to
benchmarks/results/meso_<device>.json. The contact build (broad phase) is timed per build and
reported amortised over the measured rebuild interval of a 250 m/s impact.

    python benchmarks/bench_meso.py [--size-mm 20] [--across 6] [--per-span 7] [--steps 100]
"""

import argparse
import json
import platform
import time
from pathlib import Path

from phases import time_phases


def bench(arch, precision, size_mm, across, per_span, steps, contact=True, formulation="one_point"):
    from taichifab import backend
    from taichifab.config import load_config
    from taichifab.simulator import plan

    scene = load_config(None, ["target.model=meso", f"target.size_mm={size_mm}", "target.clamp.kind=four_edges",
                               f"target.meso.elements_across={across}", f"target.meso.elements_per_span={per_span}",
                               f"solver.precision={precision}", "projectile.standoff_mm=0",
                               f"target.meso.formulation={formulation}"]).scene
    setup = plan(scene)
    backend.init(arch, precision)
    from taichifab.backend import ti
    from taichifab.contact.analytic import analytic_contact
    from taichifab.contact.identity import contact_identity
    from taichifab.contact.surface import (SurfaceContact, fill_buckets, gather_candidates,
                                           hash_segments, prefix_buckets, segment_centres, surface_contact_forces,
                                           track_travel)
    from taichifab.elements.assembly import gather_forces
    from taichifab.elements.hinge import gather_hinge_forces, hinge_forces
    from taichifab.elements.membrane import membrane_forces, membrane_forces_full
    from taichifab.erosion import erode_elements
    from taichifab.integrator import advance_clock, update_nodes
    from taichifab.model import ContactParams, build_model
    from taichifab.state import State

    f = setup.features
    model = build_model(setup.mesh, [setup.material], f, projectile=setup.projectile,
                        contact=ContactParams(0.2, 0.1))
    state = State(model)
    state.set_projectile(setup.projectile_start + [0, 0, 0.05e-3], setup.projectile_velocity)
    sc = SurfaceContact(model, contact_identity(setup.mesh), None, 0.1, 0.2)
    shape = setup.projectile

    def build():
        # every list, as the first build gathers them (per-node validity gathers only the stale
        # ones later: the build's share below, amortised at the old global interval, is an upper bound)
        sc.stale.fill(1)
        hash_segments(model, state, sc, False)
        prefix_buckets(sc, False)
        fill_buckets(model, state, sc, False)
        gather_candidates(model, state, sc, True, False, False)

    phases = {
        "membrane": lambda: (membrane_forces_full if formulation == "full" else membrane_forces)(
            model, state, model.quads, True, False, 0),
        "erosion": lambda: erode_elements(model, state, model.quads),
        "assembly": lambda: gather_forces(model, state, model.quads),
        "bending": lambda: (hinge_forces(model, state, model.quads, model.hinges, True, True, 0),
                            gather_hinge_forces(model, state, model.hinges)),
        "contact_forces": (lambda: (segment_centres(model, state, sc), surface_contact_forces(model, state, sc, True, True),
                                    analytic_contact(model, state, f.analytic_shape, True, True, shape.radius,
                                                     shape.half_length, shape.fillet, 0.2, 0.1))) if contact else None,
        "integration": lambda: (update_nodes(model, state, False, True, False, True, False, True, 0),
                                advance_clock(model, state, False, True, shape.mass, model.projectile_part, 0),
                                track_travel(model, state, sc, True)),
    }
    phases = {k: v for k, v in phases.items() if v is not None}
    build()
    for fn in phases.values():
        fn()
    ti.sync()
    t0 = time.perf_counter()
    for _ in range(5):
        build()
    ti.sync()
    build_s = (time.perf_counter() - t0) / 5
    totals = time_phases(phases, steps, ti.sync)
    if int(sc.overflow[None]):
        raise RuntimeError(f"candidate list overflow (capacity {sc.capacity}): the timing would be wrong")
    n = model.quad_count
    # rebuild interval at 250 m/s: half the margin over the fastest node's travel per step
    dt = 0.9 * float(state.dt_stable[None]) if float(state.dt_stable[None]) < 1 else 1e-8
    rebuild_every = max(1.0, 0.5 * sc.margin / (250.0 * dt))
    if contact:
        totals["contact_build"] = build_s * steps / rebuild_every
    step_s = sum(totals.values()) / steps
    return dict(arch=arch, precision=precision, contact=contact, formulation=formulation, elements=n,
                candidate_capacity=sc.capacity, mean_candidates=float(sc.candidate_count.to_numpy().mean()), nodes=model.node_count,
                hinges=model.hinges.count, steps=steps, rebuild_every_steps=rebuild_every,
                phase_seconds_per_step={k: v / steps for k, v in totals.items()},
                phase_share={k: v / sum(totals.values()) for k, v in totals.items()},
                step_seconds=step_s, step_element_updates_per_s=n / step_s)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--size-mm", type=float, default=20.0)
    ap.add_argument("--across", type=int, default=6)
    ap.add_argument("--per-span", type=int, default=7)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--arch", default="cpu")
    args = ap.parse_args()
    rows = []
    cases = [("f32", True, "one_point"), ("f32", False, "one_point"), ("f64", True, "one_point"),
             ("f64", False, "one_point"), ("f32", True, "full"), ("f32", False, "full")]
    for precision, contact, formulation in cases:
        row = bench(args.arch, precision, args.size_mm, args.across, args.per_span, args.steps, contact, formulation)
        rows.append(row)
        if True:
            print(f"{precision} {formulation:9s} contact={contact!s:5s} {row['elements']} elements: "
                  f"{row['step_element_updates_per_s'] / 1e6:5.2f} M element-updates/s; shares: "
                  + ", ".join(f"{k} {v * 100:.0f}%" for k, v in row["phase_share"].items()))
    device = args.arch if args.arch != "cpu" else f"cpu-{platform.machine()}"
    out = Path(__file__).parent / "results" / f"meso_{device}.json"
    headline = next(r for r in rows if r["precision"] == "f32" and r["contact"] and r["formulation"] == "one_point")
    out.write_text(json.dumps(dict(benchmark="meso_step", device=device, date=time.strftime("%Y-%m-%d"),
                                   whole_step_element_updates_per_s=headline["step_element_updates_per_s"],
                                   headline="f32, one-point, contact on; contact_build: a full build amortised "
                                            "over the global rule's interval at 250 m/s (an upper bound)",
                                   results=rows), indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
