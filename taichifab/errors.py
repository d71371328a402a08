"""Exceptions the user sees, each with the exit status the command line returns for it."""


class TaichifabError(Exception):
    """Base class. ``exit_status`` is what ``taichifab`` exits with when this is raised."""

    exit_status = 1


class ConfigError(TaichifabError):
    """A scene is invalid. ``problems`` is a list of ``(key_path, message)`` pairs."""

    exit_status = 2

    def __init__(self, problems):
        if isinstance(problems, str):
            problems = [("", problems)]
        self.problems = list(problems)
        lines = [f"{path}: {msg}" if path else msg for path, msg in self.problems]
        super().__init__("invalid scene:\n  " + "\n  ".join(lines))


class SimulationError(TaichifabError):
    """A run had to stop: numerical instability, NaN, or a buffer that overflowed.

    The message names the configuration knob to change.
    """

    exit_status = 3


class RunFailedError(TaichifabError):
    """A run started in its own process (one velocity of a list) failed. ``exit_status`` is that
    run's own (2: its scene, 3: its simulation stopped), so a list ends as its failed run did."""

    def __init__(self, message: str, exit_status: int = 1):
        super().__init__(message)
        self.exit_status = int(exit_status) if exit_status in (1, 2, 3) else 1
