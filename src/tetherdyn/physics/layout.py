"""Layout of the float parameter vector that every compiled kernel receives (``prm``).

One flat float64 vector, built once per run by :func:`parameter_vector` (SI converted to the
paper's dimensionless units beforehand), indexed by the ``P_*`` constants below.  The
environment's parameters (``P_OMEGA``, ``P_DCOSA``) are read only by
:mod:`tetherdyn.physics.environment`.
"""

from __future__ import annotations

import numpy as np

from ..parameters import DimensionlessSystem

P_OMEGA = 0  # Omega, the orbit rate (environment)
P_DCOSA = 1  # d cos(alpha): radial coordinate of O relative to the centre of mass (environment)
P_MS = 2  # m_S
P_MD = 3  # m_D
P_RD = 4  # r_D
P_DX = 5  # dx (unstretched node spacing)
P_R0 = 6  # R_0 (constant terms of Eq. 8 only)
P_STRAIN = 7  # strain model code (strain.py)
P_COMPRESSION = 8  # tension law code (strain.py)
P_SIZE = 9


def parameter_vector(
    sys: DimensionlessSystem, dx: float, strain_model: int = 0, compression: int = 0
) -> np.ndarray:
    """The float parameter vector of the kernels (layout ``P_*``), dimensionless."""
    prm = np.zeros(P_SIZE)
    prm[P_OMEGA] = sys.omega
    prm[P_DCOSA] = sys.d_cos_alpha
    prm[P_MS] = sys.subsatellite_mass
    prm[P_MD] = sys.drum_mass
    prm[P_RD] = sys.drum_radius
    prm[P_DX] = dx
    prm[P_R0] = sys.orbit_radius
    prm[P_STRAIN] = strain_model
    prm[P_COMPRESSION] = compression
    return prm
