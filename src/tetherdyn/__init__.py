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

# ``tetherdyn.sweep`` is the campaign function.  It is bound here, not through a lazy
# module ``__getattr__``: importing the submodule (``from tetherdyn.sweep import ...``, the
# CLI) sets the package attribute to the module, which would then shadow the function.
# tetherdyn/sweep.py imports only the standard library at the top, so this loads neither
# Dask nor xarray nor numpy (tests/test_sweep.py checks it).
from .sweep import sweep  # noqa: E402

__all__ = [
    "ConfigError",
    "Scaling",
    "SimulationError",
    "SystemParameters",
    "TetherdynError",
    "__version__",
    "sweep",
]
