"""Configuration: strict validation with key paths, fragments, overrides, hashing, CLI status."""

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from taichifab.cli import main
from taichifab.config import load_config
from taichifab.errors import ConfigError


def _problems(overrides=(), path=None):
    with pytest.raises(ConfigError) as info:
        load_config(path, overrides)
    return dict(info.value.problems)


def test_default_scene_loads_and_hash_is_stable():
    a = load_config()
    b = load_config()
    assert a.config_hash == b.config_hash
    assert a.scene.target.fabric.yarn_material.E_a_GPa == 84.6  # fragment resolved
    c = load_config(None, ["projectile.velocity_m_s=300"])
    assert c.scene.projectile.velocity_m_s == 300.0
    assert c.config_hash != a.config_hash


def test_every_bad_key_is_named_in_one_error():
    problems = _problems(["target.bogus=1", "projectile.velocity_m_s=-5", "solver.arch=gpu",
                          "target.plies=two"])
    assert "unknown key" in problems["target.bogus"]
    assert "model" in problems["target.bogus"]  # lists what is allowed there
    assert "greater than 0" in problems["projectile.velocity_m_s"]
    assert "'cpu' or 'cuda'" in problems["solver.arch"]
    assert "target.plies" in problems


def test_union_choice_reports_only_the_branch_that_fits():
    problems = _problems(["target.membrane_material=foo"])
    assert list(problems) == ["target.membrane_material"]
    problems = _problems(["target.membrane_material={density_kg_m3: 1000}"])
    assert "target.membrane_material.E11_GPa" in problems
    assert "target.membrane_material" not in problems


def test_missing_file_and_unknown_fragment(tmp_path):
    assert "file not found" in _problems(path=tmp_path / "nope.yaml")["CONFIG"]
    scene = tmp_path / "s.yaml"
    scene.write_text(textwrap.dedent("""
        target: {fabric: {$ref: fabric/unobtainium}}
    """))
    problems = _problems(path=scene)
    assert "unknown fragment" in problems["target.fabric.$ref"]


def test_relative_fragment_merges_under_local_keys(tmp_path):
    (tmp_path / "shot.yaml").write_text("shape: sphere\ndiameter_mm: 5.56\nmass_g: 0.5\nvelocity_m_s: 123\n"
                                        "material: {$ref: material/steel}\n")
    scene = tmp_path / "s.yaml"
    text = load_config().canonical_yaml.split("projectile:")[0]  # contact + name + output
    rest = load_config().canonical_yaml.split("solver:")[1]
    scene.write_text(text + "projectile:\n  $ref: shot.yaml\n  mass_g: 0.692\nsolver:" + rest)
    loaded = load_config(scene)
    assert loaded.scene.projectile.mass_g == 0.692  # the local key wins
    assert loaded.scene.projectile.velocity_m_s == 123  # the fragment supplies the rest
    assert loaded.scene.projectile.material.E_GPa == 210  # fragments nest


def test_override_value_may_name_a_fragment():
    loaded = load_config(None, ["projectile={$ref: projectile/fsp_22, velocity_m_s: 250}"])
    shot = loaded.scene.projectile
    assert (shot.shape, shot.caliber, shot.mass_g, shot.velocity_m_s) == ("fsp", ".22", 1.1, 250)
    assert shot.material.E_GPa == 210  # the fragment's own $ref resolves too
    assert "unknown fragment" in _problems(overrides=["projectile={$ref: projectile/nope}"])["projectile.$ref"]


def test_caliber_spelled_as_yaml_number():
    loaded = load_config(None, ["projectile.caliber=.30"])
    assert loaded.scene.projectile.caliber == ".30"


def test_validate_cli_exit_status(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(load_config().canonical_yaml.replace("velocity_m_s: 250.0", "velocity_m_s: -1")
                   + "extra_section: 1\n")
    assert main(["validate", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "projectile.velocity_m_s" in err and "extra_section" in err
    assert "Traceback" not in err
    assert main(["validate", str(tmp_path / "missing.yaml")]) == 2
    good = tmp_path / "good.yaml"
    good.write_text(load_config().canonical_yaml)
    assert main(["validate", str(good)]) == 0
    # values the schema accepts but the scene cannot use are still a named config error
    assert main(["validate", str(good), "--set", "projectile.shape=conical", "--set", "projectile.caliber=.22",
                 "--set", "projectile.representation=analytic"]) == 2
    assert "projectile.representation" in capsys.readouterr().err


def test_run_rejects_bad_override_before_starting(capsys):
    assert main(["run", "--set", "solver.precision=f16", "--quiet"]) == 2
    assert "solver.precision" in capsys.readouterr().err


def test_importing_config_and_geometry_does_not_import_taichi():
    code = ("import sys, taichifab, taichifab.config, taichifab.geometry.membrane, "
            "taichifab.geometry.projectile, taichifab.homogenise, taichifab.elements.quad_reference; "
            "taichifab.load_config(); assert 'taichi' not in sys.modules, 'taichi imported'")
    subprocess.run([sys.executable, "-c", code], check=True)


SHIPPED_CONFIGS = sorted((Path(__file__).parent.parent / "configs").glob("*.yaml"))


def test_configs_are_shipped():
    assert len(SHIPPED_CONFIGS) >= 10


@pytest.mark.parametrize("path", SHIPPED_CONFIGS, ids=lambda p: p.stem)
def test_every_shipped_config_validates(path, capsys):
    # `taichifab validate` builds each scene at its own fidelity (the mesh too: about 50 s for all,
    # one scene a test so that the workers share them)
    import re

    assert main(["validate", str(path)]) == 0
    printed = capsys.readouterr().out
    elements = re.search(r"valid scene .*; (\d+) elements, (\d+) nodes", printed)
    assert elements and int(elements.group(1)) > 0 and int(elements.group(2)) > 0, (path, printed)
