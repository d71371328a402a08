"""The files of one ballistic limit: ``limit.json`` (the report), ``limit.csv`` (one row per run)
and ``limit.png`` (residual vs impact velocity, the Recht-Ipson curve and its bootstrap band,
V0 and V100 marked). Each is written under a temporary name and renamed when complete.
"""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path

import numpy as np

from ..velocity_list import energy_lost_J
from .report import write_text


def report_dict(report) -> dict:
    """The :class:`~taichifab.studies.ballistic_limit.LimitReport` as JSON values."""
    from .. import __version__

    s = report.search
    near = report.nearest
    return dict(
        scene=report.scene, config=report.config, overrides=report.overrides, arch=report.arch,
        taichifab_version=__version__,
        v0_m_s=s.v0_m_s, v100_m_s=s.v100_m_s, width_m_s=s.width_m_s, tol_m_s=s.tol_m_s, converged=s.converged,
        monotone=s.monotone, mixed_zone_m_s=list(s.mixed_zone_m_s) if s.mixed_zone_m_s else None,
        v_bl_m_s=report.v_bl_m_s, v_bl_from="recht_ipson" if report.fit else "bracket_middle",
        recht_ipson=report.fit.as_dict() if report.fit else None, fit_note=report.fit_note,
        runs=s.runs, rounds=[dict(kind=r.kind, velocities_m_s=r.velocities_m_s, v0_m_s=r.v0_m_s,
                                  v100_m_s=r.v100_m_s) for r in s.rounds],
        search_wall_time_s=s.wall_time_s, wall_time_s=report.wall_time_s, runs_time_loop_s=runs_time_loop_s(report),
        first_guess_m_s=report.guess_m_s,
        at_limit=dict(impact_velocity_m_s=float(near["impact_velocity_m_s"]),
                      residual_velocity_m_s=float(near["residual_velocity_m_s"]), outcome=near["outcome"],
                      ply_energy_J=report.ply_energy_J, eroded_J=report.eroded_J, friction_J=report.friction_J,
                      projectile_energy_lost_J=energy_lost_J(near), broken_yarns_per_ply=report.broken_yarns_per_ply,
                      damage_per_ply=near.get("damage_per_ply"),
                      images=report.images, result=near.get("result")),
        notes=report.notes)


def runs_time_loop_s(report) -> float:
    """The runs' time loops added up (their summaries' wall_time_s), s: the compute a limit cost,
    also when this call read every run from the store (then ``wall_time_s`` is seconds)."""
    return float(sum(float(o.summary.get("wall_time_s", 0.0)) for o in report.search.outcomes))


