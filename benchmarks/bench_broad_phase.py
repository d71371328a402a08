"""What the contact's candidate gathering costs with one grid sized for the largest segment and with
the size levels (taichifab.contact.surface.size_levels), on a reference scene.

Not a test. One process builds the scene (default configs/rabb_2ply.yaml at its own fidelity: yarn
segments, membrane segments and the FSP's faces, reaches 0.49-1.12 mm), hashes the segments at the
reference state and times ``gather_candidates`` ``--repeats`` times for each variant, the variants
alternated ``--rounds`` times so that the machine's drift falls on all of them. Every variant must
find the same candidate sets (checked here, sorted per node). Also counts, per node, the bucket
entries scanned and the segments kept. Writes benchmarks/results/broad_phase_<config>_<device>.json.

    python benchmarks/bench_broad_phase.py [CONFIG] [--set KEY=VALUE ...] [--levels 1 2]
                                           [--repeats 5] [--rounds 2] [--threads 1]
"""

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import numpy as np


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("config", nargs="?", default=str(Path(__file__).resolve().parents[1] / "configs" / "rabb_2ply.yaml"))
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--levels", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--capacity", type=int, default=None, help="candidates per node (default: the scene's)")
    args = ap.parse_args()

    from taichifab.backend import ti
    from taichifab.build import build, finalize
    from taichifab.config import load_config
    import taichifab.contact.surface as surface

    loaded = load_config(args.config, args.set + ["projectile.standoff_mm=0"])
    sim = finalize(build(loaded.scene), "cpu", threads=args.threads)
    base = sim.surface
    model, state = sim.model, sim.state

    scanned = ti.field(ti.i64, shape=())

    @ti.kernel
    def count_scanned(sc: ti.template()):
        """Bucket entries a node's gather reads (collisions in the hash table included)."""
        for i_n in range(model.node_count):
            x = state.node_pos[i_n]
            n = 0
            for level in range(sc.level_count):
                c0 = surface._cell(x, sc.level_cell[level])
                for cell in range(27):
                    b = surface._hash(c0 + ti.Vector([cell // 9 - 1, (cell // 3) % 3 - 1, cell % 3 - 1]), level,
                                      sc.table_size)
                    n += sc.bucket_start[b + 1] - sc.bucket_start[b]
            scanned[None] += n

    variants, sets = {}, {}
    for levels in args.levels:
        sc = surface.SurfaceContact(model, base.identity, args.capacity or base.capacity, base.penalty_scale, base.friction,
                                    base.margin, max_levels=levels)
        surface.hash_segments(model, state, sc, False)
        surface.prefix_buckets(sc, False)
        surface.fill_buckets(model, state, sc, False)
        surface.gather_candidates(model, state, sc, True, False, False)  # compiled: the timed variant
        surface.gather_candidates(model, state, sc, True, False, True)  # the lists sorted, to compare
        ti.sync()
        cand, cnt = sc.candidates.to_numpy(), sc.candidate_count.to_numpy()
        sets[levels] = [tuple(cand[i, :cnt[i]]) for i in range(len(cnt))]
        scanned[None] = 0
        count_scanned(sc)
        variants[levels] = dict(sc=sc, times=[], levels_m=list(sc.level_cells), overflow=int(sc.overflow[None]),
                                scanned_per_node=scanned[None] / model.node_count,
                                candidates_per_node=float(cnt.mean()), candidates_max=int(cnt.max()))
    first = args.levels[0]
    for levels in args.levels[1:]:
        if sets[levels] != sets[first]:
            raise SystemExit(f"{levels} levels found other candidates than {first}: a broad-phase bug")
    for _ in range(args.rounds):
        for levels, v in variants.items():
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                surface.gather_candidates(model, state, v["sc"], True, False, False)
                ti.sync()
                v["times"].append(time.perf_counter() - t0)
    rows = {}
    for levels, v in variants.items():
        rows[str(levels)] = dict(levels_cell_m=v["levels_m"], gather_ms_median=1e3 * statistics.median(v["times"]),
                                 gather_ms_min=1e3 * min(v["times"]), gather_ms_max=1e3 * max(v["times"]),
                                 ns_per_node_median=1e9 * statistics.median(v["times"]) / model.node_count,
                                 scanned_per_node=v["scanned_per_node"], candidates_per_node=v["candidates_per_node"],
                                 candidates_max=v["candidates_max"], overflow=v["overflow"])
        print(f"{levels} level(s) {[round(c * 1e3, 3) for c in v['levels_m']]} mm: gather "
              f"{rows[str(levels)]['gather_ms_median']:.0f} ms median ({rows[str(levels)]['gather_ms_min']:.0f}-"
              f"{rows[str(levels)]['gather_ms_max']:.0f}), {v['scanned_per_node']:.0f} entries scanned and "
              f"{v['candidates_per_node']:.1f} kept per node")
    device = f"cpu-{platform.machine()}"
    out = Path(__file__).resolve().parent / "results" / f"broad_phase_{Path(args.config).stem}_{device}.json"
    out.write_text(json.dumps(dict(config=str(Path(args.config).name), overrides=args.set, threads=args.threads,
                                   capacity=args.capacity or base.capacity,
                                   nodes=model.node_count, segments=base.segment_count, repeats=args.repeats,
                                   rounds=args.rounds, variants=rows,
                                   note="same candidate sets in every variant (checked); the reference state "
                                        "(no deformation): the gather of a rebuild, the step's largest contact cost "
                                        "on the multi-scale scenes"), indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
