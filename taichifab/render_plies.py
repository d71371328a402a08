"""Per-ply response plots of a run, from its history (matplotlib, Agg): the source's figures of
energy transitions, impact-point deflection and transverse wave front, for any run.

- ``energy_per_ply.png``: the projectile's kinetic energy and each ply's kinetic and internal
  energy against time (one figure, plies by colour);
- ``deflection_per_ply.png``: the out-of-plane displacement of each ply's shot-line node against
  time (frozen once it erodes: the node is debris then);
- ``wave_front.png``: each ply's transverse wave front (the farthest its deflection reaches 5 %
  of its largest; probes.wave_front_probe) against time, with its mean speed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _figure(width_in: float, height_in: float):
    from .render3d_figures import _figure as figure_px

    return figure_px(width_in * 100.0, height_in * 100.0)


def _save(fig, path: Path) -> Path:
    from .render3d_figures import _save as save

    return save(fig, Path(path), dpi=120)


def _title(result) -> str:
    s = result.summary
    return (f"{result.loaded.scene.name}: {s['impact_velocity_m_s']:.0f} m/s -> {s['residual_velocity_m_s']:.0f} m/s, "
            f"{s['outcome'].replace('_', ' ')}")


def _plies(history) -> int:
    return sum(1 for k in history if k.startswith("energy/ply_") and k.endswith("/kinetic_J"))


def energy_per_ply(result, path) -> Path:
    """Two panels over one time axis: the projectile's kinetic energy (top), and each ply's kinetic
    (solid) and internal (dashed; hourglass included) energy (bottom), J: the plies hold a few per
    cent of what the projectile brings, so one scale would hide them."""
    h = result.history
    t = h["time_s"] * 1e6
    n = _plies(h)
    fig = _figure(10, 7.2)
    top, bottom = fig.subplots(2, 1, sharex=True, gridspec_kw=dict(height_ratios=[1, 2]))
    top.plot(t, h["energy/projectile/kinetic_J"], color="black", lw=2.2, label="projectile kinetic")
    top.set_ylabel("projectile (J)", fontsize=12)
    top.grid(alpha=0.3)
    top.legend(fontsize=9)
    colours = _ply_colours(n)
    for k in range(n):
        bottom.plot(t, h[f"energy/ply_{k + 1}/kinetic_J"], color=colours[k], lw=1.6, label=f"ply {k + 1} kinetic")
        bottom.plot(t, h[f"energy/ply_{k + 1}/internal_J"] + h[f"energy/ply_{k + 1}/hourglass_J"], color=colours[k],
                    lw=1.6, ls="--", label=f"ply {k + 1} internal")
    bottom.set_xlabel("time (us)", fontsize=12)
    bottom.set_ylabel("each ply (J)", fontsize=12)
    bottom.legend(fontsize=9, ncol=2 if n < 6 else 3)
    bottom.grid(alpha=0.3)
    top.set_title(f"{_title(result)}\nenergy transitions per ply (ply 1 = impact side)", fontsize=11)
    fig.tight_layout()
    return _save(fig, path)


def deflection_per_ply(result, path) -> Path:
    """Each ply's shot-line deflection, mm, against time."""
    return _line_per_ply(result, path, "impact_point/ply_{k}/displacement_m", lambda k, r: f"ply {k}",
                         "out-of-plane displacement on the shot line (mm)",
                         "impact-point deflection per ply (frozen once the node's elements erode)")


def wave_front(result, path) -> Path:
    """Each ply's transverse wave front, mm from the shot line, against time, with its mean front
    speed (:func:`front_speed_m_s`) in the legend."""
    def label(k, r_mm):
        speed = front_speed_m_s(result.history["time_s"], r_mm * 1e-3)
        return f"ply {k}" + (f" ({speed:.0f} m/s)" if np.isfinite(speed) else "")

    return _line_per_ply(result, path, "wave_front/ply_{k}/radius_m", label,
                         "transverse wave front, distance from the shot line (mm)",
                         "transverse wave front per ply (deflection above 5 % of the ply's largest)",
                         legend_title="ply (mean front speed)")


def _line_per_ply(result, path, series: str, label, ylabel: str, subtitle: str, legend_title=None) -> Path:
    """One line a ply of the history series ``series`` (its name with {k} for the ply, m, drawn in
    mm) against time, us; label(k, values_mm) names each line."""
    h = result.history
    t = h["time_s"] * 1e6
    n = _plies(h)
    fig = _figure(10, 5.2)
    ax = fig.subplots()
    colours = _ply_colours(n)
    for k in range(n):
        values = h[series.format(k=k + 1)] * 1e3
        ax.plot(t, values, color=colours[k], lw=1.6, label=label(k + 1, values))
    ax.set_xlabel("time (us)", fontsize=12)
    ax.set_ylabel(ylabel, fontsize=12)
    ax.legend(fontsize=9, ncol=2 if n < 6 else 3, title=legend_title)
    ax.grid(alpha=0.3)
    ax.set_title(f"{_title(result)}\n{subtitle}", fontsize=11)
    fig.tight_layout()
    return _save(fig, path)


def front_speed_m_s(time_s: np.ndarray, radius_m: np.ndarray) -> float:
    """The mean speed of a wave front, m/s: a straight line through the samples whose radius lies
    between 20 % and 80 % of the largest (before the front meets the clamp); NaN with fewer than 3."""
    r = np.asarray(radius_m, float)
    if r.size == 0 or r.max() <= 0.0:
        return float("nan")
    first = int(np.argmax(r >= 0.8 * r.max()))
    sel = np.flatnonzero((r >= 0.2 * r.max()) & (np.arange(r.size) <= first))
    if sel.size < 3:
        return float("nan")
    return float(np.polyfit(np.asarray(time_s, float)[sel], r[sel], 1)[0])


def _ply_colours(n: int) -> list:
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    return [cmap(0.85 * k / max(n - 1, 1)) for k in range(n)]


def write_ply_plots(out_dir, result) -> list[Path]:
    """The three figures of the module into out_dir."""
    out = Path(out_dir)
    return [energy_per_ply(result, out / "energy_per_ply.png"), deflection_per_ply(result, out / "deflection_per_ply.png"),
            wave_front(result, out / "wave_front.png")]
