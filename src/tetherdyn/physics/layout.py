"""The parameters that every compiled kernel receives: one named tuple, defined here once.

:class:`Parameters` holds the dimensionless constants of a run (SI converted to the paper's
units beforehand) by name; numba passes it by value (its fields in registers) and the
kernels read ``prm.omega``, ``prm.dx``, ... .  :func:`parameter_vector` builds it from the
dimensionless system.  The environment's parameters (``omega``, ``d_cos_alpha``) are read
only by :mod:`tetherdyn.physics.environment`; a new physical term adds its field here.
"""

from __future__ import annotations

from typing import NamedTuple

from ..parameters import DimensionlessSystem


class Parameters(NamedTuple):
    """Dimensionless constants of the kernels (symbols of Eq. 2 and the numerics)."""

    omega: float  # Omega, the orbit rate (environment)
    d_cos_alpha: float  # d cos(alpha): radial coordinate of O from the centre of mass (environment)
    subsatellite_mass: float  # m_S
    drum_mass: float  # m_D
    drum_radius: float  # r_D
    dx: float  # unstretched node spacing
    orbit_radius: float  # R_0 (constant terms of Eq. 8 only)
    strain_model: int  # strain model code (strain.py)
    compression: int  # tension law code (strain.py)


def parameter_vector(
    sys: DimensionlessSystem, dx: float, strain_model: int = 0, compression: int = 0
) -> Parameters:
    """The kernel parameters of a run (dimensionless)."""
    return Parameters(
        omega=float(sys.omega),
        d_cos_alpha=float(sys.d_cos_alpha),
        subsatellite_mass=float(sys.subsatellite_mass),
        drum_mass=float(sys.drum_mass),
        drum_radius=float(sys.drum_radius),
        dx=float(dx),
        orbit_radius=float(sys.orbit_radius),
        strain_model=int(strain_model),
        compression=int(compression),
    )
