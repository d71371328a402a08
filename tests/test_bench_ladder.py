"""taichifab bench: the ladder's rungs, errors against the finest rung, the Pareto front, and the
report, end to end on a tiny macro ply."""

import json
import math

import pytest

from taichifab.cli import main
from taichifab.config import load_config
from taichifab.errors import ConfigError
from taichifab.ladder.ladder import RungResult, measure_errors
from taichifab.ladder.report import markdown
from taichifab.ladder.spec import Ladder, Rung, default_ladder, ladder_from_options, parse_rung

from conftest import TINY

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_rungs_parse_and_bad_ones_name_the_option():
    assert parse_rung("fine:target.element_size_mm=0.25,solver.precision=f64") == Rung(
        "fine", ("target.element_size_mm=0.25", "solver.precision=f64"))
    assert parse_rung("as is:") == Rung("as is", ())
    for bad in ("no colon", ":x=1", "r:novalue"):
        with pytest.raises(ConfigError, match="--rung"):
            parse_rung(bad)
    with pytest.raises(ConfigError, match="--rung"):
        Ladder((Rung("a"), Rung("a")), "a")
    with pytest.raises(ConfigError, match="--reference"):
        Ladder((Rung("a"),), "b")


def test_default_ladders_end_on_their_finest_rung():
    macro = default_ladder(load_config(None).scene)
    assert macro.reference == "0.25 mm" == macro.rungs[-1].name
    yarn = default_ladder(load_config("configs/rabb_2ply.yaml").scene)  # an elastic FSP
    names = [r.name for r in yarn.rungs]
    assert yarn.reference == "6x7" and "2x3 one-point" in names and "2x3 rigid mesh" in names
    assert "2x3 rigid mesh" not in [r.name for r in default_ladder(load_config("configs/yu_single_ply.yaml").scene).rungs]
    # the contact's own knobs; edge contact only where the projectile has edges (the FSP, not the analytic sphere)
    assert {"2x3 contact step 0.2", "2x3 damping 0.1", "2x3 edge contact"} <= set(names)
    assert "2x3 edge contact" not in [r.name for r in default_ladder(load_config("configs/yu_single_ply.yaml").scene).rungs]
    chosen = ladder_from_options(load_config(None).scene, ["a:target.element_size_mm=1", "b:"], None)
    assert chosen.reference == "b"


def test_a_scene_bench_block_is_its_ladder_and_leaves_the_run_keys_alone(tmp_path):
    from taichifab.studies.api import RunRequest

    text = (tmp_path / "s.yaml")
    base = (ROOT / "configs" / "yu_single_ply.yaml").read_text()
    text.write_text(base + "bench:\n  rungs:\n    - {name: coarse, set: {target.meso.elements_across: 2}}\n"
                           "    - {name: fine, set: {target.meso.elements_across: 4, solver.precision: f64}}\n"
                           "  velocity_m_s: 100\n")
    scene = load_config(text).scene
    ladder = ladder_from_options(scene, None, None)
    assert [r.name for r in ladder.rungs] == ["coarse", "fine"] and ladder.reference == "fine"
    assert ladder.rungs[1].overrides == ("target.meso.elements_across=4", "solver.precision=f64")
    assert ladder_from_options(scene, ["x:"], None).reference == "x"  # --rung wins
    # the block is not physics: the runs of the scene keep their store keys
    assert RunRequest(str(text), (), 100.0).key() == RunRequest(str(ROOT / "configs" / "yu_single_ply.yaml"), (),
                                                                  100.0).key()
    with pytest.raises(ConfigError, match="bench.rungs"):
        load_config(text, ["bench.rungs=[]"])


def _result(name, wall, residual, perforated=True, energy=1.0):
    return RungResult(name, (), "perforated" if perforated else "rebounded", perforated, residual, 0.01, 1e-4, energy,
                      0, [], wall, 100, 1000, 1e6)


def test_errors_against_the_finest_rung_and_the_pareto_front():
    rs = [_result("coarse", 1.0, 110.0, energy=2.0), _result("slow and bad", 5.0, 120.0),
          _result("mid", 3.0, 101.0), _result("finest", 10.0, 100.0, energy=1.0)]
    measure_errors(rs, "finest")
    by = {r.rung: r for r in rs}
    assert by["coarse"].error == pytest.approx(0.10) and by["coarse"].error_abs == pytest.approx(10.0)
    assert by["coarse"].energy_error == pytest.approx(1.0)
    assert by["finest"].error == 0.0
    assert [r.rung for r in rs if r.pareto] == ["coarse", "mid", "finest"]  # "slow and bad" is dominated by "mid"
    text = markdown(rs, dict(scene="s", velocity_m_s=300.0, reference="finest"))
    assert "`mid` is 1.0% off `finest` at 0.3 of its time." in text
    # a stopping finest rung: the peak deflection is compared instead
    rs = [_result("a", 1.0, -10.0, perforated=False), _result("b", 2.0, -20.0, perforated=False)]
    rs[0].max_deflection_m = 0.011
    measure_errors(rs, "b")
    assert rs[0].compared == "max_deflection_m" and rs[0].error == pytest.approx(0.1)
    assert math.isfinite(rs[1].error)


def test_bench_runs_a_ladder_and_writes_the_report(tmp_path, capsys):
    out = tmp_path / "bench"
    args = ["bench", "--quiet", "--out", str(out), "--velocity", "300", "--workers", "1", "--threads", "1",
            "--rung", "coarse:target.element_size_mm=1.0", "--rung", "fine:target.element_size_mm=0.5"]
    assert main(args + [a for o in TINY for a in ("--set", o)]) == 0
    assert {p.name for p in out.iterdir()} >= {"bench.csv", "bench.json", "bench.md", "bench.png", "runs"}
    data = json.loads((out / "bench.json").read_text())
    assert [r["rung"] for r in data["rungs"]] == ["coarse", "fine"] and data["reference"] == "fine"
    fine = data["rungs"][1]
    assert fine["error"] == 0.0 and fine["element_count"] > data["rungs"][0]["element_count"]
    assert "Accuracy/cost ladder" in capsys.readouterr().out
    # a second call reruns nothing: both rungs come from the store
    assert main(args + [a for o in TINY for a in ("--set", o)]) == 0
    assert json.loads((out / "bench.json").read_text())["rungs"][0]["wall_time_s"] == data["rungs"][0]["wall_time_s"]


def test_a_rung_with_a_bad_key_is_refused_before_anything_runs(tmp_path, capsys):
    status = main(["bench", "--out", str(tmp_path / "b"), "--rung", "x:target.element_size_m=1"])
    assert status == 2
    assert "--rung x: target.element_size_m" in capsys.readouterr().err
    assert not (tmp_path / "b").exists()
