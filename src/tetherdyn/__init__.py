"""tetherdyn: a tethered subsatellite on an elastic continuum tether, reeled from a drum.

Deployment/retrieval simulation and mission-function control after
"Deployment/Retrieval Control of a Tethered Subsatellite Under Effect of Tether
Elasticity".  SI units at every public boundary.
"""

from __future__ import annotations

__version__ = "0.1.0"

from .errors import ConfigError, SimulationError, TetherdynError
from .parameters import Scaling, SystemParameters
from .sweep import (
    sweep,
)  # the function; the module's other names: `from tetherdyn.sweep import ...`

__all__ = [
    "ConfigError",
    "Scaling",
    "SimulationError",
    "SystemParameters",
    "TetherdynError",
    "__version__",
    "sweep",
]
