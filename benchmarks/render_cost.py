"""What the offscreen 3-D view costs: seconds per image against the element count (render3d.py).

Builds a scene's model without running it (its reference state, every element alive, a
deflection cone imposed on the nodes so the fringes have something to show), then times, per
image: filling the GGUI buffers from the fields, the stress or deflection fringe (a kernel, and
the percentiles of the colour range on the host), GGUI's draw and the read-back of the picture,
and the matplotlib figure around it. The first draw of a window (pipeline creation) is timed
apart. Writes benchmarks/results/render_cost_<arch>-<machine>.json and prints a table.

    python benchmarks/render_cost.py                    # 12 k, 105 k and 527 k elements
    python benchmarks/render_cost.py --scenes small     # one
"""

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

SCENES = {
    "small": ("configs/yu_single_ply_meso.yaml", ["fidelity=quick"]),
    "rabb_1ply": ("configs/rabb_2ply.yaml", ["target.plies=1"]),
    "rabb_5ply": ("configs/rabb_4ply.yaml", ["target.plies=5"]),
}


def measure(name: str, config: str, overrides: list, size=(1600, 1000), repeats: int = 3) -> dict:
    from matplotlib import colormaps

    from taichifab import render3d
    from taichifab.backend import ti
    from taichifab.build import build, finalize
    from taichifab.config import load_config

    built = build(load_config(config, overrides).scene)
    sim = finalize(built, "cpu")
    m, s = sim.model, sim.state
    x = m.node_ref_np
    r = np.hypot(x[:, 0], x[:, 1])
    cone = np.zeros_like(x)
    cone[:m.fabric_node_count, 2] = np.clip(8e-3 - 0.3 * r[:m.fabric_node_count], 0.0, None)  # 8 mm deep, 17 deg
    s.node_disp.from_numpy(cone.astype(s.node_disp.to_numpy().dtype))
    t0 = time.perf_counter()
    renderer = render3d.Renderer(m, s, size)
    window_s = time.perf_counter() - t0
    centre = render3d._stack_centre(m)
    rng = np.random.default_rng(0)
    colours = rng.uniform(0.3, 1.0, (m.quad_count, 3)).astype(np.float32)
    camera = render3d.Camera(render3d.BEHIND, np.zeros(3), 30.0)
    plies = list(range(m.ply_count))
    t0 = time.perf_counter()
    renderer.view.quad_colour.from_numpy(colours)
    renderer.view.fill(centre)
    renderer.draw(camera, plies)
    first_s = time.perf_counter() - t0
    rows = {}
    for mode in ("mechanism", "stress", "deflection"):
        fill, draw = [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            if mode == "mechanism":
                renderer.view.quad_colour.from_numpy(colours)
            else:
                renderer.view.set_fringe(mode, colormaps["viridis"](np.linspace(0, 1, 256))[:, :3])
            renderer.view.fill(centre)
            ti.sync()
            t1 = time.perf_counter()
            image = renderer.draw(camera, plies)
            t2 = time.perf_counter()
            fill.append(t1 - t0)
            draw.append(t2 - t1)
        rows[mode] = dict(fill_s=min(fill), draw_and_read_s=min(draw), image_s=min(fill) + min(draw))
    from taichifab.render3d_figures import _figure, _save, scale_bar

    t0 = time.perf_counter()
    fig = _figure(*size)
    ax = fig.add_axes([0, 0, 1, 1])
    ax.imshow(image)
    ax.set_axis_off()
    scale_bar(ax, size[1] / 60.0, size[0] / (size[1] / 60.0), 50, 950)
    out = Path("/tmp/render_cost_check.png")
    _save(fig, out)
    figure_s = time.perf_counter() - t0
    renderer.close()
    return dict(scene=name, config=config, overrides=overrides, elements=int(m.quad_count),
                triangles=int(2 * m.quad_count), image_size=list(size), window_s=window_s, first_image_s=first_s,
                figure_s=figure_s, modes=rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="+", choices=list(SCENES), default=list(SCENES))
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    from taichifab import backend

    rows = []
    for name in args.scenes:
        backend.init("cpu", "f32")
        config, overrides = SCENES[name]
        rows.append(measure(name, config, overrides))
        m = rows[-1]["modes"]
        print(f"{name:10s} {rows[-1]['elements']:8d} elements: first image {rows[-1]['first_image_s']:.2f} s, "
              + ", ".join(f"{k} {v['image_s']:.2f} s (fill {v['fill_s']:.2f}, draw {v['draw_and_read_s']:.2f})"
                          for k, v in m.items()) + f"; figure {rows[-1]['figure_s']:.2f} s")
    out = Path(args.out or Path(__file__).parent / "results" / f"render_cost_cpu-{platform.machine()}.json")
    out.write_text(json.dumps(dict(machine=platform.machine(), processor=platform.processor(),
                                   renderer="Taichi GGUI over Mesa lavapipe (software Vulkan)", rows=rows), indent=1))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
