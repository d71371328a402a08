"""Replay a run and watch its contact for an energy-pumping event (docs/failure.md, part 3).

    python benchmarks/contact_event_replay.py [--after-us 42] [--set KEY=VALUE ...]

Default: the .22 FSP at 147 m/s on the quick single ply at 6 x 7 elements, the run in which the
contact forces' work went from +0.96 J to -16.9 J after perforation. The run is sampled every
0.1 us. After ``--after-us`` every sample whose contact work moves by more than 5 mJ is printed as
one JSON line: the change of the contact work and of the eroded energy (J), the fabric nodes'
kinetic energy (J, orphaned nodes included), the five nodes with the most kinetic energy (index,
J, speed m/s, position mm) and the largest contact overlap so far (``max_overlap_ratio``, a
fraction of the contact thickness). Watching is host work between output samples: it slows the
run, it does not change it.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from taichifab.build import build, finalize
from taichifab.config import load_config
from taichifab.runloop.runner import Runner

FSP_6X7 = ["fidelity=quick", "projectile={$ref: projectile/fsp_22, velocity_m_s: 147}", "projectile.velocities_m_s=null",
           "target.meso.elements_across=6", "target.meso.elements_per_span=7", "output.images=false"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("config", nargs="?", default="configs/yu_single_ply.yaml")
    parser.add_argument("--set", action="append", default=None, metavar="KEY=VALUE",
                        help="overrides (default: the FSP at 6 x 7 on the quick single ply)")
    parser.add_argument("--after-us", type=float, default=42.0, help="start watching at this time, us")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    loaded = load_config(args.config, (args.set or FSP_6X7) + ["solver.output_interval_us=0.1"])
    built = build(loaded.scene)
    sim = finalize(built, "cpu", threads=args.threads)
    runner = Runner(sim.model, sim.state, built, loaded.scene, sim.arch, sim.surface)
    model, state = sim.model, sim.state
    fabric_nodes = model.fabric_node_count
    mass = model.node_mass.to_numpy()
    sample = runner._at_output
    last = {"contact": 0.0, "eroded": 0.0}

    def watched(t: float) -> bool:
        done = sample(t)
        h = runner.history
        contact, eroded = h.contact_J[-1], h.eroded_J[-1]
        if t > args.after_us * 1e-6 and abs(contact - last["contact"]) > 0.005:
            vel = state.node_vel.to_numpy()
            kinetic = 0.5 * mass * (vel**2).sum(axis=1)
            position = (model.node_ref_np + state.node_disp.to_numpy()) * 1e3
            top = np.argsort(kinetic)[-5:][::-1]
            print(json.dumps(dict(
                t_us=round(t * 1e6, 2), d_contact_J=round(contact - last["contact"], 4),
                d_eroded_J=round(eroded - last["eroded"], 4), fabric_kinetic_J=float(kinetic[:fabric_nodes].sum()),
                top=[(int(i), float(kinetic[i]), float(np.linalg.norm(vel[i])), np.round(position[i], 3).tolist())
                     for i in top],
                max_overlap_ratio=float(sim.surface.max_overlap_ratio[None]) if sim.surface is not None else None)),
                flush=True)
        last["contact"], last["eroded"] = contact, eroded
        return done

    runner._at_output = watched
    result = runner.run(loaded, progress=False)
    print(f"residual {result.summary['residual_velocity_m_s']:.1f} m/s, {result.summary['outcome']}")


if __name__ == "__main__":
    main()
