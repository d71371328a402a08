"""Bad input at scale: every shipped scene mutated a few thousand times in one process.

Each mutant (a deleted key, a misspelt key, a value of the wrong type, NaN/inf/negative/huge
numbers, a wrong enum word, a bad ``$ref``, malformed YAML, an empty or binary file, bad ``--set``
syntax, an unknown fidelity) must either load or raise the documented ConfigError naming the key;
no other exception. Where the mutation targets one key, the error must name that key (or the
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
