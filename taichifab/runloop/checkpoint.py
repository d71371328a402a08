"""Checkpoint and restart of one run: its whole state in ``OUT/checkpoint.h5``, every so many
minutes of wall time, so a run of hours (a 4-ply stack near its limit is two on one core) that
is killed goes on from its last checkpoint instead of from t = 0.

What a checkpoint holds:

- ``/fields/<n>``: every Taichi field the run's objects hold (the model's, the state's, the
  contact's, the recorder's reductions...), found by :func:`fields_of`, a walk over the runner's
  attributes in sorted order, so the same build finds the same fields under the same paths
  (``path`` attribute of each dataset) in another process;
- ``/host``: the host side of the run loop (the recorder's history, the peak, the profiles, the
  outcome tracker, the damage watch, the launch counts, the next output time and the wall time
  so far) pickled, with every Taichi field and every object the fresh run builds again (the
  model, the state, the contact, the scene...) written as a reference, not a copy;
- attributes: the scene's physics hash, the taichifab version, a hash of the package's sources
  (:func:`code_hash`), arch, precision, node count, step, time.

An end state (:data:`END_STATE_NAME`) is the same file written when a run reaches its end time
undecided, its identity the scene's continuation hash (the physics but the end time): the run
with twice the end time that a ballistic-limit search asks for next reads it and steps on from
there, not from t = 0. The stepper's loop decides each iteration from the time and the next
output time alone, and the end state is taken where the shorter run's loop left off, so the
continued run takes the steps the longer run would have taken (bit for bit in the deterministic
mode, tests/test_checkpoint.py).

A restart builds the run as usual, checks those attributes (another scene, version, arch or
precision: the checkpoint is not used, and the run notes say so), loads the fields into the fresh
ones and the host side in place of the fresh one, and the stepper goes on from the saved output
time. The file is written to a temporary name, synced to disk and renamed, so a kill or a crash
while it is written leaves the previous checkpoint; a file that cannot be read is not used. In the deterministic mode (``solver.deterministic``) a resumed run ends
bit for bit where the run without the interruption ends (tests/test_checkpoint.py); otherwise
it is another run of the same scene, as two runs are (atomic sums in another order).
"""

from __future__ import annotations

import importlib
import io as _io
import os
import pickle
import types
from pathlib import Path

import numpy as np

CHECKPOINT_NAME = "checkpoint.h5"
"""The checkpoint's file name in the run's output folder."""

END_STATE_NAME = "end_state.h5"
"""The file name of a run's end state (``taichifab run --keep-end-state``): a checkpoint written
when the run reached its end time, from which the same run with a longer end time goes on
(``--continue-from``) instead of starting again from t = 0. Its identity is the scene's
continuation hash (the physics without solver.end_time_us) in place of the physics hash."""

HOST_PARTS = ("recorder", "peak", "profiles", "tracker", "damage")
"""The runner's host-side objects a checkpoint keeps (runloop.runner.Runner attributes)."""


class CheckpointMismatch(RuntimeError):
    """The checkpoint belongs to another scene, version, arch or precision, or another build."""


def _field_type():
    from taichi.lang.field import Field

    return Field


def fields_of(root) -> dict[str, object]:
    """{path: Taichi field} of every field reachable from ``root`` through attributes, dicts,
    lists and tuples, walked in sorted order (the first path to a field names it); modules,
    functions, classes and Taichi's own objects other than fields are not entered."""
    field_type = _field_type()
    found: dict[str, object] = {}
    seen: set[int] = set()
    stack = [(root, "runner")]
    while stack:
        obj, path = stack.pop()
        if id(obj) in seen:
            continue
        if isinstance(obj, field_type):
            seen.add(id(obj))
            found[path] = obj
            continue
        if _opaque(obj):
            continue
        seen.add(id(obj))
        if isinstance(obj, dict):
            items = sorted(((repr(k), v) for k, v in obj.items()), key=lambda kv: kv[0])
            children = [(v, f"{path}[{k}]") for k, v in items]
        elif isinstance(obj, (list, tuple)):
            children = [(v, f"{path}[{i}]") for i, v in enumerate(obj)]
        elif hasattr(obj, "__dict__"):
            children = [(v, f"{path}.{k}") for k, v in sorted(vars(obj).items())]
        else:
            children = []
        stack.extend(reversed(children))
    return found


