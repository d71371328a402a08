"""The figures around render3d's pictures (matplotlib, Agg): titles, legend, colour bar, scale bar,
the first/last-ply panels, the animation files, and the plan view that stands in without Vulkan.

Every figure is written under a temporary name and renamed when complete.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .damage import MECHANISMS

MODE_LABELS = {"mechanism": "damage mechanism", "stress": "maximum principal stress",
               "deflection": "out-of-plane displacement"}
MECHANISM_LABELS = {"broken_slipped": "broken, with slip", "broken": "broken", "pulled_out": "pulled out",
                    "slipped": "slipped", "damaged": "elements eroded", "elastic": "elastic"}


def _figure(width_px: int, height_px: int):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_px / 100.0, height_px / 100.0), dpi=100)
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path: Path, dpi: int = 100) -> Path:
    """Write a figure atomically: a temporary name beside path, then os.replace."""
    tmp = path.with_name(f".{path.stem}.partial.png")
    fig.savefig(tmp, dpi=dpi)
    os.replace(tmp, path)
    return path


def run_title(result) -> str:
    """'scene: N plies of fabric, projectile: v_i m/s -> v_r m/s, outcome'."""
    s, scene = result.summary, result.loaded.scene
    plies = f"{scene.target.plies} {'ply' if scene.target.plies == 1 else 'plies'} of {scene.target.fabric.name}"
    return (f"{scene.name}: {plies}, {s.get('projectile', '')}: {s['impact_velocity_m_s']:.0f} m/s -> "
            f"{s['residual_velocity_m_s']:.0f} m/s, {s['outcome'].replace('_', ' ')}")


def _end_time_us(result) -> float:
    t = result.history["time_s"]
    return float(t[-1]) * 1e6 if len(t) else 0.0


def nice_length(span_mm: float) -> float:
    """A round scale-bar length, mm, near a fifth of span_mm."""
    target = span_mm / 5.0
    for length in (0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50, 100, 200):
        if length >= target * 0.7:
            return float(length)
    return 500.0


def scale_bar(ax, px_per_mm: float, span_mm: float, x0: float, y0: float) -> None:
    """A black bar of a round length at pixel (x0, y0) of an image axes, labelled in mm."""
    length = nice_length(span_mm)
    ax.plot([x0, x0 + length * px_per_mm], [y0, y0], color="black", lw=5, solid_capstyle="butt")
    ax.text(x0 + 0.5 * length * px_per_mm, y0 - 12, f"{length:g} mm", ha="center", va="bottom", fontsize=16)


def mechanism_handles(result, plies: list[int]):
    """Legend patches of the region colours present in the plies, with the yarn counts."""
    from matplotlib.patches import Patch

    from .damage_colours import MECHANISM_COLOURS, MEMBRANE_COLOUR, WARP_COLOUR, WEFT_COLOUR

    mech = result.final.get("mechanisms", {})
    counts = {name: sum(int(np.sum(mech[k].mechanism == MECHANISMS.index(name))) for k in plies if k in mech)
              for name in MECHANISMS}
    handles = [Patch(color=colour, label=f"{MECHANISM_LABELS[name]} ({counts[name]})")
               for name, colour in MECHANISM_COLOURS.items() if counts[name]]
    yarns = result.setup.mesh.quad_yarn
    if yarns is not None and np.any(yarns >= 0):
        handles += [Patch(color=WARP_COLOUR, label=f"warp, elastic ({counts['elastic']} yarns in all)"),
                    Patch(color=WEFT_COLOUR, label="weft, elastic")]
    if yarns is None or np.any(yarns < 0):
        handles.append(Patch(color=MEMBRANE_COLOUR, label="membrane"))
    return handles


def still_figure(path: Path, image: np.ndarray, result, mode: str, ply: int, fringe, half_height_mm: float) -> Path:
    """One rendered view with its title, legend or colour bar, and a scale bar (orthographic: one
    scale for every length parallel to the picture)."""
    h, w = image.shape[:2]
    fig = _figure(w, h)
    ax = fig.add_axes([0, 0, 1, 1])
    ax.imshow(image, interpolation="nearest")
    ax.set_axis_off()
    n = result.loaded.scene.target.plies
    side = "the only ply" if n == 1 else "impact side" if ply == 0 else ("back face" if ply == n - 1 else "")
    subtitle = (f"ply {ply + 1} of {n}{f' ({side})' if side else ''}, seen from behind; {MODE_LABELS[mode]}; "
                f"t = {_end_time_us(result):.1f} us")
    if fringe is not None:
        cmap, (lo, hi) = fringe
        unit = "GPa" if mode == "stress" else "mm"
        subtitle += f"; colour range {lo:.3g} to {hi:.3g} {unit} (1st-99th percentile of live elements)"
        from matplotlib import colormaps
        from matplotlib.cm import ScalarMappable
        from matplotlib.colors import Normalize

        cax = fig.add_axes([0.93, 0.15, 0.018, 0.6])
        bar = fig.colorbar(ScalarMappable(Normalize(lo, hi), colormaps[cmap]), cax=cax)
        bar.set_label(f"{MODE_LABELS[mode]} ({unit})", fontsize=15)
        bar.ax.tick_params(labelsize=13)
    else:
        fig.legend(handles=mechanism_handles(result, [ply]), loc="upper right", fontsize=14, frameon=False,
                   bbox_to_anchor=(0.995, 0.9))
    box = dict(facecolor="white", alpha=0.8, edgecolor="none", pad=2)
    fig.text(0.01, 0.975, run_title(result), fontsize=19, va="top", bbox=box)
    fig.text(0.01, 0.935, subtitle, fontsize=14, va="top", color="#333333", bbox=box)
    px_per_mm = h / (2.0 * half_height_mm)
    scale_bar(ax, px_per_mm, w / px_per_mm, 0.04 * w, 0.93 * h)
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    return _save(fig, path)


def first_last_figure(path: Path, panels: list, result, size: tuple[int, int]) -> Path:
    """The first and the last ply side by side (each panel the centre half of its picture), in
    mechanism colours, with per-ply counts, legend and scale bars. panels: [(ply, image, half
    height mm of the picture)]."""
    w, h = size
    fig = _figure(w, h)
    mech = result.final.get("mechanisms", {})
    n = len(panels)
    for i, (k, image, half) in enumerate(panels):
        crop = image
        if n > 1:
            c0 = (image.shape[1] - w // 2) // 2
            crop = image[:, c0:c0 + w // 2]
        ax = fig.add_axes([i / n, 0.08, 1.0 / n, 0.82])
        ax.imshow(crop, interpolation="nearest")
        ax.set_axis_off()
        ch, cw = crop.shape[:2]
        px_per_mm = image.shape[0] / (2.0 * half)
        scale_bar(ax, px_per_mm, cw / px_per_mm, 0.06 * cw, 0.95 * ch)
        ax.set_xlim(0, cw)
        ax.set_ylim(ch, 0)
        counts = mech[k].counts() if k in mech else None
        detail = ("" if counts is None else
                  f"\n{counts['broken'] + counts['broken_slipped']} broken ({counts['broken_primary']} primary), "
                  f"{counts['slipped']} slipped, {counts['pulled_out']} pulled out, {counts['elastic']} elastic")
        where = "the only ply" if n == 1 else "impact side" if k == 0 else "back face"
        ax.set_title(f"ply {k + 1} ({where}){detail}", fontsize=15)
    fig.text(0.01, 0.99, run_title(result), fontsize=18, va="top")
    fig.legend(handles=mechanism_handles(result, [p[0] for p in panels]), loc="lower center",
               ncol=4, fontsize=13, frameon=False)
    return _save(fig, path)


def write_animation(out: Path, frames: list, result) -> list[Path]:
    """animation_3d.gif (and animation_3d.mp4 where imageio-ffmpeg is installed) of the frames, each
    captioned with its time; half the rendered size."""
    import imageio.v2 as imageio

    captioned = []
    title = run_title(result)
    for t, image in frames:
        small = image[::2, ::2]
        h, w = small.shape[:2]
        fig = _figure(w, h)
        ax = fig.add_axes([0, 0, 1, 1])
        ax.imshow(small)
        ax.set_axis_off()
        fig.text(0.01, 0.98, title, fontsize=10, va="top")
        fig.text(0.01, 0.93, f"t = {t * 1e6:.1f} us, out-of-plane displacement", fontsize=10, va="top")
        fig.canvas.draw()
        captioned.append(np.asarray(fig.canvas.buffer_rgba())[:, :, :3].copy())
    written = []
    gif = out / "animation_3d.gif"
    tmp = out / ".animation_3d.partial.gif"
    imageio.mimsave(tmp, captioned, duration=0.125, loop=0)
    os.replace(tmp, gif)
    written.append(gif)
    try:
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        return written
    mp4, tmp = out / "animation_3d.mp4", out / ".animation_3d.partial.mp4"
    imageio.mimsave(tmp, [f[: f.shape[0] // 16 * 16, : f.shape[1] // 16 * 16] for f in captioned], fps=8,
                    format="FFMPEG")  # H.264 wants sides divisible by its 16 px macro blocks
    os.replace(tmp, mp4)
    written.append(mp4)
    return written


def first_last_fallback(path: Path, result, size: tuple[int, int] = (1600, 1000)) -> Path:
    """Without Vulkan: the first and the last ply in plan (matplotlib polygons at the deformed
    in-plane positions), mechanism colours, eroded elements left out."""
    from matplotlib.collections import PolyCollection

    from .damage_colours import mechanism_quad_colours

    f, mesh = result.final, result.setup.mesh
    colours = mechanism_quad_colours(mesh, f.get("mechanisms", {}))
    x = f["node_reference_m"] + f["node_displacement_m"]
    alive = f["quad_alive"].astype(bool)
    n_ply = int(f["node_ply"].max()) + 1
    plies = sorted({0, n_ply - 1})
    w, h = size
    fig = _figure(w, h)
    for i, k in enumerate(plies):
        ax = fig.add_axes([0.04 + i / len(plies), 0.12, 0.9 / len(plies), 0.78])
        sel = np.flatnonzero((f["quad_ply"] == k) & alive)
        sel = sel[np.argsort(-x[mesh.quad_conn[sel]][:, :, 2].mean(axis=1))]
        ax.add_collection(PolyCollection(x[mesh.quad_conn[sel]][:, :, :2] * 1e3, facecolors=colours[sel],
                                         edgecolors="none"))
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.set_xlabel("x (mm)", fontsize=13)
        ax.set_ylabel("y (mm)", fontsize=13)
        ax.set_title(f"ply {k + 1}", fontsize=15)
    fig.text(0.01, 0.99, run_title(result) + "  (plan view: no Vulkan device for the 3-D view)", fontsize=16, va="top")
    fig.legend(handles=mechanism_handles(result, plies), loc="lower center", ncol=4, fontsize=12, frameon=False)
    return _save(fig, path)
