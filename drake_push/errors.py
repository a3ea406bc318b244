"""Exceptions with a message a user can act on."""

from __future__ import annotations


class ConfigError(ValueError):
    """Bad user input. ``field`` names the offending scenario key (dotted path)."""

    def __init__(self, field: str, message: str):
        self.field = field
        super().__init__(f"{field}: {message}")


class SolverError(RuntimeError):
    """A solver failed. ``status`` carries the solver's own status string."""

    def __init__(self, solver: str, status: str, message: str = ""):
        self.solver = solver
        self.status = status
        text = f"{solver} failed with status {status}"
        super().__init__(f"{text}: {message}" if message else text)


class SimulationError(RuntimeError):
    """The closed loop could not run or complete (e.g. the approach never finished)."""
