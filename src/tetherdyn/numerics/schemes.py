"""Registry of time-stepping schemes: name -> :class:`Scheme`.

Every scheme declares its order of accuracy in time and space and its stability
limit on the Courant number ``c dt / dx``; tests are parametrized over the registry.
A scheme's kernel module is imported when the scheme is first used (a run imports only the
kernels of its own scheme).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from types import ModuleType

import numpy as np

from ..physics.reel import C_SIZE
from ..physics.tether import P_SIZE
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
        jstate = np.zeros(6)
        jstate[0] = -1.0
        return cls(np.zeros((n, 2)), np.zeros(n), np.zeros((n, 2)), np.zeros((6, n, 4)), jstate)


@dataclass(frozen=True)
class Scheme:
    name: str
    stability_limit: float  # largest stable c dt / dx
    description: str
    module: str  # the kernel's module, imported on first use (".name": in tetherdyn.numerics)
    kernel: str  # the kernel: advance(pos, vel, scalars, integers, prm, ctrl, dt, n, work...)

    def _module(self) -> ModuleType:
        return importlib.import_module(self.module, __package__)

    @property
    def order_time(self) -> int:
        """Order of accuracy in time (the kernel module's ``ORDER_TIME``)."""
        return int(self._module().ORDER_TIME)

    @property
    def order_space(self) -> int:
        """Order of accuracy in space (the kernel module's ``ORDER_SPACE``)."""
        return int(self._module().ORDER_SPACE)

    @cached_property
    def _advance(self) -> Callable[..., bool]:
        kernel: Callable[..., bool] = getattr(self._module(), self.kernel)
        return kernel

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
        assert prm.shape == (P_SIZE,)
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
        stability_limit=1.0,
        description="central differences in space and time (the paper's scheme), lumped masses",
        module=".explicit",
        kernel="advance",
    )
)


register(
    Scheme(
        name="imex",
        stability_limit=math.inf,
        description="elastic forces implicit (linearized trapezoidal, full tangent), reel coupled",
        module=".imex",
        kernel="advance_imex",
    )
)


def get_scheme(name: str) -> Scheme:
    try:
        return SCHEMES[name]
    except KeyError:
        raise KeyError(f"unknown scheme {name!r}; registered: {', '.join(SCHEMES)}") from None
