"""A ladder's report: bench.csv, bench.json, bench.md and the Pareto plot bench.png.

Every file is written under a temporary name and renamed when complete.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict
from pathlib import Path

from .ladder import RungResult

COLUMNS = ("rung", "outcome", "residual_velocity_m_s", "max_deflection_m", "decision_time_s", "energy_absorbed_J",
           "broken_yarns", "wall_time_s", "steps", "element_count", "element_updates_per_s", "compared", "error",
           "error_abs", "energy_error", "pareto", "overrides", "perforation_time_per_ply_s")


def _replace(tmp: Path, path: Path) -> Path:
    tmp.replace(path)
    return path


def write_csv(path: Path, results: list[RungResult]) -> Path:
    tmp = path.with_name(f".{path.name}.partial")
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        for r in results:
            row = asdict(r)
            row["overrides"] = " ".join(r.overrides)
            row["perforation_time_per_ply_s"] = " ".join(f"{t:.4g}" for t in r.perforation_time_per_ply_s)
            w.writerow([row[c] for c in COLUMNS])
    return _replace(tmp, path)


def write_json(path: Path, results: list[RungResult], meta: dict) -> Path:
    tmp = path.with_name(f".{path.name}.partial")
    rows = []
    for r in results:
        row = {c: getattr(r, c) for c in COLUMNS}
        row["overrides"] = list(r.overrides)
        rows.append(row)
    tmp.write_text(json.dumps(dict(meta, rungs=rows), indent=2, default=float))
    return _replace(tmp, path)


def _quantity(r: RungResult) -> str:
    if r.compared == "residual_velocity_m_s":
        return f"{r.residual_velocity_m_s:.1f} m/s"
    return f"{r.max_deflection_m * 1e3:.2f} mm, arrest {r.decision_time_s * 1e6:.0f} µs"


def markdown(results: list[RungResult], meta: dict) -> str:
    """The short table of bench.md: a rung a row, and the cheapest rung within 5 % of the finest."""
    ref = next(r for r in results if r.rung == meta["reference"])
    what = "residual velocity" if ref.compared == "residual_velocity_m_s" else "peak deflection"
    lines = [f"# Accuracy/cost ladder: {meta['scene']} at {meta['velocity_m_s']:g} m/s", "",
             f"Error: {what} against the finest rung, `{ref.rung}` ({_quantity(ref)}, {ref.wall_time_s:.0f} s). "
             "Wall time: the run's time loop. *: on the Pareto front (no cheaper rung is more accurate).", "",
             f"| rung | {what} | error | energy absorbed, J (error) | broken yarns | wall, s | steps | elements "
             "| M element-updates/s |", "|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r.rung}{' *' if r.pareto else ''} | {_quantity(r)} | {r.error:.1%} | "
                     f"{r.energy_absorbed_J:.3g} ({r.energy_error:.1%}) | {r.broken_yarns} | {r.wall_time_s:.0f} | "
                     f"{r.steps} | {r.element_count} | {r.element_updates_per_s / 1e6:.2f} |")
    close = [r for r in results if r.rung != ref.rung and r.error <= 0.05]
    if close:
        best = min(close, key=lambda r: r.wall_time_s)
        lines += ["", f"`{best.rung}` is {best.error:.1%} off `{ref.rung}` at "
                      f"{best.wall_time_s / ref.wall_time_s:.2g} of its time."]
    else:
        lines += ["", f"No rung comes within 5 % of `{ref.rung}`."]
    return "\n".join(lines) + "\n"


LABEL_PLACES = ((5, 4, "left"), (5, -11, "left"), (-5, 4, "right"), (-5, -11, "right"), (5, 19, "left"),
                (5, -25, "left"), (-5, 19, "right"), (-5, -25, "right"), (5, 34, "left"), (5, -40, "left"))
"""Where a rung's label may go (offset in points, alignment), in order: the first that stays in the
axes and overlaps no label before it (pareto_plot)."""


def pareto_plot(path: Path, results: list[RungResult], meta: dict) -> Path:
    """Error (%) against wall time, log axes, each rung labelled, the Pareto front drawn. A log axis
    has no 0: the finest rung (error 0) and any rung that matches it exactly are drawn on a dashed
    floor line, a third of the smallest error, with a downward marker."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.text import Text
    from matplotlib.ticker import FuncFormatter, NullFormatter

    errors = [100.0 * r.error for r in results if r.error > 0 and math.isfinite(r.error)]
    floor = min(errors) / 3 if errors else 1e-1
    fig, ax = plt.subplots(figsize=(7, 4.8))

    def shown(r):
        return 100.0 * r.error if r.error > 0 and math.isfinite(r.error) else floor

    ax.axhline(floor, color="0.6", ls="--", lw=0.8)
    ax.annotate("error 0 (the finest rung)", (0.01, floor), xycoords=("axes fraction", "data"),
                textcoords="offset points", xytext=(0, 3), fontsize=7, color="0.4")
    for r in results:
        on_floor = not (r.error > 0 and math.isfinite(r.error))
        ax.plot(r.wall_time_s, shown(r), "v" if on_floor else "o", color="C3" if r.pareto else "C0", ms=7)
    front = sorted((r for r in results if r.pareto), key=lambda r: r.wall_time_s)
    ax.plot([r.wall_time_s for r in front], [shown(r) for r in front], "-", color="C3", lw=1, label="Pareto front")
    ax.set_xscale("log")
    ax.set_yscale("log")
    plain = FuncFormatter(lambda v, _: f"{v:g}")
    some = FuncFormatter(lambda v, _: f"{v:g}" if f"{v:.0e}"[0] in "25" else "")  # 2 and 5 of each decade
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_formatter(plain)
        axis.set_minor_formatter(some if axis is ax.xaxis else NullFormatter())
    ax.set_xlabel("wall time of the run's time loop, s")
    what = "residual velocity" if results[0].compared == "residual_velocity_m_s" else "peak deflection"
    ax.set_ylabel(f"error of the {what} against the finest rung, %")
    ax.margins(x=0.2, y=0.1)
    ax.autoscale_view()
    renderer = fig.canvas.get_renderer()
    frame = ax.get_window_extent(renderer)
    taken = []  # the labels' boxes so far, display units: a label goes where it overlaps none
    for r in results:
        label = r.rung + (" (finest)" if r.rung == meta["reference"] else "")
        note = None
        for dx, dy, align in LABEL_PLACES + LABEL_PLACES[:1]:  # the first again if none is free
            if note is not None:
                note.remove()
            far = abs(dy) > 15  # away from its point: a leader line says whose label it is
            note = ax.annotate(label, (r.wall_time_s, shown(r)), textcoords="offset points", xytext=(dx, dy),
                               ha=align, fontsize=8,
                               arrowprops=dict(arrowstyle="-", lw=0.5, color="0.5", shrinkA=0) if far else None)
            note.update_positions(renderer)
            box = Text.get_window_extent(note, renderer)  # the text's own box, not its leader line
            inside = frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 and box.y1 <= frame.y1
            if inside and not any(box.overlaps(other) for other in taken):
                break
        taken.append(box)
    ax.set_title(f"{meta['scene']} at {meta['velocity_m_s']:g} m/s: what accuracy costs", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.partial.png")
    fig.savefig(tmp, dpi=130)
    plt.close(fig)
    return _replace(tmp, path)


def write_report(out: Path, results: list[RungResult], meta: dict) -> list[Path]:
    """bench.csv, bench.json, bench.md and bench.png in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    md = out / "bench.md"
    tmp = md.with_name(".bench.md.partial")
    tmp.write_text(markdown(results, meta))
    return [write_csv(out / "bench.csv", results), write_json(out / "bench.json", results, meta),
            _replace(tmp, md), pareto_plot(out / "bench.png", results, meta)]
