"""SI front-ends of the analytic results: static equilibrium, Eqs. (6)-(7)."""

from __future__ import annotations

import numpy as np

from .errors import ConfigError
from .parameters import SystemParameters
from .physics.static import equilibrium_strain, static_elongation


def _check_length(params: SystemParameters, length: float) -> None:
    if not (0.0 < length < params.tether_length):
        raise ConfigError(
            "length",
            f"{length:g} m is outside (0, tether_length) = (0, {params.tether_length:g}) m",
        )


def static_elongation_m(params: SystemParameters, length: float, x=None):
    """u_e(l, x) in m, Eq. (6); ``x`` (m from the reel-out point) defaults to the subsatellite."""
    _check_length(params, length)
    s = params.scaling
    xs = length if x is None else np.asarray(x, dtype=float)
    return s.to_si(
        static_elongation(length / s.length, xs / s.length, params.dimensionless()), "length"
    )


def equilibrium_tension_n(params: SystemParameters, length: float, x):
    """Equilibrium tension E_T A_T du_e/dx in N at ``x`` (m from the reel-out point)."""
    _check_length(params, length)
    s = params.scaling
    eps = equilibrium_strain(
        length / s.length, np.asarray(x, dtype=float) / s.length, params.dimensionless()
    )
    return eps * params.axial_stiffness


def equilibrium_summary(params: SystemParameters, length: float) -> dict[str, float]:
    """The numbers of ``tetherdyn equilibrium``: elongation (m) and tensions (N)."""
    return {
        "length_m": float(length),
        "elongation_subsatellite_m": float(static_elongation_m(params, length)),
        "tension_reelout_N": float(equilibrium_tension_n(params, length, 0.0)),
        "tension_subsatellite_N": float(equilibrium_tension_n(params, length, length)),
    }
