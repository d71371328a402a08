"""The run store: finished runs on disk, named by :meth:`RunRequest.key`, safe against kill -9.

Layout under the store folder::

    runs/<key>/result.h5, final.vtu, *.png   what ``taichifab run --out runs/<key>`` wrote
    runs/<key>/summary.json                  the completion marker (below)

``summary.json`` is written last, atomically (a temporary file, then ``os.replace``), and only
after the run's process exited with status 0. It holds ``summary`` (the run's ``--json``
summary), ``request`` (config, overrides, velocity_m_s, arch, images, label), ``key`` and
``taichifab_version``. A folder without it (a run killed half way, or one whose process failed)
is incomplete: :meth:`RunStore.get` returns None for it and the executor runs it again, after
:meth:`RunStore.clear` has emptied the folder. A marker written by another taichifab version is
never reused (the key already hashes the version; the marker's own field is checked as well).
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

from .api import RunRequest

MARKER = "summary.json"


class RunStore:
    """Finished runs under ``folder/runs/<request.key()>/``."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self.runs = self.folder / "runs"
        self._keys: dict[RunRequest, str] = {}

    def key(self, request: RunRequest) -> str:
        """``request.key()``, computed once per request (it loads and hashes the scene)."""
        if request not in self._keys:
            self._keys[request] = request.key()
        return self._keys[request]

    def partition(self, requests) -> tuple[list[tuple[RunRequest, dict]], dict[str, list[RunRequest]]]:
        """(stored, to_run): the requests already complete here with their summaries, and the
        rest grouped by key (requests of one key are one run): what every executor starts from."""
        stored, to_run = [], {}
        for request in requests:
            summary = self.get(request)
            if summary is not None:
                stored.append((request, summary))
            else:
                to_run.setdefault(self.key(request), []).append(request)
        return stored, to_run

    def path(self, request: RunRequest) -> Path:
        """The run's folder (it may not exist yet)."""
        return self.runs / self.key(request)

    def get(self, request: RunRequest) -> dict | None:
        """The stored summary of a complete run of this version, or None (absent, incomplete,
        unreadable or from another version). Its ``result`` and ``images`` paths point into the
        run's folder as it is now (the store folder may have moved since)."""
        from .. import __version__

        marker = self.path(request) / MARKER
        try:
            record = json.loads(marker.read_text())
        except (OSError, ValueError):
            return None
        if record.get("taichifab_version") != __version__ or not isinstance(record.get("summary"), dict):
            return None
        summary = dict(record["summary"])
        folder = marker.parent
        summary["result"] = str(folder / "result.h5")
        summary["images"] = [str(folder / Path(p).name) for p in summary.get("images") or []]
        return summary

    def velocities(self, asked: RunRequest | None = None) -> list[float]:
        """The impact velocities (m/s, sorted, distinct) of the complete runs of this version in
        the store; with ``asked``, only those whose marker's request has its overrides and arch and
        names the same scene file (:func:`same_scene_file`; the velocity aside): the candidates
        :func:`~taichifab.studies.ballistic_limit.stored_outcomes` then checks by key."""
        from .. import __version__

        want = None if asked is None else (list(asked.overrides), asked.arch)
        found = set()
        for marker in sorted(self.runs.glob(f"*/{MARKER}")):
            try:
                record = json.loads(marker.read_text())
                request = record["request"]
                if record.get("taichifab_version") != __version__ or (want is not None and (
                        (request["overrides"], request["arch"]) != want
                        or not same_scene_file(request["config"], asked.config))):
                    continue
                found.add(float(request["velocity_m_s"]))
            except (OSError, ValueError, KeyError, TypeError):
                continue
        return sorted(found)

    def clear(self, request: RunRequest) -> Path:
        """Empty the folder of an incomplete run (or one of another version) before it is run
        again, all but its checkpoint (runloop.checkpoint: the run goes on from it when it holds
        this run's state, and ignores it otherwise); returns the folder."""
        from ..runloop.checkpoint import CHECKPOINT_NAME

        folder = self.path(request)
        if self.get(request) is not None:
            raise RuntimeError(f"refusing to clear the complete run {folder} (it has a valid {MARKER})")
        if folder.exists():
            for entry in folder.iterdir():
                if entry.name == CHECKPOINT_NAME:
                    continue
                if entry.is_dir() and not entry.is_symlink():
                    shutil.rmtree(entry)
                else:
                    entry.unlink()
        folder.mkdir(parents=True, exist_ok=True)
        return folder

    def put(self, request: RunRequest, summary: dict) -> Path:
        """Mark the run complete: write ``summary.json`` atomically; returns its path. Call only
        after the run's process exited 0 (its result.h5 is then complete)."""
        from .. import __version__

        folder = self.path(request)
        folder.mkdir(parents=True, exist_ok=True)
        record = dict(summary=summary, request=request_record(request), key=self.key(request),
                      taichifab_version=__version__)
        tmp = folder / f".{MARKER}.partial.{os.getpid()}"
        with open(tmp, "w") as fh:
            json.dump(record, fh, indent=1)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, folder / MARKER)
        return folder / MARKER


def request_record(request: RunRequest) -> dict:
    """The request as plain JSON values."""
    return dict(config=request.config, overrides=list(request.overrides), velocity_m_s=float(request.velocity_m_s),
                arch=request.arch, images=bool(request.images), label=request.label)


def same_scene_file(a: str | None, b: str | None) -> bool:
    """Whether two requests' ``config`` name one scene: the same text (None: the default scene), the
    same file by two paths (``configs/rabb_4ply.yaml`` from the repository root and the absolute path
    a study resolves), or two files of the same bytes. The run's key, checked after this, still
    decides whether a stored run is the run asked for (the physics hash of the resolved scene)."""
    if a == b:
        return True
    if a is None or b is None:
        return False
    pa, pb = Path(a), Path(b)
    try:
        return pa.resolve() == pb.resolve() or pa.read_bytes() == pb.read_bytes()
    except OSError:
        return False
