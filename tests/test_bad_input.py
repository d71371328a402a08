"""Bad input found by trying what a user would (issue 15, part 3): keys the model does not read,
a fixed step above the stable one, an output folder that cannot be written, a failed run inside
a velocity list."""

from pathlib import Path

import pytest

from taichifab import simulator
from taichifab.cli import main
from taichifab.config import load_config
from taichifab.config.usage import unread_keys, unread_notes
from taichifab.errors import SimulationError

from conftest import TINY, tiny_scene

ROOT = Path(__file__).resolve().parents[1]


def _unread(config, *overrides):
    return [k for k, _ in unread_keys(load_config(config, list(overrides)).scene)]


def test_keys_the_chosen_model_does_not_read_are_named():
    # the default scene is a macro ply with an analytic rigid sphere: its meso block and the
    # sphere's steel are not read, and a clamp switched to four edges has no diameter
    assert _unread(None) == ["target.meso.elements_across", "target.meso.elements_per_span", "projectile.material"]
    assert "target.clamp.diameter_mm" in _unread(None, "target.clamp.kind=four_edges")
    assert "target.element_size_mm" in _unread(None, "target.model=meso")
    assert "target.membrane_strength_scale" in _unread(None, "target.model=multiscale")
    assert "target.membrane_strength_scale" not in _unread(None)  # the macro ply reads it
    # a meshed rigid projectile reads its density only; an elastic one reads the whole material
    assert "projectile.material.E_GPa" in _unread(None, "projectile.representation=mesh")
    assert not [k for k in _unread(None, "projectile.rigid=false") if k.startswith("projectile.material")]
    assert "solver.time_step_safety" in _unread(None, "solver.time_step_us=0.01", "solver.time_step_safety=0.5")
    assert "contact.penetration_limit" in _unread(None, "solver.time_step_us=0.01", "contact.penetration_limit=0.3")
    assert "contact.edge_contact" in _unread(None, "contact.edge_contact=true")  # the analytic sphere
    assert "contact.damping" in _unread(None, "contact.damping=0.1")  # one macro ply: no surface contact
    assert "contact.damping" not in _unread(None, "contact.damping=0.1", "target.plies=2")
    assert "contact.edge_contact" not in _unread(None, "contact.edge_contact=true", "projectile.representation=mesh")
    assert "target.ply_gap_mm" in _unread(None, "target.ply_gap_mm=0.1")  # one ply
    assert "target.ply_gap_mm" not in _unread(None, "target.ply_gap_mm=0.1", "target.plies=2")
    # the multi-ply predictions set nothing they do not read
    assert _unread(ROOT / "configs" / "rabb_2ply.yaml") == []
    notes = unread_notes(load_config(None).scene)
    assert notes[0].startswith("target.meso.elements_across, target.meso.elements_per_span are set but not read")


def test_a_run_reports_the_unread_keys_in_its_notes():
    r = simulator.run(tiny_scene("projectile.velocity_m_s=100", "solver.end_time_us=2", "solver.early_stop=false"),
                      progress=False)
    assert any(n.startswith("projectile.material is set but not read") for n in r.notes)


def test_a_fixed_step_above_the_stable_one_stops_the_run():
    free = simulator.run(tiny_scene("projectile.velocity_m_s=30", "solver.end_time_us=2", "solver.early_stop=false"),
                         progress=False)
    stable_us = float(free.history["time_step_s"][-1]) / 0.9 * 1e6  # the computed step is 0.9 of it
    with pytest.raises(SimulationError, match=r"solver.time_step_us .* is above the stable element step"):
        simulator.run(tiny_scene("projectile.velocity_m_s=30", "solver.end_time_us=5", "solver.early_stop=false",
                                 f"solver.time_step_us={1.05 * stable_us:.6g}"), progress=False)


def test_an_output_folder_that_cannot_be_written_is_refused_before_the_run(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    status = main(["run", "--quiet", "--out", str(blocker)] + [a for o in TINY for a in ("--set", o)])
    assert status == 2
    err = capsys.readouterr().err
    assert "--out" in err and "is not a folder" in err
    status = main(["run", "--quiet", "--out", str(blocker / "below")] + [a for o in TINY for a in ("--set", o)])
    assert status == 2 and "--out" in capsys.readouterr().err


def test_a_failed_run_in_a_velocity_list_is_the_documented_error(tmp_path, capsys):
    status = main(["run", "--quiet", "--out", str(tmp_path), "--set", "projectile.velocities_m_s=[100]",
                   "--set", "solver.time_step_us=0.3"] + [a for o in TINY for a in ("--set", o)])
    assert status == 3  # the failed run's own status
    err = capsys.readouterr().err
    assert "the run at 100 m/s failed (exit 3)" in err and "solver.time_step_us" in err
    assert "Traceback" not in err
    assert (tmp_path / "v_100" / "stderr.txt").is_file()
    assert not (tmp_path / "v_100" / "result.h5").exists()
