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
    drops (docs/model.md, correction E7).
    """
    n = tension(eps, compression)
    w = energy_density(eps, compression)
    if model == LINEAR:
        return n * (1.0 + eps) - w
    return n * (1.0 + eps + 0.5 * transverse_slope * transverse_slope) - w


@njit(cache=True, inline="always")
def tension_slope(eps: float, compression: int) -> float:
    """dN/deps: 1, or 0 on the compressed side of the ``none`` law."""
    if compression == COMPRESSION_NONE and eps < 0.0:
        return 0.0
    return 1.0


@njit(cache=True, inline="always")
def segment_tangent(
    eps: float, transverse_slope: float, delta: float, model: int, compression: int
) -> tuple[float, float, float, float]:
    """Tangent stiffness of one segment in the tether frame.

    Derivatives of the segment's pull on its subsatellite-side node, (N, N dv/ds), with
    respect to that node's (q, v), for a segment of reference length ``delta``:
    ``(dN/dq, dN/dv, d(N t)/dq, d(N t)/dv)``; the other node enters with the opposite
    sign.  For the large-deflection strain this is the Hessian of W(eps) delta.
    """
    n = tension(eps, compression)
    w2 = tension_slope(eps, compression)
    t = transverse_slope
    tl = t if model == LARGE_DEFLECTION else 0.0
    return w2 / delta, w2 * tl / delta, w2 * t / delta, (w2 * t * tl + n) / delta


@njit(cache=True, inline="always")
def reel_force_gradient(
    eps: float, transverse_slope: float, h: float, model: int, compression: int
) -> tuple[float, float, float, float, float]:
    """Derivatives of the reel-out segment's forces (node m at (q, v), O fixed, length h).

    Returns ``(dQ/dq, dQ/dv, dQ/dh, dFq/dh, dFv/dh)``: ``Q = reel_force`` and
    ``(Fq, Fv) = -(N, N t)`` the force on node m in the tether frame.
    """
    n = tension(eps, compression)
    w2 = tension_slope(eps, compression)
    t = transverse_slope
    if model == LINEAR:
        g = w2 * (1.0 + eps)
        return g / h, 0.0, -g * (1.0 + eps) / h, g / h, (g + n) * t / h
    g = w2 * (1.0 + eps + 0.5 * t * t)
    return (
        g / h,
        (g + n) * t / h,
        -(g * (1.0 + eps + 0.5 * t * t) + n * t * t) / h,
        g / h,
        (g + n) * t / h,
    )