def _opaque(obj) -> bool:
    """Objects the walk does not enter: plain values, arrays, code, and Taichi's internals."""
    if obj is None or isinstance(obj, (str, bytes, int, float, bool, complex, np.ndarray, np.generic, Path)):
        return True
    if isinstance(obj, (types.ModuleType, types.FunctionType, types.BuiltinFunctionType, types.MethodType, type)):
        return True
    root = (type(obj).__module__ or "").split(".")[0]
    return root in ("taichi", "rich", "pydantic", "pydantic_core", "h5py", "meshio")


class _HostPickler(pickle.Pickler):
    """Pickles the host side; fields, the rebuilt objects and modules become references."""

    def __init__(self, file, field_paths: dict[int, str], rebuilt: dict[int, str]):
        super().__init__(file, protocol=pickle.HIGHEST_PROTOCOL)
        self.field_paths, self.rebuilt = field_paths, rebuilt

    def persistent_id(self, obj):
        if id(obj) in self.field_paths:
            return ("field", self.field_paths[id(obj)])
        if id(obj) in self.rebuilt:
            return ("rebuilt", self.rebuilt[id(obj)])
        if isinstance(obj, types.ModuleType):
            return ("module", obj.__name__)
        return None


class _HostUnpickler(pickle.Unpickler):
    def __init__(self, file, fields: dict[str, object], rebuilt: dict[str, object]):
        super().__init__(file)
        self.fields, self.rebuilt = fields, rebuilt

    def persistent_load(self, pid):
        kind, name = pid
        if kind == "field":
            return self.fields[name]
        if kind == "rebuilt":
            return self.rebuilt[name]
        return importlib.import_module(name)


def rebuilt_objects(runner) -> dict[str, object]:
    """{name: object} the restart builds again rather than reads: the runner's model, state,
    contact, integrator, stepper, guard, setup, scene, frames and view, and every object the
    setup and the model hold directly (materials, projectile, meshes)."""
    named = {name: getattr(runner, name) for name in
             ("model", "state", "surface", "integrator", "stepper", "guard", "setup", "scene", "frames", "view")}
    for owner in ("setup", "model"):
        for key, value in sorted(vars(getattr(runner, owner)).items()):
            if not _opaque(value) or isinstance(value, np.ndarray):
                named[f"{owner}.{key}"] = value
    return {k: v for k, v in named.items() if v is not None}


def identity(runner, physics_hash: str, key: str = "physics_hash") -> dict:
    """What must match for a checkpoint to be used: scene, version, arch, precision, sizes.
    ``key``: the name of the scene's hash (``continuation_hash`` for an end state)."""
    from .._version import __version__
    from ..backend import current

    return {key: physics_hash, "taichifab_version": __version__, "code_hash": code_hash(), "arch": runner.arch,
            "precision": str(current()[1]), "node_count": int(runner.model.node_count)}


def code_hash() -> str:
    """SHA-256 (16 hex digits) of the package's Python sources: a checkpoint resumes only with the
    code that wrote it (the version string does not change with every commit)."""
    import hashlib

    digest = hashlib.sha256()
    package = Path(__file__).resolve().parents[1]
    for source in sorted(package.rglob("*.py")):
        digest.update(str(source.relative_to(package)).encode())
        digest.update(source.read_bytes())
    return digest.hexdigest()[:16]


def write_checkpoint(path: str | Path, runner, ident: dict, next_output_s: float, wall_s: float) -> Path:
    """Write the run's state to ``path`` (atomically: a temporary file, then a rename); returns it.
    ``next_output_s`` the stepper's next output time, s; ``wall_s`` the run's wall time so far, s."""
    path = Path(path)
    fields = fields_of(runner)
    field_paths = {id(f): p for p, f in fields.items()}
    rebuilt = {id(v): k for k, v in rebuilt_objects(runner).items()}
    host = dict({name: getattr(runner, name) for name in HOST_PARTS},
                launch_counts=dict(runner.integrator.launch_counts), next_output_s=float(next_output_s),
                wall_s=float(wall_s))
    buf = _io.BytesIO()
    _HostPickler(buf, field_paths, rebuilt).dump(host)
    tmp = path.with_name(f".{path.name}.partial.{os.getpid()}")
    try:
        _write_file(tmp, runner, ident, fields, buf.getvalue())
        with open(tmp, "rb") as fh:  # on disk before the rename: a crash leaves the old file or the new
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def _write_file(tmp: Path, runner, ident: dict, fields: dict, host: bytes) -> None:
    import h5py

    with h5py.File(tmp, "w") as h5:
        for key, value in ident.items():
            h5.attrs[key] = value
        h5.attrs["step"] = int(runner.state.step[None])
        h5.attrs["time_s"] = float(runner.state.time[None])
        group = h5.create_group("fields")
        for n, (field_path, field) in enumerate(sorted(fields.items())):
            array = field.to_numpy()
            data = group.create_dataset(str(n), data=array, **_compression(array))
            data.attrs["path"] = field_path
        h5.create_dataset("host", data=np.frombuffer(host, dtype=np.uint8))


