"""Run requests on a Dask cluster (``--dask ADDRESS`` or ``--dask local``).

Each Dask task runs ONE run in a fresh ``python -m taichifab run ... --json --quiet``
subprocess on the worker: Taichi keeps process-global state, so the worker itself never imports
Taichi (this module imports neither Taichi nor the solver). The run writes its ``result.h5`` into
the run store's folder for the request (``store.path(request)``), which must be on a filesystem
every worker sees under the same path; the task returns the run's JSON summary, and the client
writes the store's completion marker (``store.put``) before yielding the run. A request already
in the store is yielded at once and never submitted.

Threads: each run's Taichi CPU thread pool is capped with ``taichifab run --threads`` (the
command is :func:`taichifab.studies.executor.run_command`, the one builder the local pool uses
too). A GPU worker is a worker whose runs say ``--arch cuda`` (``RunRequest.arch``); the thread
cap does not apply to them.

Dask (``dask[distributed]``) is the optional extra ``cluster``; it is imported when an executor
is made, not when this module is.
"""

from __future__ import annotations

import dataclasses
import subprocess
from pathlib import Path
from typing import Iterable, Iterator

from .api import RunFailed, RunRequest
from .executor import consume_end_state, cpu_count, run_command, summary_of


def run_in_subprocess(request: RunRequest, out_dir: str, threads: int | None) -> dict:
    """Run one request in a fresh process and report, never raise: ``{"ok": True, "summary":
    {...}}`` or ``{"ok": False, "returncode": N, "stderr_tail": "..."}``. This is the Dask task
    (it runs on the worker, with the worker's interpreter); the client turns a failure into
    ``RuntimeError``."""
    proc = subprocess.run(run_command(request, out_dir, threads), capture_output=True, text=True)
    summary = summary_of(proc.stdout)
    if proc.returncode == 0 and summary is not None:
        return {"ok": True, "summary": summary}
    if proc.returncode == 0:
        last = (proc.stdout.strip().splitlines() or [""])[-1]
        return {"ok": False, "returncode": 0, "stderr_tail": f"no JSON summary on stdout: {last!r}"}
    err = proc.stderr.strip().splitlines()
    return {"ok": False, "returncode": proc.returncode, "stderr_tail": err[-1] if err else ""}


def run_error(request: RunRequest, returncode, detail: str) -> RunFailed:
    """The error of a failed run: the velocity, the exit status and the last stderr line."""
    where = f" ({request.label})" if request.label else ""
    return RunFailed(f"the run at {request.velocity_m_s:g} m/s{where} failed (exit {returncode}): {detail}", request)


class DaskExecutor:
    """:class:`~taichifab.studies.api.Executor` over ``dask.distributed``.

    ``store``: the run store (``path(request) -> Path``, ``get(request) -> dict | None``,
    ``put(request, summary)``); ``address``: ``'local'`` starts a LocalCluster on 127.0.0.1
    (worker processes, one thread each, no dashboard), anything else is a scheduler address
    (``tcp://host:8786``); ``workers``: runs in flight at once (local: the number of worker
    processes, default 2; remote: default the worker threads connected when the executor is made,
    at least 1, so give it for a cluster that is still starting); ``threads_per_run``: the
    Taichi CPU threads of each run (default: local, the cores shared out between the workers;
    remote, 1, for the documented ``dask worker --nworkers N --nthreads 1`` with N = cores).
    """

    def __init__(self, store, address: str, workers: int | None = None, threads_per_run: int | None = None):
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise RuntimeError("--dask needs dask.distributed: pip install 'taichifab[cluster]'") from None
        self.store = store
        self.address = address
        self._cluster = None
        if address == "local":
            n = int(workers or 2)
            self._cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                                         dashboard_address=None)
            self.client = Client(self._cluster)
            self.workers = n
            self.threads_per_run = threads_per_run or max(1, cpu_count() // n)
        else:
            self.client = Client(address)
            slots = sum(self.client.nthreads().values())  # the workers connected now
            self.workers = int(workers or max(1, slots))
            self.threads_per_run = threads_per_run or 1
        self.submitted = 0
        """How many runs this executor has sent to the cluster (cached requests are not sent)."""

    # ------------------------------------------------------------------ Executor

    def run(self, requests: Iterable[RunRequest]) -> Iterator[tuple[RunRequest, dict]]:
        """Yield ``(request, summary)`` as runs finish: stored ones first, without running them;
        the rest with at most ``workers`` in flight. Requests with the same key run once."""
        from distributed import as_completed

        stored, waiting = self.store.partition(requests)
        yield from stored
        queue = list(waiting.items())
        futures = as_completed()
        owner = {}
        try:
            while queue or owner:
                while queue and len(owner) < self.workers:
                    key, same = queue.pop(0)
                    future = self._submit(key, same[0])
                    owner[future.key] = same
                    futures.add(future)
                future = next(futures)
                same = owner.pop(future.key)
                summary = self._collect(future, same[0])
                for request in same:
                    self.store.put(request, summary)
                    consume_end_state(request)
                    yield request, summary
        finally:
            for future in list(futures.futures):
                future.cancel()

    def _submit(self, key: str, request: RunRequest):
        clear = getattr(self.store, "clear", None)  # RunStore: empty what a killed run left
        out_dir = Path(clear(request) if clear else self.store.path(request)).resolve()
        out_dir.mkdir(parents=True, exist_ok=True)
        task = request if request.config is None else dataclasses.replace(
            request, config=str(Path(request.config).resolve()))  # workers may start elsewhere
        self.submitted += 1
        return self.client.submit(run_in_subprocess, task, str(out_dir), self.threads_per_run,
                                  key=f"taichifab-run-{key}-{self.submitted}", pure=False, retries=0)

    @staticmethod
    def _collect(future, request: RunRequest) -> dict:
        try:
            report = future.result()
        except Exception as exc:  # the worker died (KilledWorker), lost connection, ...
            raise run_error(request, "unknown", f"the Dask task failed: {type(exc).__name__}: {exc}") from exc
        if not report["ok"]:
            raise run_error(request, report["returncode"], report["stderr_tail"])
        return report["summary"]

    # ------------------------------------------------------------------ lifetime

    def close(self) -> None:
        """Close the client, and the LocalCluster when this executor started one."""
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()

    def __enter__(self) -> "DaskExecutor":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
