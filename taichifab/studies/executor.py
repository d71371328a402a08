"""The local executor: runs on this machine, each in its own ``python -m taichifab run`` process.

Taichi keeps process-global state, so every run is a fresh process (as a velocity list's runs
are). At most ``workers`` processes run at once, each limited to ``threads_per_worker`` CPU
threads (``taichifab run --threads``; default: this machine's cores // workers, at least 1), so
the workers share the cores instead of oversubscribing them. A run already in the store is
yielded without running; a finished run is written to the store (its ``summary.json`` marker)
before it is yielded. :func:`run_request` runs one request and is what any executor's task
calls (the Dask executor's workers included).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from pathlib import Path
from typing import Iterable, Iterator

from .api import RunFailed, RunRequest
from .store import RunStore


def cpu_count() -> int:
    """Cores this process may use (its affinity mask where the OS has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def default_workers(cores: int | None = None) -> int:
    """Runs at once by default: cores // 2, at least 1 (1 on a 2-core laptop, 8 on 16 cores).

    Two threads per run: a ballistic-limit round wants several velocities at once, and a run's
    parallel loops are short (we expect little gain beyond a few threads a run; not measured
    here); cores // 2 gives both and leaves no core idle. Pass ``--workers`` to choose."""
    return max(1, (cores or cpu_count()) // 2)


CHECKPOINT_MIN = 10.0
"""Minutes of wall time between a run's checkpoints (``taichifab run --checkpoint-min``): a run
of a search or study killed (a session's end, a lost cluster node) goes on from its last one
when it is run again. A checkpoint of ``rabb_2ply`` at standard fidelity (222,355 nodes) is 64 MB
at the start of the run and took 7.9 s to write and 13.4 s to read on the 2-core machine with two
other runs on it (/tmp/ckbig.py of the session of 2026-12-22, 16:00): about 1 % of the ten
minutes. Runs shorter than that never write one."""


def run_command(request: RunRequest, out: str | os.PathLike, threads: int | None,
                python: str | None = None) -> list[str]:
    """The ``python -m taichifab run`` command line of one request, writing into ``out``: ``[CONFIG]
    --set ... --out OUT --json --quiet --checkpoint-min M [--arch A] [--no-images] [--threads T]
    [--keep-end-state] [--continue-from FILE]`` (the file only when it is there). ``threads`` the
    run's CPU threads (None: Taichi's default, every core; ignored on cuda); ``python`` the
    interpreter (default: the one running this, on a Dask worker the worker's). The one command
    builder of every executor (the local pool and the Dask tasks)."""
    cmd = [python or sys.executable, "-m", "taichifab", "run"] + ([str(request.config)] if request.config else [])
    for item in request.run_overrides():
        cmd += ["--set", item]
    cmd += ["--out", str(out), "--json", "--quiet", "--checkpoint-min", f"{CHECKPOINT_MIN:g}"]
    if request.arch:
        cmd += ["--arch", request.arch]
    if not request.images:
        cmd += ["--no-images"]
    if threads:
        cmd += ["--threads", str(int(threads))]
    if request.keep_end_state:
        cmd += ["--keep-end-state"]
    if request.continue_from and Path(request.continue_from).is_file():
        cmd += ["--continue-from", str(request.continue_from)]
    return cmd


def consume_end_state(request: RunRequest) -> None:
    """Once ``request`` is complete, remove the end state it went on from (its own run needs it no
    more; another request with the same end state would be this one, already stored)."""
    if request.continue_from:
        Path(request.continue_from).unlink(missing_ok=True)


def summary_of(stdout: str) -> dict | None:
    """The JSON summary a run prints as its last stdout line, or None when there is none."""
    lines = stdout.strip().splitlines()
    try:
        summary = json.loads(lines[-1]) if lines else None
    except ValueError:
        return None
    return summary if isinstance(summary, dict) else None


def run_request(store: RunStore, request: RunRequest, threads: int | None = None,
                on_start=None) -> dict:
    """Run one request in its own process into its store folder, mark it complete, return its
    summary. ``on_start(popen)`` is called with the process once started (to kill it on an abort).
    Raises :class:`~taichifab.studies.api.RunFailed` naming the velocity, the exit status and the
    last line of stderr."""
    folder = store.clear(request)
    proc = subprocess.Popen(run_command(request, folder, threads), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_die_with_parent)
    if on_start is not None:
        on_start(proc)
    stdout, stderr = proc.communicate()
    if proc.returncode != 0:
        lines = stderr.strip().splitlines()
        raise RunFailed(f"the run at {float(request.velocity_m_s):g} m/s failed (exit {proc.returncode}): "
                        f"{lines[-1] if lines else '(no message)'}; its folder: {folder}", request)
    summary = summary_of(stdout)
    if summary is None:
        raise RunFailed(f"the run at {float(request.velocity_m_s):g} m/s printed no JSON summary; "
                        f"its folder: {folder}", request)
    store.put(request, summary)
    consume_end_state(request)
    return store.get(request) or summary


def _parent_death_signal():
    """A function for the child, before exec, that asks Linux to SIGKILL it when the thread that
    started it dies (PR_SET_PDEATHSIG), so a study killed with SIGKILL leaves no orphan run
    writing into a folder that is rerun later; None elsewhere. prctl is looked up here, in the
    parent: the child only calls it (no import or lookup between fork and exec, where other
    threads' locks may be held)."""
    try:
        import ctypes

        prctl = ctypes.CDLL("libc.so.6", use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    kill = int(signal.SIGKILL)
    return lambda: prctl(1, kill)  # PR_SET_PDEATHSIG = 1


_die_with_parent = _parent_death_signal()


class LocalExecutor:
    """:class:`~taichifab.studies.api.Executor` over a pool of local processes.

    ``store`` the :class:`RunStore`; ``workers`` runs at once (default :func:`default_workers`);
    ``threads_per_worker`` CPU threads of each run (default cores // workers, at least 1);
    ``quiet`` False prints one line per finished run."""

    def __init__(self, store: RunStore, workers: int | None = None, threads_per_worker: int | None = None,
                 quiet: bool = True):
        self.store = store
        self.workers = int(workers or default_workers())
        if self.workers < 1:
            raise ValueError(f"workers must be at least 1, got {workers}")
        self.threads_per_worker = int(threads_per_worker or max(1, cpu_count() // self.workers))
        self.quiet = quiet
        self._running: set[subprocess.Popen] = set()
        self._lock = threading.Lock()
        self._closing = False

    def run(self, requests: Iterable[RunRequest]) -> Iterator[tuple[RunRequest, dict]]:
        """Yield (request, summary) for each request as it completes: stored ones first."""
        stored, todo = self.store.partition(requests)
        yield from stored
        if not todo:
            return
        self._closing = False
        with ThreadPoolExecutor(max_workers=self.workers) as pool:
            futures = {pool.submit(self._run_one, same[0]): same for same in todo.values()}
            try:
                pending = set(futures)
                while pending:
                    done, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for fut in done:
                        summary = fut.result()  # raises the run's RuntimeError
                        for request in futures[fut]:
                            yield request, summary
            finally:  # a failure, an interrupt or an abandoned generator: stop what still runs
                for fut in futures:
                    fut.cancel()
                self._kill_running()

    def _run_one(self, request: RunRequest) -> dict:
        summary = run_request(self.store, request, self.threads_per_worker, on_start=self._started)
        if not self.quiet:
            print(f"  {float(request.velocity_m_s):g} m/s -> {float(summary['residual_velocity_m_s']):.1f} m/s, "
                  f"{summary['outcome']}", flush=True)
        return summary

    def _started(self, proc: subprocess.Popen) -> None:
        with self._lock:
            if self._closing:  # started after an abort: stop it at once
                proc.kill()
            self._running = {p for p in self._running if p.poll() is None} | {proc}

    def _kill_running(self) -> None:
        with self._lock:
            self._closing = True
            for proc in self._running:
                if proc.poll() is None:
                    proc.kill()
            self._running = set()
