"""Load a scene: YAML, shared fragments (``$ref``), dotted overrides, strict validation, hash.

A mapping holding ``$ref: NAME`` is replaced by the fragment NAME with the mapping's other keys
merged over it. NAME is a path relative to the file that refers to it (``../x.yaml``) or the name
of a fragment shipped with the package (``fabric/kevlar_s706``, see ``config/fragments``).
Overrides ``a.b.c=value`` are applied after the fragments are resolved; the value is read as YAML
(``300`` a number, ``true`` a bool, ``[1, 2]`` a list) and goes through the same validation. A
mapping given as a value may hold ``$ref`` too (``projectile={$ref: projectile/fsp_22}``; a path
is then relative to the working directory).
"""

from __future__ import annotations

import copy
import hashlib
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Optional

import yaml
from pydantic import BaseModel, ValidationError

from ..errors import ConfigError
from .schema import Scene

FRAGMENT_DIR = Path(__file__).parent / "fragments"
DEFAULT_SCENE = Path(__file__).parent / "default_scene.yaml"
_REF = "$ref"


@dataclass(frozen=True)
class LoadedScene:
    """A validated scene with its canonical YAML text and hash.

    scene: the validated :class:`Scene`; canonical_yaml: the scene with every default filled in,
    keys sorted (what is stored in results); config_hash: first 16 hex digits of its SHA-256;
    source: the file it came from, or ``None`` for the embedded default scene.
    """

    scene: Scene
    canonical_yaml: str
    config_hash: str
    source: Optional[Path]

    @property
    def physics_hash(self) -> str:
        """16 hex digits naming what the scene simulates: the canonical scene without the keys
        that cannot change a run (:data:`NOT_PHYSICS`), so editing another fidelity's table, a
        check or the description leaves the stored runs of this scene valid."""
        return self._physics_hash(with_end_time=True)

    @property
    def continuation_hash(self) -> str:
        """The physics hash without solver.end_time_us: what a run and the same run with a longer
        end time share up to the shorter one's end (runloop.checkpoint, end states)."""
        return self._physics_hash(with_end_time=False)

    def _physics_hash(self, with_end_time: bool) -> str:
        physics = {k: v for k, v in self.scene.model_dump(mode="json").items() if k not in NOT_PHYSICS}
        if not with_end_time:
            physics["solver"].pop("end_time_us", None)
        for block, keys in OFF_BY_DEFAULT.items():
            for key, off in keys.items():
                *parents, leaf = key.split(".")
                holder = physics[block]
                for parent in parents:
                    holder = holder.get(parent, {})
                if holder.get(leaf, off) == off:
                    holder.pop(leaf, None)
        target = physics["target"]
        if target.get("mesh_file") is not None:  # the deck's content is physics, its path is not
            target["mesh_file"] = _file_sha256(Path(target["mesh_file"]))
        return config_hash(yaml.safe_dump(physics, sort_keys=True, default_flow_style=False))


OFF_BY_DEFAULT = {"target": {"mesh_file": None, "parts": None, "meso.strength_statistics": "none"},
                  "contact": {"edge_contact": False, "damping": 0.0, "step_bound": "projectile"},
                  "solver": {"free_debris": "keep"},
                  "output": {"d3plot": False, "xdmf": False, "image_size": [1600, 1000],
                             "damage": {"pull_out_pitch_fraction": 0.5, "slip_pitch_fraction": 0.25}}}
"""Keys added after stores were written, by block (a dotted key within it: a nested one), with the
value every run had before the key existed (the feature off, or the thresholds of then): left out
of the physics hash at that value, so adding them kept every stored run valid. Where the default
has changed since (contact.step_bound 'pairs' and solver.free_debris 'remove', the recalibration
of 2026-12-25), a scene at the new default hashes with the key, and an old run is found again by
setting the old value."""


def _file_sha256(path: Path) -> str:
    """SHA-256 of a file's bytes (a missing file hashes as its path: the build then refuses it)."""
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return f"missing:{path}"


NOT_PHYSICS = ("name", "description", "fidelity", "fidelities", "checks", "bench")
"""Scene keys outside the simulation: labels, the fidelity tables (the chosen one is already
applied to the keys it names), the expectations of ``taichifab run --check`` and the ladder of
``taichifab bench`` (each rung's own keys are applied to the run's scene)."""


def load_config(path: str | Path | None = None, overrides: Iterable[str] = ()) -> LoadedScene:
    """Load, resolve, override and validate a scene; ``path=None`` gives the default scene."""
    source = Path(path) if path is not None else None
    raw = _read_yaml(source if source is not None else DEFAULT_SCENE, key="CONFIG")
    raw = _resolve_refs(raw, (source or DEFAULT_SCENE).parent, trail=())
    _apply_overrides(raw, list(overrides))
    scene = validate(raw)
    canonical = canonical_yaml(scene)
    return LoadedScene(scene, canonical, config_hash(canonical), source)


