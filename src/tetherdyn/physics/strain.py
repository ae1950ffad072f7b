"""Strain models and the tension law.

Dimensionless: the force unit is E_T A_T, so the tension of a segment equals
``N(strain)`` and the strain energy per unit unstretched length is ``W(strain)``.

Strain models (``model`` code):

* ``LARGE_DEFLECTION`` (0), Eq. (1): ``eps = du/ds + (1/2) (dv/ds)^2``.
* ``LINEAR`` (1): ``eps = du/ds``.  With this model the transverse force is still
  ``d/ds(N dv/ds)`` (Eq. 2e with eps = du/ds), which is *not* the gradient of an energy:
  energy is conserved only by the large-deflection model.

Tension laws (``compression`` code):

* ``COMPRESSION_ALLOWED`` (0): ``N = eps``, ``W = eps^2/2`` (the paper's model).
* ``COMPRESSION_NONE`` (1): ``N = max(eps, 0)``, ``W = max(eps, 0)^2/2`` (a tether cannot push).
"""

from __future__ import annotations

from numba import njit

LARGE_DEFLECTION = 0
LINEAR = 1
STRAIN_MODELS = {"large_deflection": LARGE_DEFLECTION, "linear": LINEAR}

COMPRESSION_ALLOWED = 0
COMPRESSION_NONE = 1
COMPRESSION_LAWS = {"allowed": COMPRESSION_ALLOWED, "none": COMPRESSION_NONE}


@njit(cache=True, inline="always")
def strain(axial_slope: float, transverse_slope: float, model: int) -> float:
    """Strain from du/ds (``axial_slope``) and dv/ds (``transverse_slope``), Eq. (1)."""
    if model == LINEAR:
        return axial_slope
    return axial_slope + 0.5 * transverse_slope * transverse_slope


@njit(cache=True, inline="always")
def tension(eps: float, compression: int) -> float:
    """Dimensionless tension N(eps) (units of E_T A_T)."""
    if compression == COMPRESSION_NONE and eps < 0.0:
        return 0.0
    return eps


@njit(cache=True, inline="always")
def energy_density(eps: float, compression: int) -> float:
    """Strain energy per unit unstretched length W(eps), with dW/deps = N(eps)."""
    if compression == COMPRESSION_NONE and eps < 0.0:
        return 0.0
    return 0.5 * eps * eps


@njit(cache=True, inline="always")
def reel_force(eps: float, transverse_slope: float, model: int, compression: int) -> float:
    """Generalized force on the deployed length l from the segment at the reel-out point.

    ``-dE/dl`` at fixed node positions, for a segment of reference length ``h = l - m dx``
    whose strain is ``eps = q/h - 1 (+ (v/h)^2/2)``: the tension at the reel-out point
    ``eps_{L-l}`` of Eq. (2a) plus the terms of second order in the strain that Eq. (2a)
    drops (ERRATA 7).
    """
    n = tension(eps, compression)
    w = energy_density(eps, compression)
    if model == LINEAR:
        return n * (1.0 + eps) - w
    return n * (1.0 + eps + 0.5 * transverse_slope * transverse_slope) - w
