"""A scene's velocity list: one run (one process) per velocity, a table, resumable; scene checks.

``taichifab run CONFIG`` on a scene with ``projectile.velocities_m_s`` runs
``python -m taichifab run`` once per velocity into ``OUT/v_<velocity>/`` and writes
``OUT/velocities.csv`` (impact vs residual velocity, dissipated energy ½ m (v_i² − v_r²),
outcome, wall time). A velocity whose folder already holds a complete result.h5 of the same
scene (same config hash) is not run again, so an interrupted list resumes where it stopped.
``--check`` evaluates the scene's ``checks:`` on every run's summary.
"""

from __future__ import annotations

import csv
import json
import operator
import subprocess
import sys
from pathlib import Path

OPS = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge, "==": operator.eq,
       "!=": operator.ne}


def energy_lost_J(summary: dict) -> float:
    """½ m (v_i² − v_r²), J: the kinetic energy the projectile lost (what the target took), from a
    run summary (projectile_mass_kg kg; impact and residual velocity m/s; NaN without the mass)."""
    m = float(summary.get("projectile_mass_kg", float("nan")))
    vi, vr = float(summary["impact_velocity_m_s"]), float(summary["residual_velocity_m_s"])
    return 0.5 * m * (vi * vi - vr * vr)


def check_quantities(summary: dict) -> dict:
    """The quantities scene checks may name, from a run summary (or a result file's attributes)."""
    vr = float(summary["residual_velocity_m_s"])
    broken = summary.get("broken_yarns_per_ply") or []
    eroded = summary.get("eroded_per_ply") or []
    return dict(residual_velocity_m_s=vr, perforated=bool(summary["perforated"]), outcome=str(summary["outcome"]),
                max_deflection_m=float(summary["max_deflection_m"]),
                energy_balance_error=float(summary["energy_balance_error"]),
                broken_yarns=int(sum(broken)), eroded_elements=int(sum(eroded)),
                dissipated_energy_J=energy_lost_J(summary))


def evaluate_checks(checks, summary: dict) -> list[tuple[str, bool, str]]:
    """(name, passed, detail) of each check that applies to this run's impact velocity."""
    values = check_quantities(summary)
    vi = float(summary["impact_velocity_m_s"])
    out = []
    for c in checks:
        if c.velocity_m_s is not None and abs(c.velocity_m_s - vi) > 1e-6:
            continue
        got = values[c.quantity]
        target = c.value
        if isinstance(got, bool):
            target = bool(target) if not isinstance(target, str) else target.lower() == "true"
        elif isinstance(got, float):
            target = float(target)
        passed = bool(OPS[c.op](got, target))
        out.append((c.name, passed, f"{c.quantity} = {got!r} {c.op} {target!r} at {vi:g} m/s"))
    return out


def run_velocity_list(loaded, config: str | None, overrides: list[str], out: Path, quiet: bool,
                      arch: str | None, no_images: bool) -> list[dict]:
    """Run every velocity of the list in its own process; return the summaries in list order."""
    from .io import read_summary

    velocities = loaded.scene.projectile.velocities_m_s
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for v in velocities:
        folder = out / f"v_{v:g}"
        run_overrides = overrides + [f"projectile.velocity_m_s={v}", "projectile.velocities_m_s=null"]
        done = folder / "result.h5"
        expected_hash = _hash_of(config, run_overrides)
        if done.exists() and read_summary(done).get("config_hash") == expected_hash:
            summary = _summary_from_file(done)
            print(f"  {v:g} m/s: already done ({done})")
        else:
            cmd = [sys.executable, "-m", "taichifab", "run"] + ([config] if config else [])
            for item in run_overrides:
                cmd += ["--set", item]
            cmd += ["--out", str(folder), "--json", "--quiet"]
            if arch:
                cmd += ["--arch", arch]
            if no_images:
                cmd += ["--no-images"]
            proc = subprocess.run(cmd, capture_output=True, text=True)
            if proc.returncode != 0:
                raise _failed(v, proc, folder, len(rows), out)
            summary = json.loads(proc.stdout.strip().splitlines()[-1])
            if not quiet:
                print(f"  {v:g} m/s -> {summary['residual_velocity_m_s']:.1f} m/s, {summary['outcome']}")
        rows.append(summary)
    _write_table(out / "velocities.csv", rows)
    return rows


def _failed(v: float, proc, folder: Path, done: int, out: Path):
    """The documented error of a failed run of the list: its own message and exit status; its
    stderr kept in ``folder/stderr.txt``; the runs before it stay done (a rerun resumes)."""
    from .errors import RunFailedError

    folder.mkdir(parents=True, exist_ok=True)
    (folder / "stderr.txt").write_text(proc.stderr)
    lines = [ln for ln in proc.stderr.strip().splitlines() if ln.strip()]
    said = [ln for ln in lines if ln.startswith("taichifab:")]
    detail = "\n".join(lines[lines.index(said[-1]):]) if said else (lines[-1] if lines else "no message")
    if detail.startswith("taichifab: "):
        detail = detail[len("taichifab: "):]
    return RunFailedError(f"the run at {v:g} m/s failed (exit {proc.returncode}): {detail}\n"
                          f"  its stderr: {folder / 'stderr.txt'}; {done} run(s) before it are done in {out}, "
                          "and running the list again resumes after them", proc.returncode)


def _hash_of(config, overrides) -> str:
    from .config import load_config

    return load_config(config, overrides).config_hash


def _summary_from_file(path: Path) -> dict:
    import h5py
    import numpy as np

    from .io import read_summary

    s = read_summary(path)
    with h5py.File(path, "r") as h5:
        plies = [k for k in h5["damage"] if k.startswith("ply_")]
        s["eroded_per_ply"] = [int(h5["damage"][k].attrs["eroded_count"]) for k in sorted(plies)]
        s["broken_yarns_per_ply"] = [int(h5["damage"][k].attrs.get("broken_yarns", 0)) for k in sorted(plies)]
    s["perforated"] = bool(np.asarray(s["perforated"]))
    return s


def _write_table(path: Path, rows: list[dict]) -> None:
    tmp = path.with_suffix(".partial.csv")
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["impact_velocity_m_s", "residual_velocity_m_s", "perforated", "outcome",
                    "dissipated_energy_J", "broken_yarns", "wall_time_s"])
        for s in rows:
            q = check_quantities(s)
            w.writerow([f"{float(s['impact_velocity_m_s']):g}", f"{q['residual_velocity_m_s']:.2f}", q["perforated"],
                        q["outcome"], f"{q['dissipated_energy_J']:.5g}", q["broken_yarns"],
                        f"{float(s['wall_time_s']):.1f}"])
    tmp.replace(path)
