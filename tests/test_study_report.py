"""The study report from synthetic cells: the files, the CSV columns and numbers, the plots."""

import csv
from pathlib import Path

import numpy as np
import pytest

from taichifab.studies.report import LIMIT_COLUMNS, RUN_COLUMNS, CellResult, write_report
from taichifab.studies.recht_ipson import residual_velocity as recht_ipson

MASS_KG = 1.1e-3


def damage_png(path: Path, seed: int) -> str:
    """A small stand-in damage picture."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3, 3))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.imshow(np.random.default_rng(seed).random((20, 20)), cmap="magma")
    ax.set_title(path.stem)
    fig.savefig(path, dpi=60)
    return str(path)


def synthetic_cell(label, plies, projectile, v_bl, p, folder: Path, velocities=None, seed=0, images=True):
    """A cell whose runs lie on a known Recht–Ipson curve, with a limit row as the engine writes it."""
    velocities = velocities or [0.8 * v_bl, 0.95 * v_bl, 1.05 * v_bl, 1.2 * v_bl, 1.5 * v_bl]
    runs = []
    for v in velocities:
        vr = float(recht_ipson(v, v_bl, p)) if v > v_bl else -0.05 * v
        runs.append(dict(impact_velocity_m_s=v, residual_velocity_m_s=vr, perforated=v > v_bl,
                         outcome="perforated" if v > v_bl else "rebounded", projectile_mass_kg=MASS_KG,
                         wall_time_s=10.0 + v / 100, broken_yarns_per_ply=[3] * plies, eroded_per_ply=[20] * plies,
                         energy_balance_error=0.01, result=f"/runs/{label}/{v:g}/result.h5", role="bracket",
                         damage_per_ply=[dict(broken_slipped=2, broken=1, pulled_out=0, slipped=4, damaged=1,
                                              elastic=40 + k) for k in range(plies)]))
    e = 0.5 * MASS_KG * v_bl ** 2
    weights = np.linspace(2.0, 1.0, plies)
    limit = dict(v0_m_s=0.95 * v_bl, v100_m_s=1.05 * v_bl, v_bl_m_s=v_bl, v_bl_ci_m_s=[0.97 * v_bl, 1.03 * v_bl],
                 p=p, p_ci=[p - 0.3, p + 0.3], a=1.0, v_at_limit_m_s=1.0 * v_bl,
                 energy_per_ply_J=list(e * weights / weights.sum()),
                 broken_yarns_per_ply=[max(0, plies - k) for k in range(plies)])
    if images:
        limit["images"] = {"first_ply": damage_png(folder / f"{label}_first.png".replace(" ", "_"), seed),
                           "last_ply": damage_png(folder / f"{label}_last.png".replace(" ", "_"), seed + 1)}
    return CellResult(label, runs, limit, plies, plies * 0.18, projectile, {"configs": f"plies_{plies}.yaml"}, "limit")


def ply_count_cells(folder: Path):
    return [synthetic_cell(f"{n} plies", n, "fsp .22", 180 + 35 * n, 2.0 + 0.1 * n, folder, seed=n)
            for n in (3, 5, 7, 10)]


def projectile_cells(folder: Path):
    cells = []
    limits = [("rcc", ".22", 420), ("rcc", ".30", 390), ("conical", ".22", 300), ("conical", ".30", 340),
              ("spherical", ".22", 380), ("spherical", ".30", 360)]
    for i, (shape, cal, v) in enumerate(limits):
        c = synthetic_cell(f"{shape} {cal}", 10, f"{shape} {cal}", v, 2.2, folder, seed=10 + i)
        c.values = {"projectile": {"shape": shape}, "projectile.caliber": cal}
        cells.append(c)
    return cells


def _read(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_report_files_columns_and_numbers_match_the_input(tmp_path):
    cells = ply_count_cells(tmp_path)
    written = write_report(tmp_path / "report", cells, title="Ply count", description="synthetic")
    folder = tmp_path / "report"
    for name in ("study.csv", "limits.csv", "report.md", "residual_vs_impact.png", "dissipated_energy.png",
                 "vbl_vs_plies.png", "energy_per_ply.png", "broken_yarns_per_ply.png", "damage_first_last.png"):
        assert (folder / name).is_file() and Path(written[name]) == folder / name, name
    assert "vbl_per_projectile.png" not in written  # one projectile: no bars
    assert not list(folder.glob(".*tmp*"))  # atomic writes leave nothing behind

    runs = _read(folder / "study.csv")
    assert list(runs[0]) == RUN_COLUMNS and len(runs) == sum(len(c.runs) for c in cells)
    first = sorted(cells[0].runs, key=lambda r: r["impact_velocity_m_s"])
    for row, run in zip(runs, first):
        assert row["cell"] == "3 plies"
        assert float(row["impact_velocity_m_s"]) == run["impact_velocity_m_s"]
        assert float(row["residual_velocity_m_s"]) == run["residual_velocity_m_s"]  # full precision
        assert row["perforated"] == str(run["perforated"]).lower()
        vi, vr = run["impact_velocity_m_s"], run["residual_velocity_m_s"]
        assert float(row["dissipated_energy_J"]) == pytest.approx(0.5 * MASS_KG * (vi ** 2 - vr ** 2))
        assert float(row["nrv"]) == pytest.approx((vi - max(vr, 0)) / vi)
        assert row["broken_yarns_per_ply"] == "3;3;3" and row["broken_yarns"] == "9"
        assert row["mechanisms_per_ply"] == "3/0/4/1/40; 3/0/4/1/41; 3/0/4/1/42"  # broken/pulled out/slipped/...

    limits = _read(folder / "limits.csv")
    assert list(limits[0]) == LIMIT_COLUMNS + ["axes.configs"] and len(limits) == 4
    for row, c in zip(limits, cells):
        lim = c.limit
        assert row["cell"] == c.label and int(row["plies"]) == c.plies
        assert float(row["v_bl_m_s"]) == lim["v_bl_m_s"] and float(row["p"]) == lim["p"]
        assert [float(row["v_bl_lo_m_s"]), float(row["v_bl_hi_m_s"])] == lim["v_bl_ci_m_s"]
        assert float(row["v50_m_s"]) == pytest.approx(0.5 * (lim["v0_m_s"] + lim["v100_m_s"]))
        assert int(row["runs"]) == len(c.runs)
        assert float(row["wall_time_s"]) == pytest.approx(sum(r["wall_time_s"] for r in c.runs))
        assert [float(x) for x in row["energy_per_ply_J"].split(";")] == lim["energy_per_ply_J"]
        assert row["first_ply_image"] == lim["images"]["first_ply"] and row["axes.configs"] == c.values["configs"]

    md = (folder / "report.md").read_text()
    assert md.startswith("# Ply count") and "](residual_vs_impact.png)" in md and "](limits.csv)" in md
    assert f"| 3 plies | 3 | fsp .22 | {cells[0].limit['v0_m_s']:.1f} |" in md
    assert "](../3_plies_first.png)" in md  # images linked relative to the report folder
    assert "| 3/0/4/1/40; 3/0/4/1/41; 3/0/4/1/42 |" in md  # the runs table's mechanisms column


def test_projectile_bars_and_a_velocity_list_study_without_limits(tmp_path):
    written = write_report(tmp_path / "proj", projectile_cells(tmp_path))
    assert "vbl_per_projectile.png" in written and "vbl_vs_plies.png" not in written  # all ten plies
    rows = _read(tmp_path / "proj" / "limits.csv")
    assert rows[2]["projectile"] == "conical .22" and rows[2]["axes.projectile.caliber"] == ".22"
    assert rows[2]["axes.projectile"] == '{"shape": "conical"}'
    assert rows[2]["projectile"] and rows[2]["projectile"] in (tmp_path / "proj" / "report.md").read_text()

    sweep = synthetic_cell("multiscale", 1, "sphere", 85.0, 2.0, tmp_path, velocities=[38, 60, 83, 100, 147, 200],
                           images=False)
    sweep.limit, sweep.compute = None, "velocities"
    written = write_report(tmp_path / "sweep", [sweep])
    assert set(written) == {"study.csv", "limits.csv", "report.md", "residual_vs_impact.png", "dissipated_energy.png"}
    (row,) = _read(tmp_path / "sweep" / "limits.csv")
    assert row["v_bl_m_s"] == "" and row["runs"] == "6" and row["compute"] == "velocities"


def test_a_cell_without_a_fit_draws_its_bracket_and_no_curve(tmp_path):
    c = synthetic_cell("bracket only", 3, "fsp .22", 300.0, 2.0, tmp_path, images=False)
    for key in ("p", "p_ci", "v_bl_m_s", "v_bl_ci_m_s"):
        c.limit.pop(key)
    written = write_report(tmp_path / "r", [c])
    (row,) = _read(tmp_path / "r" / "limits.csv")
    assert row["p"] == "" and float(row["v50_m_s"]) == pytest.approx(300.0)
    assert "residual_vs_impact.png" in written


def test_a_run_still_in_contact_at_the_end_is_neither_perforated_nor_stopped():
    from taichifab.studies.report_plots import _outcome_masks

    runs = [dict(perforated=True, outcome="perforated"), dict(perforated=False, outcome="rebounded"),
            dict(perforated=False, outcome="resting"), dict(perforated=False, outcome="in_contact_at_end")]
    perf, stopped, undecided = _outcome_masks(runs)
    assert perf.tolist() == [True, False, False, False] and stopped.tolist() == [False, True, True, False]
    assert undecided.tolist() == [False, False, False, True]


def test_interval_bars_are_never_negative_when_the_interval_is_pinned_at_the_value():
    import numpy as np

    from taichifab.studies.report_plots import interval_bars

    v = np.array([103.97000000000001, 100.0, 150.0])
    bars = interval_bars(v, [(103.9700000000213, 108.4870210427279), None, (140.0, 155.0)])
    assert bars.shape == (2, 3) and np.all(bars >= 0.0)
    assert bars[0, 0] == 0.0 and abs(bars[1, 0] - 4.517021) < 1e-5
    assert np.allclose(bars[:, 1], 0.0) and np.allclose(bars[:, 2], [10.0, 5.0])
