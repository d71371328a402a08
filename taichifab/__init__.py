"""taichifab: explicit finite-element simulation of ballistic impact on woven fabric armour.

Importing the package does not import or initialise Taichi; :func:`run` does, on first use.
"""

from ._version import __version__  # noqa: F401  (pyproject.toml carries the same)

from .config import load_config  # noqa: E402,F401


def run(loaded, arch=None, progress=True):
    """Run a scene loaded with :func:`load_config`; returns a ``simulator.RunResult``."""
    from . import simulator

    return simulator.run(loaded, arch=arch, progress=progress)
