"""The plots of a study report (matplotlib, Agg canvas: no display, no pyplot global state).

Each plot is drawn only when the cells hold what it shows (a velocity-list study has no limits,
a one-cell study no V_bl trend). Cells are :class:`taichifab.studies.report.CellResult`
(not imported here: report imports this module), their rows those described there. Every PNG
is written atomically (temporary file, then replace).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ..velocity_list import energy_lost_J
from .recht_ipson import residual_velocity as recht_ipson  # the fitted curve, drawn


DPI = 120
PERFORATED, STOPPED, FIT, BAND = "#d62728", "#1f77b4", "#333333", "#999999"


def write_plots(folder: Path, cells: list[CellResult]) -> dict:
    """Every plot the cells have data for, into ``folder``; returns {file name: path}."""
    makers = [("residual_vs_impact.png", residual_vs_impact), ("dissipated_energy.png", dissipated_energy),
              ("vbl_vs_plies.png", vbl_vs_plies), ("vbl_per_projectile.png", vbl_per_projectile),
              ("energy_per_ply.png", energy_per_ply), ("broken_yarns_per_ply.png", broken_yarns_per_ply),
              ("damage_first_last.png", damage_first_last)]
    out = {}
    for name, make in makers:
        fig = make(cells)
        if fig is not None:
            out[name] = save(fig, folder / name)
    return out


def figure(width_in: float, height_in: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save(fig, path: Path) -> Path:
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.png")
    fig.savefig(tmp, dpi=DPI, format="png")
    os.replace(tmp, path)
    return path


UNDECIDED = ("in_contact_at_end",)
"""Outcomes that are neither perforated nor stopped: the end time came first (runloop/outcome.py)."""


def _outcome_masks(runs: list[dict]):
    """(perforated, stopped, undecided) boolean arrays over ``runs``."""
    perf = np.array([bool(r["perforated"]) for r in runs])
    undecided = np.array([str(r.get("outcome")) in UNDECIDED for r in runs]) & ~perf
    return perf, ~perf & ~undecided, undecided


def _outcome_points(ax, x, y, runs, colour=None, ms=6) -> None:
    """The runs as points: filled perforated, open stopped, x undecided (in contact at the end)."""
    perf, stopped, undecided = _outcome_masks(runs)
    ax.plot(x[perf], y[perf], "o", color=colour or PERFORATED, ms=ms, label="perforated")
    ax.plot(x[stopped], y[stopped], "o", mfc="white", mec=colour or STOPPED, mew=1.5, ms=ms, label="stopped")
    if undecided.any():
        ax.plot(x[undecided], y[undecided], "x", color=colour or "#555555", mew=1.5, ms=ms,
                label="undecided (in contact at the end time)")


def _limit_velocity(cell: CellResult):
    """V_bl (else V50) and its interval (lo, hi) or None."""
    lim = cell.limits()
    v = lim.get("v_bl_m_s") if lim.get("v_bl_m_s") is not None else lim.get("v50_m_s")
    ci = lim.get("v_bl_ci_m_s") if lim.get("v_bl_m_s") is not None else None
    return v, (tuple(ci) if ci and ci[0] is not None else None)


# --------------------------------------------------------------------------- runs


def residual_vs_impact(cells: list[CellResult]):
    """One panel per cell: the runs, the V0–V100 bracket, the Recht–Ipson curve and band."""
    cells = [c for c in cells if c.runs]
    if not cells:
        return None
    ncols = min(3, len(cells))
    nrows = math.ceil(len(cells) / ncols)
    fig = figure(4.2 * ncols, 3.6 * nrows + 0.4)
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False).ravel())
    for ax, cell in zip(axes, cells):
        _residual_panel(ax, cell)
    for ax in axes[len(cells):]:
        ax.set_visible(False)
    handles = {}
    for ax in axes[:len(cells)]:  # every kind of point any panel has, once
        for h, lab in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    fig.legend(list(handles.values()), list(handles), loc="outside lower center", ncol=min(6, len(handles)),
               fontsize=8, frameon=False)
    fig.suptitle("Residual against impact velocity", fontsize=11)
    return fig


def _residual_panel(ax, cell: CellResult) -> None:
    vi = np.array([float(r["impact_velocity_m_s"]) for r in cell.runs])
    vr = np.array([float(r["residual_velocity_m_s"]) for r in cell.runs])
    lim = cell.limits()
    v_bl, ci = lim.get("v_bl_m_s"), lim.get("v_bl_ci_m_s")
    lo, hi = 0.0, float(vi.max()) * 1.08
    grid = np.linspace(lo, hi, 400)
    ax.plot([lo, hi], [lo, hi], ":", color="#bbbbbb", lw=1, label="no target ($v_r = v_i$)")
    if lim.get("v0_m_s") is not None and lim.get("v100_m_s") is not None:
        ax.axvspan(float(lim["v0_m_s"]), float(lim["v100_m_s"]), color="#ffd966", alpha=0.5, lw=0,
                   label="V0–V100 bracket")
    if v_bl is not None and lim.get("p") is not None:
        p, a = float(lim["p"]), float(lim.get("a") or 1.0)
        band = lim.get("band")
        if band:
            ax.fill_between(band["v_i_m_s"], band["lo_m_s"], band["hi_m_s"], color=BAND, alpha=0.35, lw=0,
                            label="fit band")
        elif ci and ci[0] is not None:
            ax.fill_between(grid, recht_ipson(grid, float(ci[1]), p, a), recht_ipson(grid, float(ci[0]), p, a),
                            color=BAND, alpha=0.35, lw=0, label="V_bl interval")
        ax.plot(grid, recht_ipson(grid, float(v_bl), p, a), "-", color=FIT, lw=1.5, label="Recht–Ipson fit")
    _outcome_points(ax, vi, vr, cell.runs)
    ax.axhline(0.0, color="#666666", lw=0.6)
    ax.set_xlim(lo, hi)
    ax.set_ylim(min(0.0, float(vr.min())) - 0.03 * hi, hi)
    ax.set_xlabel("impact velocity (m/s)")
    ax.set_ylabel("residual velocity (m/s)")
    title = cell.label
    if v_bl is not None:
        title += f": V_bl = {float(v_bl):.0f} m/s" + (f", p = {float(lim['p']):.2f}" if lim.get("p") else "")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)


def dissipated_energy(cells: list[CellResult]):
    """Energy the target took, ½ m (v_i² − v_r²), against impact velocity: one line per cell."""
    cells = [c for c in cells if c.runs and all(r.get("projectile_mass_kg") is not None for r in c.runs)]
    if not cells or sum(len(c.runs) for c in cells) < 2:
        return None
    fig = figure(6.0, 4.0)
    ax = fig.subplots()
    for i, cell in enumerate(cells):
        runs = sorted(cell.runs, key=lambda r: float(r["impact_velocity_m_s"]))
        vi = np.array([float(r["impact_velocity_m_s"]) for r in runs])
        e = np.array([energy_lost_J(r) for r in runs])
        colour = f"C{i % 10}"
        ax.plot(vi, e, "-", color=colour, lw=1.2, label=cell.label)
        _outcome_points(ax, vi, e, runs, colour=colour, ms=5)
    ax.set_xlabel("impact velocity (m/s)")
    ax.set_ylabel("energy absorbed by the target (J)")
    ax.set_title("Absorbed energy ½ m (v_i² − v_r²)\nfilled: perforated, open: stopped, x: in contact at the end",
                 fontsize=9)
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    keep = [(h, lab) for h, lab in zip(handles, labels) if lab in {c.label for c in cells}]
    ax.legend(*zip(*keep), fontsize=8)
    return fig


# --------------------------------------------------------------------------- limits


def vbl_vs_plies(cells: list[CellResult]):
    """V_bl (error bars: its interval) with V0 and V100 against plies, and against areal
    density when every cell gives one; one series per projectile."""
    cells = [c for c in cells if c.plies is not None and _limit_velocity(c)[0] is not None]
    if len({c.plies for c in cells}) < 2:
        return None
    with_density = all(c.areal_density_kg_m2 is not None for c in cells)
    fig = figure(10.0 if with_density else 5.5, 4.0)
    axes = np.atleast_1d(fig.subplots(1, 2 if with_density else 1, sharey=True))
    for ax, what in zip(axes, ("plies", "areal_density_kg_m2")):
        for j, proj in enumerate(dict.fromkeys(c.projectile for c in cells)):
            series = sorted((c for c in cells if c.projectile == proj), key=lambda c: getattr(c, what))
            x = np.array([float(getattr(c, what)) for c in series])
            _limit_series(ax, x, series, proj or "V_bl", f"C{j % 10}")
        ax.set_xlabel("plies" if what == "plies" else "areal density (kg/m²)")
        ax.grid(alpha=0.3)
        ax.set_ylim(bottom=0)
    axes[0].set_ylabel("velocity (m/s)")
    axes[0].legend(fontsize=8)
    axes[0].xaxis.get_major_locator().set_params(integer=True)
    fig.suptitle("Ballistic limit against target (bars: V_bl interval; ▽ V0, △ V100)", fontsize=10)
    return fig


def interval_bars(v, intervals) -> np.ndarray:
    """(2, n) errorbar lengths below and above each value v (n,) m/s of its interval (lo, hi), m/s
    (None: no bar), never negative: a bootstrap interval pinned at V0 can sit a round-off above
    the fit's own value (103.9700000000213 against 103.97000000000001), which matplotlib refuses."""
    err = np.array([[v[i] - ci[0], ci[1] - v[i]] if ci else [0.0, 0.0] for i, ci in enumerate(intervals)],
                   dtype=float).reshape(-1, 2).T
    return np.maximum(err, 0.0)


