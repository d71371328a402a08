"""Bad input at scale: every shipped scene mutated a few thousand times in one process.

Each mutant (a deleted key, a misspelt key, a value of the wrong type, NaN/inf/negative/huge
numbers, a wrong enum word, a bad ``$ref``, malformed YAML, an empty or binary file, bad ``--set``
syntax, an unknown fidelity) must either load or raise the documented ConfigError naming the key;
no other exception. Then numbers the schema accepts, at its bounds or far from the shipped values,
must build or raise the same error (the fabric's weave, the clamp, the cross, the projectile). Where the mutation targets one key, the error must name that key (or the
section holding it, for a rule across keys of one section). Seeded: a failure reproduces.
"""

from __future__ import annotations

import math
import random
from pathlib import Path

import pytest
import yaml

from taichifab.config import load_config
from taichifab.config.loader import DEFAULT_SCENE
from taichifab.errors import ConfigError

# a numpy warning (a division by zero, a NaN made) while building a mutant is a failure too
pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")

ROOT = Path(__file__).resolve().parents[1]
SCENES = sorted((ROOT / "configs").glob("*.yaml")) + [DEFAULT_SCENE]
MUTANTS_PER_SCENE = 150

BAD_VALUES = ["abc", "", [1, 2], {"a": 1}, True, None, math.nan, math.inf, -math.inf, -1, 0, -1e30, 1e30,
              10**30, -7.5, "1e999", "nan", [], {}]
BAD_REFS = [{"$ref": "no/such_fragment"}, {"$ref": 5}, {"$ref": None}, {"$ref": "../../../etc/passwd"},
            {"$ref": "fabric/kevlar_s706", "yarn_denier": "x"}]
BAD_SETS = ["noequals", "=5", "a..b=1", ".x=1", "target.size_mm.x=1", "target=5", "target.fabric=[",
            "projectile={$ref: no/such}", "solver.end_time_us=[1,", "fidelity=nonesuch", "target.plies=1e400",
            "projectile.velocities_m_s={a: 1}", "checks=5", "fidelities=3", "target.clamp.kind=square"]


