"""The parameters that every compiled kernel receives: one named tuple, defined here once.

:class:`Parameters` holds the dimensionless constants of a run (SI converted to the paper's
units beforehand) by name; the kernels read ``prm.omega``, ``prm.dx``, ... (numba passes it
by value, its fields in registers).  The compiled entry points that Python calls every
output interval (the schemes' ``advance``, the recorder) take the same values as a flat
float vector in field order (:func:`parameter_vector`; numba types a float array in a
fraction of the time it takes for a named tuple) and unpack it at entry (:func:`unpack`).
The environment's parameters (``omega``, ``d_cos_alpha``) are read only by
:mod:`tetherdyn.physics.environment`; a new physical term adds its field here.
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any, NamedTuple

import numpy as np
from numba import njit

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
    #: the reference orbit of an eccentric run (:func:`tetherdyn.physics.environment.kepler_vector`,
    #: float array) or None: the circular orbit at ``omega`` (its kernels compile without the
    #: eccentric terms; environment)
    orbit: Any = None


#: Number of float parameters (the length of the flat vector; ``orbit`` is passed beside it).
PARAMETER_COUNT = len(Parameters._fields) - 1


def parameters(
    sys: DimensionlessSystem,
    dx: float,
    strain_model: int = 0,
    compression: int = 0,
    orbit: np.ndarray | None = None,
) -> Parameters:
    """The kernel parameters of a run (dimensionless; ``orbit`` as :attr:`Parameters.orbit`)."""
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
        orbit=orbit,
    )


def parameter_vector(
    sys: DimensionlessSystem, dx: float, strain_model: int = 0, compression: int = 0
) -> np.ndarray:
    """:func:`parameters` as the flat float vector (field order) of the compiled entry points
    (without ``orbit``, which they take beside it)."""
    return np.array(
        parameters(sys, dx, strain_model, compression)[:PARAMETER_COUNT], dtype=np.float64
    )


def parameters_of(vector: np.ndarray, orbit: np.ndarray | None = None) -> Parameters:
    """:class:`Parameters` from the flat vector and the orbit (Python side of :func:`unpack`)."""
    v = [float(x) for x in vector]
    return Parameters(v[0], v[1], v[2], v[3], v[4], v[5], v[6], int(v[7]), int(v[8]), orbit)


@njit(cache=True, inline="always")
def unpack(v, orbit):
    """:class:`Parameters` from the flat vector in field order and the orbit (None or the
    eccentric orbit's vector: a compile-time distinction, the compiled entry points)."""
    return Parameters(v[0], v[1], v[2], v[3], v[4], v[5], v[6], int(v[7]), int(v[8]), orbit)


def slots(typename: str, **docs: str) -> Any:
    """A layout of a flat kernel vector, defined once: a named tuple whose fields are the
    consecutive slot indices 0, 1, ... in the order given, ``docs`` saying what each slot
    holds (kept as the class attribute ``docs``).  Numba reads a global layout's fields as
    compile-time constants, so ``vec[SCALARS.time]`` compiles to the load that a literal
    index gives, and ``len(SCALARS)`` is the vector's length."""
    cls = namedtuple(typename, list(docs))  # type: ignore[misc]
    setattr(cls, "docs", dict(docs))  # noqa: B010 (a class attribute of a generated class)
    return cls(*range(len(docs)))
