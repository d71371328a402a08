"""Shared helpers: tiny scenes that run in seconds on a 2-core CPU."""

from pathlib import Path

import pytest

from taichifab.config import load_config

REPOSITORY = Path(__file__).resolve().parents[1]


def pytest_addoption(parser):
    parser.addoption("--arch", choices=["cpu", "cuda"], default=None,
                     help="run every simulation of the suite on this Taichi arch (sets TAICHIFAB_ARCH, which "
                          "taichifab.backend.init obeys, for this process and the runs it starts)")


def pytest_configure(config):
    import os

    arch = config.getoption("--arch")
    if arch:
        os.environ["TAICHIFAB_ARCH"] = arch
    # pytest-xdist workers (-n N, the default: pyproject.toml) share the cores: each worker's Taichi
    # gets its share of threads (TI_CPU_MAX_NUM_THREADS, which ti.init reads; a test that passes
    # threads itself keeps them) instead of every worker starting one thread per core
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    if workers > 1 and "TI_CPU_MAX_NUM_THREADS" not in os.environ:
        os.environ["TI_CPU_MAX_NUM_THREADS"] = str(max(1, (os.cpu_count() or 1) // workers))


def shipped_config(name: str) -> str:
    """Path of a shipped scene (``configs/NAME``) from the repository root, whatever the working
    directory pytest was started in."""
    return str(REPOSITORY / "configs" / name)

TINY = [
    "target.size_mm=14", "target.element_size_mm=0.5", "target.clamp.diameter_mm=12",
    "solver.end_time_us=80", "output.images=false",
]


def tiny_scene(*overrides):
    """The default scene shrunk to a 12 mm aperture and 0.5 mm elements (about 450 elements)."""
    return load_config(None, TINY + list(overrides))


@pytest.fixture
def tiny():
    return tiny_scene


MESO = [
    "target.model=meso", "target.size_mm=8", "target.clamp.kind=four_edges", "target.meso.elements_across=2",
    "target.meso.elements_per_span=3", "output.images=false",
]


def meso_scene(*overrides):
    """A coarse yarn-level patch: 8 mm square, yarn ends clamped, 2 elements across a yarn."""
    return load_config(None, MESO + list(overrides))


def run_probe(tmp_path, script: str, name: str, *args: str, timeout: float = 900):
    """Run ``script`` (Python source that writes an .npz to the path it is given after the first
    argument) in a fresh process, ``python script ARG0 OUT ARGS...`` with ARG0 = name; returns the
    loaded .npz. A process of its own: Taichi's runtime (threads, arch) is per process, and two
    variants of one kernel module must not share one."""
    import subprocess
    import sys

    import numpy as np

    path = tmp_path / "probe.py"
    path.write_text(script)
    out = tmp_path / f"{name}.npz"
    proc = subprocess.run([sys.executable, str(path), name, str(out), *args], capture_output=True, text=True,
                          timeout=timeout)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return np.load(out)
