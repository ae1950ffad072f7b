"""Exception types raised at the package's boundaries."""

from __future__ import annotations


class TetherdynError(Exception):
    """Base class of every error tetherdyn raises on purpose."""


class ConfigError(TetherdynError, ValueError):
    """A scenario or parameter value that is refused before any run.

    Attributes
    ----------
    key:
        The dotted scenario key (``"numerics.courant"``) or field name at fault.
    reason:
        Why the value is refused, including the allowed range where there is one.
    """

    def __init__(self, key: str, reason: str) -> None:
        self.key = key
        self.reason = reason
        super().__init__(f"{key}: {reason}" if key else reason)


class SimulationError(TetherdynError, RuntimeError):
    """A run that stopped on a physical or numerical fault."""
