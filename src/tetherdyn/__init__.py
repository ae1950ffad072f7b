"""tetherdyn: a tethered subsatellite on an elastic continuum tether, reeled from a drum.

Deployment/retrieval simulation and mission-function control after
"Deployment/Retrieval Control of a Tethered Subsatellite Under Effect of Tether
Elasticity".  SI units at every public boundary.
"""

from __future__ import annotations

__version__ = "0.1.0"

from ._cache import configure as _configure_numba_cache

_configure_numba_cache()

from .errors import ConfigError, SimulationError, TetherdynError  # noqa: E402
from .parameters import Scaling, SystemParameters  # noqa: E402


def __getattr__(name: str):
    """``tetherdyn.sweep``: the campaign function, imported on first use (it loads dask)."""
    if name == "sweep":
        from .sweep import sweep

        return sweep
    raise AttributeError(f"module 'tetherdyn' has no attribute {name!r}")


__all__ = [
    "ConfigError",
    "Scaling",
    "SimulationError",
    "SystemParameters",
    "TetherdynError",
    "__version__",
    "sweep",
]