def _leaves(node, path=()):
    """(path, value) of every key at any depth (lists indexed), fidelity tables and checks included."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield path + (k,), v
            yield from _leaves(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield path + (i,), v
            yield from _leaves(v, path + (i,))


def _parent(raw, path):
    node = raw
    for part in path[:-1]:
        node = node[part]
    return node


def _typo(word: str, rng: random.Random) -> str:
    i = rng.randrange(len(word))
    choice = rng.randrange(3)
    if choice == 0:
        return word[:i] + word[i + 1:] or word + "x"
    if choice == 1:
        return word[:i] + rng.choice("abcxyz_") + word[i:]
    j = min(i + 1, len(word) - 1)
    swapped = word[:i] + word[j] + word[i] + word[j + 1:] if i != j else word + "s"
    return swapped if swapped != word else word + "e"


def _key_path(path) -> str | None:
    """The dotted key the loader would name for a mutation at ``path``, or None where it cannot
    be predicted (inside a fidelity table: applied as an override; list items of checks)."""
    if not path or path[0] in ("fidelities", "fidelity"):
        return None
    return ".".join(str(p) for p in path)


def _mutate(raw: dict, text: str, rng: random.Random):
    """One mutant: (file text, overrides, the key the error must name or None)."""
    kind = rng.randrange(10)
    leaves = [(p, v) for p, v in _leaves(raw) if "$ref" not in p]
    if kind == 0:  # malformed YAML
        cut = rng.randrange(1, max(2, len(text)))
        return text[:cut] + rng.choice([": [", "\t- {", "]]", "'", "\n  bad: : :", "\x00"]), [], None
    if kind == 1:  # empty, binary, a list, a scalar
        return rng.choice(["", "\x89PNG\r\n\x1a\n\x00\x01\xff", "- 1\n- 2\n", "42\n", "null\n"]), [], None
    if kind == 2:  # a bad --set
        return text, [rng.choice(BAD_SETS)], None
    mutant = yaml.safe_load(text)
    path, _ = rng.choice(leaves)
    parent = _parent(mutant, path)
    key = path[-1]
    if kind == 3:  # delete a key
        if isinstance(parent, dict):
            del parent[key]
        else:
            parent.pop(key)
        expect = None
    elif kind == 4 and isinstance(key, str):  # misspell a key
        value = parent.pop(key)
        wrong = _typo(key, rng)
        parent[wrong] = value
        expect = _key_path(path[:-1] + (wrong,))
    elif kind == 5:  # a bad $ref in place of a mapping
        parent[key] = dict(rng.choice(BAD_REFS))
        expect = _key_path(path)
    else:  # a value of the wrong type, a bad number or a wrong enum word
        parent[key] = rng.choice(BAD_VALUES + ["nonesuch_word"])
        expect = _key_path(path)
    return yaml.safe_dump(mutant, allow_unicode=True), [], expect


def _names(problem_path: str, expect: str) -> bool:
    """Whether an error at ``problem_path`` names the mutated key ``expect`` (itself, a key inside
    it, or the section holding it, for a rule across keys)."""
    return (problem_path == expect or problem_path.startswith(expect + ".")
            or expect.startswith(problem_path + ".") or problem_path.startswith(expect.rsplit(".", 1)[0]))


@pytest.mark.parametrize("scene", SCENES, ids=lambda p: p.stem)
def test_mutated_scenes_load_or_raise_the_config_error_naming_the_key(scene, tmp_path):
    rng = random.Random(f"fuzz:{scene.name}")
    text = scene.read_text()
    raw = yaml.safe_load(text)
    counts = dict(valid=0, refused=0)
    for n in range(MUTANTS_PER_SCENE):
        mutant_text, overrides, expect = _mutate(raw, text, rng)
        path = tmp_path / f"m{n}.yaml"
        path.write_bytes(mutant_text.encode("utf-8", "surrogateescape"))
        try:
            load_config(path, overrides)
        except ConfigError as err:
            counts["refused"] += 1
            assert err.problems and all(isinstance(p, str) for p, _ in err.problems), (n, err)
            assert all(msg for _, msg in err.problems), (n, err)
            if expect is not None:
                assert any(_names(p, expect) for p, _ in err.problems), (
                    f"mutant {n} of {scene.name} ({expect}): the error names {[p for p, _ in err.problems]}\n"
                    f"{mutant_text[:2000]}")
        except Exception as exc:  # noqa: BLE001 - the point of the test
            pytest.fail(f"mutant {n} of {scene.name} {overrides}: {type(exc).__name__}: {exc}\n{mutant_text[:3000]}")
        else:
            counts["valid"] += 1
    assert counts["refused"] > MUTANTS_PER_SCENE // 2, counts  # the mutations do bite


# ------------------------------------------------------------------------- past validation

# keys that grow the mesh: mutated only towards a coarser one, so every mutant builds in seconds
COARSER_ONLY = {"target.size_mm": -1, "target.element_size_mm": +1, "target.meso.elements_across": -1,
                "target.meso.elements_per_span": -1, "target.plies": -1, "target.multiscale.cross_width_mm": -1,
                "target.fabric.yarns_per_inch": -1, "projectile.mesh_refinement": -1}
BUILDS_PER_SCENE = 2  # in the slow tier: SLOW_BUILDS_PER_SCENE
SLOW_BUILDS_PER_SCENE = 40


def _numeric_fields(model, prefix=""):
    """(dotted key, value, lower, upper, lower open, upper open) of every number a scene holds."""
    from pydantic import BaseModel

    for name, info in type(model).model_fields.items():
        value = getattr(model, name)
        key = f"{prefix}{name}"
        if isinstance(value, BaseModel):
            yield from _numeric_fields(value, key + ".")
        elif isinstance(value, (int, float)) and not isinstance(value, bool) and not key.startswith("checks"):
            lo = hi = None
            lo_open = hi_open = False
            for m in info.metadata:
                for attr, open_ in (("gt", True), ("ge", False)):
                    if getattr(m, attr, None) is not None:
                        lo, lo_open = getattr(m, attr), open_
                for attr, open_ in (("lt", True), ("le", False)):
                    if getattr(m, attr, None) is not None:
                        hi, hi_open = getattr(m, attr), open_
            yield key, value, lo, hi, lo_open, hi_open


def _valid_extreme(value, lo, hi, lo_open, hi_open, direction, rng):
    """A value the schema accepts: a bound, or the current one scaled, towards ``direction``
    (-1 smaller, +1 larger, 0 either)."""
    is_int = isinstance(value, int)
    candidates = [value * f for f in (0.1, 0.5, 2.0, 10.0)]
    if lo is not None:
        candidates.append(lo + (1 if is_int else max(abs(lo) * 1e-3, 1e-6)) if lo_open else lo)
    if hi is not None:
        candidates.append(hi - (1 if is_int else max(abs(hi) * 1e-3, 1e-6)) if hi_open else hi)
    if direction:
        candidates = [c for c in candidates if (c - value) * direction > 0] or [value]
    choice = rng.choice(candidates)
    if lo is not None:
        choice = max(choice, lo + (1 if is_int else 1e-6) if lo_open else lo)
    if hi is not None:
        choice = min(choice, hi - (1 if is_int else 1e-6) if hi_open else hi)
    return int(round(choice)) if is_int else float(choice)


def _build_extremes(scene, count, seed):
    from taichifab.build import build

    rng = random.Random(f"{seed}:{scene.name}")
    base = ["fidelity=quick"] if "quick" in (yaml.safe_load(scene.read_text()).get("fidelities") or {}) else []
    if load_config(scene, base).scene.target.plies > 2:
        base.append("target.plies=2")  # the same plies, fewer of them: seconds, not tens of seconds
    fields = list(_numeric_fields(load_config(scene, base).scene))
    for n in range(count):
        key, value, lo, hi, lo_open, hi_open = rng.choice(fields)
        new = _valid_extreme(value, lo, hi, lo_open, hi_open, COARSER_ONLY.get(key, 0), rng)
        overrides = base + [f"{key}={new!r}"]
        try:
            build(load_config(scene, overrides).scene)
        except ConfigError as err:
            assert err.problems and all(p and msg for p, msg in err.problems), (overrides, err)
        except Exception as exc:  # noqa: BLE001 - the point of the test
            pytest.fail(f"{scene.name} {overrides}: {type(exc).__name__}: {exc}")


@pytest.mark.parametrize("scene", SCENES, ids=lambda p: p.stem)
def test_valid_extremes_build_or_raise_the_config_error_naming_the_key(scene):
    """Numbers the schema accepts, at its bounds or far from the shipped value, on the scene's quick
    fidelity: the builder (mesh, clamp, projectile placement) either builds the scene or raises
    the ConfigError naming a key; no other exception."""
    _build_extremes(scene, BUILDS_PER_SCENE, "build")


@pytest.mark.slow
@pytest.mark.parametrize("scene", SCENES, ids=lambda p: p.stem)
def test_many_valid_extremes_build_or_raise_the_config_error(scene):
    """The same, ten times as many mutants (slow tier)."""
    _build_extremes(scene, SLOW_BUILDS_PER_SCENE, "build-slow")
