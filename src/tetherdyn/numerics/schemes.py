"""Registry of time-stepping schemes: name -> :class:`Scheme`.

Every scheme declares its order of accuracy in time and space and its stability
limit on the Courant number ``c dt / dx``; tests are parametrized over the registry.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..physics.layout import PARAMETER_COUNT
from ..physics.reel import C_SIZE
from ..physics.vector import NDIM
from . import explicit, imex
from .mesh import State


@dataclass(frozen=True)
class Workspace:
    """Preallocated arrays the kernels write into (no allocation per step)."""

    force: np.ndarray
    eps: np.ndarray
    acc: np.ndarray
    jac: np.ndarray  # implicit schemes: the persistent Jacobian factorization
    jstate: np.ndarray

    @classmethod
    def for_state(cls, state: State) -> Workspace:
        n = state.pos.shape[0]
        jstate = np.zeros(2 + NDIM * NDIM)
        jstate[0] = -1.0
        return cls(
            np.zeros((n, NDIM)),
            np.zeros(n),
            np.zeros((n, NDIM)),
            np.zeros((imex.JAC_ROWS, n, NDIM * NDIM)),
            jstate,
        )


@dataclass(frozen=True)
class Scheme:
    name: str
    order_time: int
    order_space: int
    stability_limit: float  # largest stable c dt / dx
    description: str
    _advance: Callable[..., bool]

    def advance(
        self,
        state: State,
        prm: np.ndarray,
        ctrl: np.ndarray,
        dt: float,
        n_steps: int,
        work: Workspace,
    ) -> bool:
        """Advance ``state`` in place by ``n_steps`` steps of size ``dt`` (dimensionless).

        ``ctrl`` is the control vector of a :mod:`tetherdyn.control.laws` law.  Returns
        False when the run stopped on a fault (``state.integers[I_STATUS]`` says which).
        """
        assert prm.shape == (PARAMETER_COUNT,)
        assert ctrl.shape == (C_SIZE,)
        return bool(
            self._advance(
                state.pos,
                state.vel,
                state.scalars,
                state.integers,
                prm,
                ctrl,
                dt,
                int(n_steps),
                work.force,
                work.eps,
                work.acc,
                work.jac,
                work.jstate,
            )
        )


SCHEMES: dict[str, Scheme] = {}


def register(scheme: Scheme) -> Scheme:
    SCHEMES[scheme.name] = scheme
    return scheme


register(
    Scheme(
        name="explicit",
        order_time=explicit.ORDER_TIME,
        order_space=explicit.ORDER_SPACE,
        stability_limit=1.0,
        description="central differences in space and time (the paper's scheme), lumped masses",
        _advance=explicit.advance,
    )
)


register(
    Scheme(
        name="imex",
        order_time=imex.ORDER_TIME,
        order_space=imex.ORDER_SPACE,
        stability_limit=math.inf,
        description="elastic forces implicit (linearized trapezoidal, full tangent), reel coupled",
        _advance=imex.advance_imex,
    )
)


def get_scheme(name: str) -> Scheme:
    try:
        return SCHEMES[name]
    except KeyError:
        raise KeyError(f"unknown scheme {name!r}; registered: {', '.join(SCHEMES)}") from None