def _apply_overrides(raw: dict, overrides: list[str]) -> None:
    """--set overrides, with a scene's fidelity in between: first the overrides of ``fidelity``
    itself, then the chosen fidelity's own overrides, then every other --set (which win)."""
    first = [o for o in overrides if o.split("=", 1)[0].strip() == "fidelity"]
    for item in first:
        _apply_override(raw, item)
    choice = raw.get("fidelity") if isinstance(raw, dict) else None
    if choice is not None:
        table = raw.get("fidelities") or {}
        if not isinstance(table, dict):
            raise ConfigError([("fidelities", f"must be a mapping of fidelity names to {{key: value}} overrides, "
                                              f"got {table!r}")])
        if not isinstance(choice, str) or choice not in table:
            # a misspelt top-level key (``fidelites:``) is the likelier cause: name it too
            unknown = [(str(k), f"unknown key; allowed here: {', '.join(Scene.model_fields)}")
                       for k in raw if k not in Scene.model_fields]
            raise ConfigError([("fidelity", f"{choice!r} is not one of this scene's fidelities; allowed: "
                                            f"{', '.join(map(repr, table)) or 'none defined'}")] + unknown)
        entry = table[choice] or {}
        if not isinstance(entry, dict):
            raise ConfigError([(f"fidelities.{choice}", f"must be a mapping of dotted keys to values, got {entry!r}")])
        for key, value in entry.items():
            _apply_override(raw, f"{key}={yaml.safe_dump(value, default_flow_style=True).strip()}"
                            if not isinstance(value, str) else f"{key}={value}")
    for item in overrides:
        if item not in first:
            _apply_override(raw, item)


def load_config_text(text: str, overrides: Iterable[str] = ()) -> LoadedScene:
    """Validate a scene given as YAML text (e.g. the ``config_yaml`` of a result file)."""
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError([("CONFIG", f"not valid YAML: {exc}")]) from None
    raw = _resolve_refs(raw, Path.cwd(), trail=())
    for item in overrides:
        _apply_override(raw, item)
    scene = validate(raw)
    canonical = canonical_yaml(scene)
    return LoadedScene(scene, canonical, config_hash(canonical), None)


def canonical_yaml(scene: Scene) -> str:
    """The scene with all defaults, as sorted-key YAML: the text that is hashed and stored."""
    return yaml.safe_dump(scene.model_dump(mode="json"), sort_keys=True, default_flow_style=False)


def config_hash(canonical: str) -> str:
    return hashlib.sha256(canonical.encode()).hexdigest()[:16]


# --------------------------------------------------------------------------- reading


def _read_yaml(path: Path, key: str) -> Any:
    if not path.is_file():
        raise ConfigError([(key, f"file not found: {path}")])
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError([(key, f"{path} is not valid YAML: {exc}")]) from None
    return {} if data is None else data


def _fragment_path(name: str, base_dir: Path) -> Optional[Path]:
    candidate = (base_dir / name)
    if candidate.suffix in (".yaml", ".yml") and candidate.is_file():
        return candidate
    packaged = FRAGMENT_DIR / f"{name}.yaml"
    return packaged if packaged.is_file() else None


def available_fragments() -> list[str]:
    return sorted(str(p.relative_to(FRAGMENT_DIR).with_suffix("")) for p in FRAGMENT_DIR.rglob("*.yaml"))