def read_checkpoint(path: str | Path, runner, ident: dict, before_s: float | None = None) -> dict:
    """Load the checkpoint at ``path`` into ``runner`` (fields and host side); returns
    {next_output_s, wall_s, step, time_s}. Everything is read and checked before anything is
    loaded, so a checkpoint that is not used (:class:`CheckpointMismatch` for another scene, code,
    arch or precision, or one taken at ``before_s`` (s) or later; any error reading a damaged
    file) leaves the fresh run as it was."""
    import h5py

    fields = fields_of(runner)
    with h5py.File(path, "r") as h5:
        for key, value in ident.items():
            stored = h5.attrs.get(key)
            stored = stored.decode() if isinstance(stored, bytes) else stored
            if stored is None or type(value)(stored) != value:
                raise CheckpointMismatch(f"its {key} is {stored!r}, the run's {value!r}")
        if before_s is not None and float(h5.attrs["time_s"]) >= before_s:
            raise CheckpointMismatch(f"it was taken at {float(h5.attrs['time_s']) * 1e6:.3f} us, not before this run's "
                                     f"end at {before_s * 1e6:.3f} us")
        datasets = {h5["fields"][n].attrs["path"]: h5["fields"][n] for n in h5["fields"]}
        if set(datasets) != set(fields):
            raise CheckpointMismatch(f"its fields differ from the run's ({len(datasets)} against {len(fields)})")
        arrays = {}
        for field_path, field in fields.items():
            array = np.array(datasets[field_path][()])  # np.array: a 0-d dataset reads as a scalar
            if array.shape != numpy_shape(field):
                raise CheckpointMismatch(f"field {field_path} has shape {array.shape}, the run's {numpy_shape(field)}")
            arrays[field_path] = array
        host_bytes = h5["host"][()].tobytes()
        step, time_s = int(h5.attrs["step"]), float(h5.attrs["time_s"])
    host = _HostUnpickler(_io.BytesIO(host_bytes), fields, rebuilt_objects(runner)).load()
    if not all(name in host for name in HOST_PARTS + ("launch_counts", "next_output_s", "wall_s")):
        raise CheckpointMismatch("its host record lacks parts of the run loop")
    for field_path, field in fields.items():
        field.from_numpy(arrays[field_path])
    for name in HOST_PARTS:
        setattr(runner, name, host[name])
    runner.integrator.launch_counts.clear()
    runner.integrator.launch_counts.update(host["launch_counts"])
    return dict(next_output_s=host["next_output_s"], wall_s=host["wall_s"], step=step, time_s=time_s)


def numpy_shape(field) -> tuple:
    """The shape of ``field.to_numpy()``: the field's shape, then (n,) for a vector field and
    (n, m) for a matrix field."""
    shape = tuple(field.shape)
    ndim = getattr(field, "ndim", None)
    if ndim == 1:
        return shape + (field.n,)
    if ndim == 2:
        return shape + (field.n, field.m)
    return shape


COMPRESS_BYTES = 1 << 20
"""Fields of at least this many bytes are written LZF-compressed: the contact's candidate lists
are most of a checkpoint (rabb_2ply at standard fidelity: 340 of 532 MB) and mostly empty."""


def _compression(array: np.ndarray) -> dict:
    """h5py dataset options for one field's array: LZF with chunks for large ones, none else."""
    if array.nbytes < COMPRESS_BYTES or array.ndim == 0:
        return {}
    return dict(compression="lzf", shuffle=True)
