"""The rungs of an accuracy/cost ladder: which knob each turns, and the default ladders.

A rung is a name and ``--set`` overrides applied on top of the scene (and of the user's own
``--set``). The finest rung, the one every other rung's error is measured against, is named by
the ladder (default: its last rung). A ladder is given on the command line, one ``--rung
NAME:KEY=VALUE,KEY=VALUE`` each (``NAME:`` alone: the scene as it is), or by the scene's own
``bench:`` block (``rungs: [{name, set: {KEY: VALUE}}]``, ``reference``, ``velocity_m_s``), or a
default ladder is chosen by the scene's model (:func:`default_ladder`).

Importing this module never imports Taichi.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ConfigError


@dataclass(frozen=True)
class Rung:
    """One rung: ``name`` (a label) and the ``overrides`` (KEY=VALUE items) it applies."""

    name: str
    overrides: tuple[str, ...] = ()


@dataclass(frozen=True)
class Ladder:
    """Rungs from the cheapest to the finest; ``reference`` the name of the rung errors are
    measured against."""

    rungs: tuple[Rung, ...]
    reference: str

    def __post_init__(self):
        names = [r.name for r in self.rungs]
        if len(set(names)) != len(names):
            raise ConfigError([("--rung", f"rung names must differ; got {names}")])
        if self.reference not in names:
            raise ConfigError([("--reference", f"{self.reference!r} is not a rung; rungs: {', '.join(names)}")])


def parse_rung(text: str) -> Rung:
    """``NAME:KEY=VALUE,KEY=VALUE`` (values without commas; a list value goes in a --set)."""
    name, sep, rest = str(text).partition(":")
    name = name.strip()
    if not sep or not name:
        raise ConfigError([("--rung", f"expected NAME:KEY=VALUE,KEY=VALUE (or NAME: for the scene as it is), "
                                      f"got {text!r}")])
    items = tuple(item.strip() for item in rest.split(",") if item.strip())
    bad = [item for item in items if "=" not in item or not item.split("=", 1)[0].strip()]
    if bad:
        raise ConfigError([("--rung", f"rung {name!r}: expected KEY=VALUE items, got {bad}")])
    return Rung(name, items)


def _mesh(across: int, per_span: int) -> tuple[str, ...]:
    return (f"target.meso.elements_across={across}", f"target.meso.elements_per_span={per_span}")


def default_ladder(scene) -> Ladder:
    """The default ladder of a scene (config.schema.Scene), by its model.

    Yarn-level (meso, multiscale): the yarn mesh 2 x 3, 4 x 5, 6 x 7 (the finest, the reference),
    and at 2 x 3 one knob each: the one-point element, f64, half the contact penalty, a
    time-step safety of 0.5, half the contact's step (contact.penetration_limit 0.2: the step
    of a fast projectile is the contact's, which the safety does not reach), contact damping at
    0.1 of critical, edge-to-edge contact where the projectile is meshed, and the rigid meshed
    projectile where the scene's is elastic.
    Macro: the membrane element at 1.0, 0.5 and 0.25 mm (the reference) and, at 0.5 mm, f64, half
    the penalty and a safety of 0.5. A mesh target (its mesh is its deck's) has none: give the
    rungs (``--rung`` or the scene's bench block)."""
    from ..geometry.projectile import uses_mesh

    tgt, p = scene.target, scene.projectile
    if tgt.model == "mesh":
        raise ConfigError([("bench", "a mesh target's mesh is its deck's, so it has no default ladder of meshes; "
                                     "give the rungs (taichifab bench --rung NAME:KEY=VALUE,..., or a bench: block)")])
    if tgt.model == "macro":
        rungs = [Rung("1.0 mm", ("target.element_size_mm=1.0",)), Rung("0.5 mm", ("target.element_size_mm=0.5",)),
                 Rung("0.5 mm f64", ("target.element_size_mm=0.5", "solver.precision=f64")),
                 Rung("0.5 mm penalty 0.25", ("target.element_size_mm=0.5", "contact.penalty_scale=0.25")),
                 Rung("0.5 mm safety 0.5", ("target.element_size_mm=0.5", "solver.time_step_safety=0.5")),
                 Rung("0.25 mm", ("target.element_size_mm=0.25",))]
        return Ladder(tuple(rungs), "0.25 mm")
    coarse = _mesh(2, 3)
    rungs = [Rung("2x3", coarse), Rung("2x3 one-point", coarse + ("target.meso.formulation=one_point",)),
             Rung("2x3 f64", coarse + ("solver.precision=f64",)),
             Rung("2x3 penalty 0.25", coarse + ("contact.penalty_scale=0.25",)),
             Rung("2x3 safety 0.5", coarse + ("solver.time_step_safety=0.5",)),
             Rung("2x3 contact step 0.2", coarse + ("contact.penetration_limit=0.2",)),
             Rung("2x3 damping 0.1", coarse + ("contact.damping=0.1",))]
    if uses_mesh(p):
        rungs.append(Rung("2x3 edge contact", coarse + ("contact.edge_contact=true",)))
    if not p.rigid:
        rungs.append(Rung("2x3 rigid mesh", coarse + ("projectile.rigid=true", "projectile.representation=mesh")))
    rungs += [Rung("4x5", _mesh(4, 5)), Rung("6x7", _mesh(6, 7))]
    return Ladder(tuple(rungs), "6x7")


def _override(key: str, value) -> str:
    """A --set item for a dotted key and a YAML value (a scene's bench block)."""
    import yaml

    if isinstance(value, str):
        return f"{key}={value}"
    text = yaml.safe_dump(value, default_flow_style=True).strip()
    return f"{key}={text.removesuffix('...').strip()}"  # a scalar's dump ends with the document end mark


def scene_ladder(scene) -> Ladder | None:
    """The ladder of the scene's own ``bench:`` block, or None without one."""
    if scene.bench is None:
        return None
    rungs = tuple(Rung(r.name, tuple(_override(k, v) for k, v in r.set.items())) for r in scene.bench.rungs)
    return Ladder(rungs, scene.bench.reference or rungs[-1].name)


def ladder_from_options(scene, rung_texts: list[str] | None, reference: str | None) -> Ladder:
    """The ladder of ``--rung`` items, else of the scene's ``bench:`` block, else
    :func:`default_ladder`; finest ``reference`` (default: the last rung, or the ladder's own)."""
    if rung_texts:
        rungs = tuple(parse_rung(t) for t in rung_texts)
        return Ladder(rungs, reference or rungs[-1].name)
    ladder = scene_ladder(scene) or default_ladder(scene)
    return Ladder(ladder.rungs, reference or ladder.reference)