def _resolve_refs(node: Any, base_dir: Path, trail: tuple[str, ...], depth: int = 0) -> Any:
    if depth > 20:
        raise ConfigError([(".".join(trail), "fragment references nest too deep (a cycle?)")])
    if isinstance(node, list):
        return [_resolve_refs(v, base_dir, trail + (str(i),), depth) for i, v in enumerate(node)]
    if not isinstance(node, dict):
        return node
    node = dict(node)
    merged: dict = {}
    if _REF in node:
        name = node.pop(_REF)
        where = ".".join(trail + (_REF,))
        if not isinstance(name, str):
            raise ConfigError([(where, f"must be a fragment name or path, got {name!r}")])
        frag_path = _fragment_path(name, base_dir)
        if frag_path is None:
            raise ConfigError([(where, f"unknown fragment {name!r}; shipped fragments: "
                                        + ", ".join(available_fragments())
                                        + "; or a .yaml path relative to the scene file")])
        fragment = _read_yaml(frag_path, key=where)
        if not isinstance(fragment, dict):
            raise ConfigError([(where, f"fragment {name!r} must hold a mapping")])
        merged = _resolve_refs(fragment, frag_path.parent, trail, depth + 1)
    for key, value in node.items():
        value = _resolve_refs(value, base_dir, trail + (str(key),), depth)
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _deep_merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def _deep_merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def _apply_override(raw: dict, item: str) -> None:
    if "=" not in item:
        raise ConfigError([("--set", f"expected KEY=VALUE, got {item!r}")])
    key, text = item.split("=", 1)
    key = key.strip()
    parts = key.split(".")
    if not key or any(not p for p in parts):
        raise ConfigError([("--set", f"bad key path {key!r}")])
    try:
        value = yaml.safe_load(text) if text.strip() else None
    except yaml.YAMLError:
        value = text
    if parts[-1] == "caliber" and isinstance(value, float):
        value = text.strip()  # keep '.30' as written, not 0.3
    if isinstance(value, (dict, list)):  # --set 'projectile={$ref: projectile/fsp_22, velocity_m_s: 300}'
        value = _resolve_refs(value, Path.cwd(), trail=tuple(parts))
    node = raw
    for depth, part in enumerate(parts[:-1]):
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            raise ConfigError([(".".join(parts[: depth + 1]), f"is a value, not a section; cannot set {key}")])
        node = child
    node[parts[-1]] = value


# --------------------------------------------------------------------------- validation


def validate(raw: Any) -> Scene:
    """Validate a resolved mapping; raise one :class:`ConfigError` naming every bad key path."""
    if not isinstance(raw, dict):
        raise ConfigError([("CONFIG", f"a scene must be a mapping, got {type(raw).__name__}")])
    try:
        return Scene.model_validate(raw)
    except ValidationError as exc:
        raise ConfigError(_problems(exc, raw)) from None


def _problems(exc: ValidationError, raw: dict) -> list[tuple[str, str]]:
    problems, unmatched = [], {}
    for err in exc.errors():
        walked = _walk(err["loc"], raw)
        if walked is None:  # an error from the union branch that does not fit the input
            where = ".".join(str(p) for p in err["loc"][:-1])
            unmatched.setdefault(where, (err.get("input"), []))[1].append(err["msg"])
            continue
        path, field, model = walked
        kind = err["type"]
        if kind == "extra_forbidden":
            allowed = ", ".join(model.model_fields) if model is not None else "none"
            msg = f"unknown key; allowed here: {allowed}"
        elif kind == "missing":
            msg = "required key is missing"
        elif kind == "value_error" and isinstance(err.get("input"), dict):  # a block's own rule: it names its keys
            msg = err["msg"].removeprefix("Value error, ")
        else:
            msg = f"{err['msg']} (got {err.get('input')!r})"
        if field is not None and field.description and kind != "extra_forbidden":
            msg += f" [{field.description}]"
        problems.append((path, msg))
    if not problems:  # every error came from a union branch: no kind of value the key allows fits
        problems = [(where, f"got {value!r}, which fits none of the kinds allowed: " + "; ".join(dict.fromkeys(msgs)))
                    for where, (value, msgs) in unmatched.items()]
    # one message per path, in order
    seen, unique = set(), []
    for item in problems:
        if item not in seen:
            seen.add(item)
            unique.append(item)
    return unique


def _walk(loc: tuple, raw: Any):
    """Map a pydantic error location to (dotted key path, field info, model holding the key).

    Returns ``None`` for an error raised inside a union branch that does not fit the input's
    kind (a literal branch when a mapping was given, a mapping branch when a word was given).
    """
    model: Optional[type[BaseModel]] = Scene
    holder: Optional[type[BaseModel]] = Scene
    field = None
    union_args: tuple = ()
    value = raw
    path: list[str] = []
    for part in loc:
        if isinstance(part, int):
            path.append(str(part))
            value = value[part] if isinstance(value, list) and part < len(value) else None
            continue
        branch_names = {getattr(a, "__name__", "") for a in union_args}
        if union_args and (part.startswith("literal[") or part in branch_names):
            wants_mapping = part in branch_names and _model_in(
                next(a for a in union_args if getattr(a, "__name__", "") == part)) is not None
            if wants_mapping != isinstance(value, dict):
                return None
            union_args = ()
            continue
        if model is not None and part in model.model_fields:
            holder = model
            field = model.model_fields[part]
            path.append(part)
            value = value.get(part) if isinstance(value, dict) else None
            model = _model_in(field.annotation)
            union_args = typing.get_args(field.annotation) if typing.get_origin(field.annotation) is typing.Union else ()
            continue
        holder, field = model, None  # a key the schema does not know
        path.append(str(part))
    return ".".join(path), field, holder


def _model_in(annotation) -> Optional[type[BaseModel]]:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        found = _model_in(arg)
        if found is not None:
            return found
    return None
