"""Registry of time-stepping schemes: name -> :class:`Scheme`.

Every scheme declares its facts here, and configuration and driver ask it instead of
keeping copies: its order of accuracy in time and space, its stability limit on the
Courant number ``c dt / dx``, its limit on the transverse Courant number ``c_t dt / dx``
(accepted, and accurate), hence its largest accepted step, and its check of a running
state (:meth:`Scheme.check_state`).  Tests are parametrized over the registry.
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

from ..physics.force_terms import ForceSet, no_forces
from ..physics.layout import PARAMETER_COUNT
from ..physics.reel import (
    CONTROL_SIZE,
    ReelControl,
)
from .mesh import JAC_ROWS, State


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
        n, ndim = state.pos.shape
        jstate = np.zeros(2 + ndim * ndim)
        jstate[0] = -1.0
        return cls(
            np.zeros((n, ndim)),
            np.zeros(n),
            np.zeros((n, ndim)),
            np.zeros((JAC_ROWS, n, ndim * ndim)),
            jstate,
        )


@dataclass(frozen=True)
class Scheme:
    """A time-stepping scheme and its facts (dimensionless Courant numbers, SI steps)."""

    name: str
    stability_limit: float  # largest stable c dt / dx
    description: str
    module: str  # the kernel's module, imported on first use (".name": in tetherdyn.numerics)
    kernel: str  # the kernel: advance(pos, vel, scalars, integers, prm, ctrl, laws, dt, ...)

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

    @cached_property
    def _advance_3d(self) -> Callable[..., bool]:
        if not self.kernel_3d:
            raise NotImplementedError(f"the {self.name} scheme has no 3-D kernel")
        kernel: Callable[..., bool] = getattr(self._module(), self.kernel_3d)
        return kernel

    @property
    def three_dimensional(self) -> bool:
        """Whether the scheme has a 3-D kernel (out-of-plane motion, docs/model_3d.md)."""
        return bool(self.kernel_3d)

    #: the kernel of 3-D states (node arrays with a Z column); '' when there is none
    kernel_3d: str = ""
    #: largest accepted transverse Courant number c_t dt / dx, and why (inf: none)
    transverse_limit: float = math.inf
    transverse_limit_reason: str = ""
    #: transverse Courant number above which transverse waves lose accuracy (advice only)
    accurate_transverse_limit: float = math.inf
    #: transverse Courant number of the scheme's default step (None: the paper's step
    #: scaled with dx, 0.0365 s x dx / 250 m)
    default_transverse_courant: float | None = None

    def largest_step(self, dx: float, wave_speed: float, transverse_wave_speed: float) -> float:
        """Largest accepted time step (s) for node spacing ``dx`` (m) and the wave speeds
        c (longitudinal) and c_t (transverse, largest along the run) in m/s."""
        dt = self.stability_limit * dx / wave_speed
        if transverse_wave_speed > 0.0:
            dt = min(dt, self.transverse_limit * dx / transverse_wave_speed)
        return dt

    def default_step(
        self, dx: float, interval: float, transverse_wave_speed: float
    ) -> float | None:
        """The scheme's own default step (s) for node spacing ``dx`` (m), output interval
        ``interval`` (s) and c_t (m/s), or None when it takes the paper's step scaled with dx.

        The largest whole fraction ``interval / n`` of the output interval whose transverse
        Courant number is at most :attr:`default_transverse_courant`, so that output times
        fall on the requested grid.
        """
        if self.default_transverse_courant is None:
            return None
        if transverse_wave_speed > 0.0:
            dt_max = self.default_transverse_courant * dx / transverse_wave_speed
        else:
            dt_max = math.inf
        return interval / max(1, math.ceil(interval / dt_max))

    def step_refusal(
        self, dt: float, dx: float, wave_speed: float, transverse_wave_speed: Callable[[], float]
    ) -> str:
        """Why the step ``dt`` (s) is refused at ``dx`` (m), or '' when it is accepted.

        ``transverse_wave_speed()`` gives c_t (m/s); it is evaluated only by a scheme with a
        transverse limit.
        """
        if math.isfinite(self.transverse_limit):
            c_t = transverse_wave_speed()
            ct = c_t * dt / dx
            if ct > self.transverse_limit:
                dt_max = self.transverse_limit * dx / c_t
                return (
                    f"transverse Courant number c_t dt/dx = {ct:.3g} exceeds the limit "
                    f"{self.transverse_limit:g} of the {self.name} scheme "
                    f"({self.transverse_limit_reason}): dt <= {dt_max:.3g} s for dx = {dx:g} m"
                )
        courant = dt * wave_speed / dx
        limit = self.stability_limit
        if courant > limit:
            return (
                f"Courant number c dt/dx = {courant:.4g} exceeds the stability limit {limit:g} of the "
                f"{self.name} scheme (dt <= {limit * dx / wave_speed:.4g} s for dx = {dx:g} m)"
            )
        return ""

    def step_advice(self, dt: float, dx: float, transverse_wave_speed: Callable[[], float]) -> str:
        """Advice on an accepted step ``dt`` (s) that loses accuracy, or ''."""
        if not math.isfinite(self.accurate_transverse_limit):
            return ""
        ct = transverse_wave_speed() * dt / dx
        if ct <= self.accurate_transverse_limit:
            return ""
        return (
            f"numerics.dt = {dt:.3g} s: transverse Courant number {ct:.2f} "
            f"> {self.accurate_transverse_limit:g}; the {self.name} scheme stays stable but "
            f"transverse waves lose accuracy (see docs/performance.md, accuracy against dt)"
        )

    def check_state(
        self, courant: float, strain_max: float, slope_max: float, large_deflection: bool
    ) -> str:
        """Check of a running state at an output time: '' or why the run cannot go on.

        ``courant`` is c dt / dx, ``strain_max`` the largest strain and ``slope_max`` the
        largest transverse slope dv/ds on the interior segments.
        """
        return ""

    def advance(
        self,
        state: State,
        prm: np.ndarray,
        ctrl: ReelControl,
        dt: float,
        n_steps: int,
        work: Workspace,
        forces: ForceSet | None = None,
        orbit: np.ndarray | None = None,
    ) -> bool:
        """Advance ``state`` in place by ``n_steps`` steps of size ``dt`` (dimensionless).

        ``ctrl`` is the compiled control law (:class:`tetherdyn.physics.reel.ReelControl`,
        from a :mod:`tetherdyn.control` law); ``forces`` the configured force terms
        (:class:`tetherdyn.physics.force_terms.ForceSet`; None: none); ``orbit`` the eccentric
        reference orbit (``physics.layout.Parameters.orbit``; None: the circular orbit, whose
        kernels compile without the eccentric terms).  Returns False when
        the run stopped on a fault (``state.integers[INTEGERS.status]`` says which).  A state
        with a Z column runs the scheme's 3-D kernel.
        """
        if forces is None:
            forces = _NO_FORCES
        assert prm.shape == (PARAMETER_COUNT,)
        assert ctrl.vector.shape == (CONTROL_SIZE,)
        kernel = self._advance_3d if state.pos.shape[1] == 3 else self._advance
        return bool(
            kernel(
                state.pos,
                state.vel,
                state.scalars,
                state.integers,
                prm,
                ctrl.vector,
                ctrl.addresses,
                dt,
                int(n_steps),
                work.force,
                work.eps,
                work.acc,
                work.jac,
                work.jstate,
                # no force terms: None, so the kernels compile without their branches
                forces.data if forces.n_terms else None,
                forces.rows if forces.n_terms else None,
                orbit,
            )
        )


@dataclass(frozen=True)
class ExplicitScheme(Scheme):
    """The explicit scheme: its stability limit also binds the wave speed that large
    transverse slopes raise (:meth:`check_state`)."""

    def check_state(
        self, courant: float, strain_max: float, slope_max: float, large_deflection: bool
    ) -> str:
        """Effective Courant number of the large-deflection strain: '' or the fault.

        Large slopes raise the longitudinal wave speed: the largest eigenvalue of the
        segment Hessian [[1, t], [t, eps + t^2]] is about 1 + t^2 (docs/model.md 4.6); the
        linear model's tangent [[1, 0], [t, N]] keeps the axial wave speed 1.
        """
        if not large_deflection:
            return ""
        slope, eps = slope_max, strain_max
        lam = 0.5 * (1 + eps + slope**2 + math.sqrt((1 - eps - slope**2) ** 2 + 4 * slope**2))
        effective = courant * math.sqrt(lam)
        if effective > self.stability_limit:
            return (
                f"{self.name} stability limit exceeded: transverse slope dv/ds = {slope:.3g} "
                f"raises the wave speed, effective Courant number {effective:.5f} > "
                f"{self.stability_limit:g} "
                f'(use a smaller numerics.courant or numerics.scheme = "imex")'
            )
        return ""


#: The force set of a run without force terms.
_NO_FORCES = no_forces()

SCHEMES: dict[str, Scheme] = {}


def register(scheme: Scheme) -> Scheme:
    SCHEMES[scheme.name] = scheme
    return scheme


register(
    ExplicitScheme(
        name="explicit",
        stability_limit=1.0,
        description="central differences in space and time (the paper's scheme), lumped masses",
        module=".explicit",
        kernel="advance",
        kernel_3d="advance_3d",
    )
)


register(
    Scheme(
        name="imex",
        stability_limit=math.inf,
        description="elastic forces implicit (linearized trapezoidal, full tangent), reel coupled",
        module=".imex",
        kernel="advance_imex",
        kernel_3d="advance_imex_3d",
        # the paper's retrieval runs at 2.0 and diverges at 4.1
        transverse_limit=3.0,
        transverse_limit_reason="beyond it its Newton iterations stop converging",
        # up to 1 the paper's headline numbers stay within 2 % of the explicit scheme
        accurate_transverse_limit=1.0,
        # the default step: every headline number of both paper runs holds at 0.5
        # (docs/performance.md, accuracy against dt)
        default_transverse_courant=0.5,
    )
)


def get_scheme(name: str) -> Scheme:
    try:
        return SCHEMES[name]
    except KeyError:
        raise KeyError(f"unknown scheme {name!r}; registered: {', '.join(SCHEMES)}") from None
