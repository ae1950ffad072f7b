"""Closed form of the static equilibrium, Eqs. (6)-(7): numpy only, no compiled code.

Dimensionless; ``x`` is the unstretched distance from the reel-out point O, ``l`` the
deployed length (see :mod:`tetherdyn.physics.equilibrium`, which re-exports these).  Kept
apart from the numba kernels so that ``tetherdyn equilibrium`` loads no numba.
"""

from __future__ import annotations

import math

import numpy as np

from ..parameters import DimensionlessSystem


def _f_terms(length, omega, d_cos_alpha, m_s):
    """``(k, num, den)`` of Eq. (7): ``k = sqrt(3) Omega`` and ``f(l) = num / den``; the one
    place the closed form is written (:func:`_f` here, and compiled for the kernels as
    :func:`tetherdyn.physics.equilibrium.equilibrium_reelout_strain`)."""
    k = math.sqrt(3.0) * omega
    kl = k * length
    num = -k * d_cos_alpha * (k * m_s * math.cos(kl) + math.sin(kl)) - 1.0
    den = k * (k * m_s * math.sin(kl) - math.cos(kl))
    return k, num, den


def _f(length: float, sys: DimensionlessSystem) -> float:
    """f(l) of Eq. (7)."""
    _, num, den = _f_terms(length, sys.omega, sys.d_cos_alpha, sys.subsatellite_mass)
    return float(num / den)


def static_elongation(length: float, x, sys: DimensionlessSystem):
    """u_e(l, x), Eq. (6) (dimensionless)."""
    k = math.sqrt(3.0) * sys.omega
    x = np.asarray(x, dtype=float)
    dca = sys.d_cos_alpha
    return _f(length, sys) * np.sin(k * x) + dca * np.cos(k * x) - x - dca


def equilibrium_strain(length: float, x, sys: DimensionlessSystem):
    """eps_e = du_e/dx, equal to the dimensionless equilibrium tension."""
    k = math.sqrt(3.0) * sys.omega
    x = np.asarray(x, dtype=float)
    return k * _f(length, sys) * np.cos(k * x) - k * sys.d_cos_alpha * np.sin(k * x) - 1.0