def _limit_series(ax, x, series, label: str, colour: str) -> None:
    v = np.array([_limit_velocity(c)[0] for c in series], dtype=float)
    err = interval_bars(v, [_limit_velocity(c)[1] for c in series])
    ax.plot(x, v, "-o", color=colour, lw=1.5, label=f"{label}: V_bl")
    ax.errorbar(x, v, yerr=err, fmt="none", ecolor=colour, capsize=4)
    for key, marker in (("v0_m_s", "v"), ("v100_m_s", "^")):
        pts = [(xi, c.limits().get(key)) for xi, c in zip(x, series) if c.limits().get(key) is not None]
        if pts:
            ax.plot(*zip(*pts), marker, color=colour, mfc="white", ms=6, ls="none")


def vbl_per_projectile(cells: list[CellResult]):
    """V_bl per cell as bars, grouped by projectile, with the interval and the V0–V100 bracket."""
    cells = [c for c in cells if c.projectile is not None and _limit_velocity(c)[0] is not None]
    if len({c.projectile for c in cells}) < 2:
        return None
    shapes = list(dict.fromkeys(c.projectile.split()[0] for c in cells))
    colours = {s: f"C{i}" for i, s in enumerate(shapes)}
    fig = figure(max(5.0, 1.1 * len(cells) + 1.5), 4.2)
    ax = fig.subplots()
    for i, c in enumerate(cells):
        v, ci = _limit_velocity(c)
        ax.bar(i, v, 0.7, color=colours[c.projectile.split()[0]], alpha=0.85)
        if ci:
            ax.errorbar(i, v, yerr=[[v - ci[0]], [ci[1] - v]], fmt="none", ecolor="black", capsize=5)
        lim = c.limits()
        if lim.get("v0_m_s") is not None and lim.get("v100_m_s") is not None:
            ax.plot([i + 0.42] * 2, [lim["v0_m_s"], lim["v100_m_s"]], "-", color="#555555", lw=3,
                    solid_capstyle="butt")
        ax.text(i, v * 1.02 + (ci[1] - v if ci else 0), f"{v:.0f}", ha="center", va="bottom", fontsize=8)
    _cell_ticks(ax, [c.label for c in cells])
    ax.set_ylabel("ballistic limit V_bl (m/s)")
    top = max(max([_limit_velocity(c)[0], *(_limit_velocity(c)[1] or ()), c.limits().get("v100_m_s") or 0.0])
              for c in cells)
    ax.set_ylim(0, top * 1.15)
    ax.set_title("Ballistic limit per projectile (error bar: interval; grey bar: V0–V100)", fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    return fig


# --------------------------------------------------------------------------- per ply


def energy_per_ply(cells: list[CellResult]):
    """Energy absorbed per ply at V_bl, J: a stacked bar per cell, ply 1 (impact face) at the bottom."""
    data = [(c, [float(e) for e in c.limits()["energy_per_ply_J"]]) for c in cells
            if c.limits().get("energy_per_ply_J")]
    if not data:
        return None
    n_ply = max(len(e) for _, e in data)
    cmap = _ply_colours(n_ply)
    fig = figure(max(5.5, 1.0 * len(data) + 3.0), 4.4)
    ax = fig.subplots()
    for i, (c, energies) in enumerate(data):
        bottom = 0.0
        for k, e in enumerate(energies):
            ax.bar(i, e, 0.65, bottom=bottom, color=cmap[k], edgecolor="white", lw=0.5, label=f"ply {k + 1}")
            bottom += e
        ax.text(i, bottom, f"{bottom:.2f} J", ha="center", va="bottom", fontsize=8)
    _cell_ticks(ax, [c.label for c, _ in data])
    ax.set_ylabel("energy absorbed at V_bl (J)")
    ax.set_title("Energy absorbed per ply at the ballistic limit (ply 1: impact face)", fontsize=10)
    handles, labels = _unique_legend(ax)
    fig.legend(handles[::-1], labels[::-1], fontsize=7, loc="outside right upper")
    ax.grid(axis="y", alpha=0.3)
    return fig


def broken_yarns_per_ply(cells: list[CellResult]):
    """Broken yarns per ply at V_bl: grouped bars, a group per ply, a bar per cell."""
    data = [(c, [int(b) for b in c.limits()["broken_yarns_per_ply"]]) for c in cells
            if c.limits().get("broken_yarns_per_ply")]
    if not data:
        return None
    n_ply = max(len(b) for _, b in data)
    width = 0.8 / len(data)
    fig = figure(min(10.0, max(5.5, 0.25 * n_ply * len(data) + 2.5)), 4.0)
    ax = fig.subplots()
    for j, (c, broken) in enumerate(data):
        x = np.arange(1, len(broken) + 1) + (j - (len(data) - 1) / 2) * width
        ax.bar(x, broken, width, label=c.label, color=f"C{j % 10}")
    ax.set_xticks(range(1, n_ply + 1))
    ax.set_xlabel("ply (1: impact face)")
    ax.set_ylabel("broken yarns")
    ax.yaxis.get_major_locator().set_params(integer=True)
    ax.set_title("Broken yarns per ply at the ballistic limit", fontsize=10)
    ax.legend(fontsize=8, ncol=2 if len(data) > 4 else 1)
    ax.grid(axis="y", alpha=0.3)
    return fig


def _cell_ticks(ax, labels: list[str]) -> None:
    """One tick per cell; slanted when there are many."""
    many = len(labels) > 4
    ax.set_xticks(range(len(labels)), labels, rotation=20 if many else 0, ha="right" if many else "center")


def _ply_colours(n: int) -> list:
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    return [cmap(0.1 + 0.8 * k / max(1, n - 1)) for k in range(n)]


def _unique_legend(ax):
    handles, labels = ax.get_legend_handles_labels()
    seen = dict()
    for h, lab in zip(handles, labels):
        seen.setdefault(lab, h)
    return list(seen.values()), list(seen.keys())


# --------------------------------------------------------------------------- images


def damage_first_last(cells: list[CellResult]):
    """The first- and last-ply damage images of each cell at V_bl, side by side, a row per cell
    (one image across the row when a run wrote both plies into one picture)."""
    from matplotlib.image import imread

    rows = []
    for c in cells:
        images = c.limits().get("images") or {}
        paths = [images.get("first_ply"), images.get("last_ply")]
        paths = [p for p in paths if p and Path(p).is_file()]
        if paths:
            rows.append((c, list(dict.fromkeys(paths))))
    if not rows:
        return None
    pictures = [[imread(p) for p in paths] for _, paths in rows]
    width_in = 9.0  # a row: two pictures of 4.5 in, or one across; heights follow the pictures
    heights = [max(width_in / len(pics) * pic.shape[0] / pic.shape[1] for pic in pics) + 0.35 for pics in pictures]
    fig = figure(width_in, sum(heights))
    grid = fig.add_gridspec(len(rows), 2, height_ratios=heights)
    for r, ((c, paths), pics) in enumerate(zip(rows, pictures)):
        where = [grid[r, 0], grid[r, 1]] if len(paths) == 2 else [grid[r, :]]
        v = c.limits().get("v_at_limit_m_s")
        at = f" at {float(v):.0f} m/s" if v is not None else ""
        for spot, pic, side in zip(where, pics, ("first ply", "last ply")):
            ax = fig.add_subplot(spot)
            ax.imshow(pic)
            ax.set_axis_off()
            ax.set_title(f"{c.label}: {side}{at}" if len(paths) == 2 else f"{c.label}: first and last ply{at}",
                         fontsize=9, fontweight="bold")
    return fig