def write_limit_files(report, folder: str | Path) -> list[Path]:
    """Write limit.json, limit.csv and limit.png into ``folder``; returns their paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    data = report_dict(report)
    write_text(folder / "limit.json", json.dumps(data, indent=1, default=_json_default))
    write_limit_csv(report, folder / "limit.csv")
    plot_limit(report, folder / "limit.png")
    return [folder / "limit.json", folder / "limit.csv", folder / "limit.png"]


def _json_default(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def write_limit_csv(report, path: Path) -> None:
    """One row per run, in the order run: its round, velocities, outcome, energy, folder."""
    round_of = {}
    for i, r in enumerate(report.search.rounds, start=1):
        for v in r.velocities_m_s:
            round_of.setdefault(round(v, 2), (i, r.kind))
    tmp = path.with_name(f".{path.name}.partial")
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["run", "round", "kind", "impact_velocity_m_s", "residual_velocity_m_s", "perforated", "outcome",
                    "projectile_energy_lost_J", "broken_yarns", "wall_time_s", "result"])
        for n, o in enumerate(report.search.outcomes, start=1):
            s = o.summary
            i, kind = round_of.get(round(o.velocity_m_s, 2), ("", ""))
            broken = s.get("broken_yarns_per_ply")
            w.writerow([n, i, kind, f"{o.velocity_m_s:g}", f"{o.residual_velocity_m_s:.2f}", o.perforated,
                        s.get("outcome", ""), f"{energy_lost_J(s):.5g}", "" if broken is None else int(sum(broken)),
                        f"{float(s.get('wall_time_s', math.nan)):.1f}", s.get("result", "")])
    os.replace(tmp, path)


def plot_limit(report, path: Path) -> Path:
    """Residual vs impact velocity: the runs, the Recht-Ipson curve and band, V0 and V100."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s, fit = report.search, report.fit
    vi = np.array([o.velocity_m_s for o in s.outcomes])
    vr = np.array([o.residual_velocity_m_s for o in s.outcomes])
    perf = np.array([o.perforated for o in s.outcomes])
    fig, ax = plt.subplots(figsize=(9.6, 4.6))
    top = max(vi.max() * 1.08, 1.0)
    left = 10.0 * math.floor(0.75 * vi.min() / 10.0)
    ax.plot([left, top], [left, top], color="0.8", lw=0.8, ls=":", label="no target ($v_r = v_i$)")
    if fit is not None:
        v = np.linspace(max(fit.v_bl_m_s * 0.9, left), top, 400)
        lo, hi = fit.band(v)
        ax.fill_between(v, lo, hi, color="tab:blue", alpha=0.2, lw=0,
                        label=f"bootstrap {fit.confidence * 100:.0f}% band")
        ax.plot(v, fit.predict(v), color="tab:blue", lw=1.6,
                label=f"Recht-Ipson: $V_{{bl}}$ = {fit.v_bl_m_s:.1f} m/s "
                      f"[{fit.v_bl_ci_m_s[0]:.1f}, {fit.v_bl_ci_m_s[1]:.1f}], p = {fit.p:.2f}"
                      + (f", a = {fit.a:.2f}" if fit.a_free else ""))
    ax.scatter(vi[perf], vr[perf], color="tab:red", zorder=3, s=28, label="perforated")
    undecided = np.array([o.summary.get("outcome") == "in_contact_at_end" for o in s.outcomes], dtype=bool)
    stopped = ~perf & ~undecided
    ax.scatter(vi[stopped], np.zeros(stopped.sum()), color="k", marker="x", zorder=3, s=34,
               label="stopped (residual shown as 0)")
    if undecided.any():  # counted as not perforated, but still moving in at the end: shown at that speed
        ax.scatter(vi[undecided], vr[undecided], facecolors="none", edgecolors="k", marker="o", zorder=3, s=34,
                   label="undecided at the end time (counted\nnot perforated; its speed then)")
    for v, name, colour, side in ((s.v0_m_s, "V0", "0.3", "right"), (s.v100_m_s, "V100", "tab:red", "left")):
        if v is not None:  # V0's label left of its line, V100's right of it: they may be close
            ax.axvline(v, color=colour, lw=0.9, ls="--")
            ax.annotate(f" {name} {v:.1f} ", (v, 0.97), xycoords=("data", "axes fraction"), rotation=90,
                        va="top", ha=side, fontsize=8, color=colour)
    if s.mixed_zone_m_s:
        ax.axvspan(*sorted(s.mixed_zone_m_s), color="orange", alpha=0.25, label="mixed results")
    ax.set_xlim(left, top)
    ax.set_ylim(bottom=min(0.0, float(vr[perf].min()) if perf.any() else 0.0) - 0.02 * top, top=top)
    ax.set_xlabel("impact velocity, m/s")
    ax.set_ylabel("residual velocity, m/s")
    spread = (f"V100 - V0 = {s.width_m_s:.1f} m/s" if s.monotone else
              f"mixed results {min(s.mixed_zone_m_s):.1f}-{max(s.mixed_zone_m_s):.1f} m/s")
    ax.set_title(f"{report.scene}: ballistic limit, {s.runs} runs, {spread}", fontsize=10)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    tmp = path.with_name(f".{path.stem}.partial.png")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    os.replace(tmp, path)
    return path
