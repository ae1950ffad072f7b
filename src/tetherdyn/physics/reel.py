"""Reel drum dynamics, Eq. (2a), and the compiled interface of the drum-control laws.

Compiled functions the time steppers call every step.  Dimensionless: torque unit
E_T A_T L, force unit E_T A_T, length unit L, time unit L / c.  The two terms of Eq. (2a)
that the environment and the static equilibrium give are written where those are: the
gravity-gradient force G(l) of the wound tether,
:func:`tetherdyn.physics.environment.reel_gravity_force`, and the equilibrium strain at O,
:func:`tetherdyn.physics.equilibrium.equilibrium_reelout_strain`.

The laws themselves (their settings, parameters and compiled functions) live in
:mod:`tetherdyn.control`; the steppers see a law only through :class:`ReelControl`:

* ``vector``, a float vector of ``CONTROL_SIZE`` entries: a header common to every law
  (``CONTROL.kinematic``, ``CONTROL.held``, ``CONTROL.dissipation``, ``CONTROL.torque_limit``) and the law's own
  parameters from ``len(CONTROL)`` on;
* ``functions``, two compiled functions of the one signature :data:`LAW_SIGNATURE`::

      f(c, l, l', q, m_r, g_r, q_e, r_D, t, dt) -> float

  with ``c`` the vector, ``l`` the deployed length, ``l'`` the reel rate, ``q`` the
  reel force -dE/dl (the work-conjugate tension at the reel-out point), ``m_r`` the
  reel mass m_D/2 + 1 - l, ``g_r`` the wound tether's gravity term of Eq. (2a), ``q_e``
  the equilibrium value of ``q`` at l, ``r_D`` the drum radius, ``t`` the time and
  ``dt`` the step.  ``functions[0]`` is the drum torque Tr of a dynamic law (the
  steppers limit it to ``c[CONTROL.torque_limit]`` and integrate Eq. (2a)); ``functions[1]``
  is the deployed length at ``t + dt`` of a kinematic law (l' prescribed, Eq. (2a) not
  integrated: the torque reported is the one that holds the reel).  The steppers call
  one or the other as ``c[CONTROL.kinematic]`` says (none when ``c[CONTROL.held]``: the length is
  held) and know nothing else of any law.

The steppers receive the functions as their addresses (``ReelControl.addresses``, an
int64 array: as cheap to pass from Python as any array) and turn them into numba
first-class functions with :func:`law_functions`; a call is one indirect call, and the
steppers are compiled once (and cached) for every law (docs/control.md).
"""

from __future__ import annotations

import math
import warnings
from typing import NamedTuple

import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.core.errors import NumbaExperimentalFeatureWarning
from numba.experimental.function_type import _get_jit_address, _get_wrapper_address
from numba.extending import intrinsic

from .layout import slots

# first-class function values (the laws' compiled functions passed to the steppers) are
# marked experimental by numba; the feature used here (a tuple of functions of one
# explicit signature, called by address) is measured and tested (docs/control.md)
warnings.filterwarnings(
    "ignore", message=".*First-class function type", category=NumbaExperimentalFeatureWarning
)

# header of the control vector, common to every law
CONTROL = slots(
    "ControlHeader",
    kinematic="1: l' prescribed (functions[1] gives l); 0: torque law (functions[0])",
    held="1: a kinematic law that holds the length (l' = 0): no call, l stays as it is",
    dissipation="k of dM/dt = -k l'^2 (Eq. 16), integrated by the steppers; 0: no M",
    torque_limit="|Tr| limit (inf: none)",
    rate_limit="|l'| limit (inf: none)",
    power_limit="|Tr l' / r_D| limit (inf: none)",
    motor_efficiency="electrical -> mechanical efficiency when the motor drives (P > 0)",
    regenerative_efficiency="mechanical -> electrical efficiency when it brakes (P < 0; 0: none)",
    observes="1: the law reads the observation slots below (the steppers fill them); 0: not",
    libration="observation: in-plane libration Theta of the chord O -> subsatellite (rad)",
    libration_rate="observation: Theta' (dimensionless rate)",
    out_of_plane="observation: out-of-plane angle phi of the chord (rad; 0 in a planar run)",
    out_of_plane_rate="observation: phi' (dimensionless rate; 0 in a planar run)",
    rate_loop_gain="g of a kinematic law realized by the rate loop l'' = g (l'_cmd - l') (0: ideal)",
)
#: Length of the control vector: the header (``len(CONTROL)`` slots), then the law's own
#: parameters from slot ``len(CONTROL)`` on.
CONTROL_SIZE = 32

#: The signature of every law function: (c, l, l', q, m_r, g_r, q_e, r_D, t, dt) -> float.
LAW_SIGNATURE = types.float64(types.float64[::1], *([types.float64] * 9))
LAW_FUNCTION = types.FunctionType(LAW_SIGNATURE)


class ReelControl(NamedTuple):
    """What a stepper needs of a control law: its vector and its two compiled functions
    (torque, length), also as their addresses (2, 3) for the steppers."""

    vector: np.ndarray
    functions: tuple
    addresses: np.ndarray

    @classmethod
    def of(cls, vector: np.ndarray, torque_function, length_function) -> ReelControl:
        """From the vector and two numba functions compiled with :data:`LAW_SIGNATURE`."""
        functions = (torque_function, length_function)
        addresses = np.array([function_address(f) for f in functions], dtype=np.int64)
        return cls(vector, functions, addresses)


def function_address(function) -> tuple[int, int, int]:
    """(C wrapper, Python object, native) addresses of a numba function of
    :data:`LAW_SIGNATURE`: what numba's first-class function value holds.  The function
    is compiled for the signature here, on first use (from numba's cache), not when its
    module is imported: validating a scenario needs the laws' settings, not their code."""
    if LAW_SIGNATURE.args not in function.overloads:
        function.compile(LAW_SIGNATURE.args)
    return (
        _get_wrapper_address(function, LAW_SIGNATURE),
        id(function),
        _get_jit_address(function, LAW_SIGNATURE),
    )


@intrinsic
def _law_function(typingctx, c_addr, py_addr, jit_addr):
    """A first-class function of :data:`LAW_SIGNATURE` from its three addresses."""

    def codegen(context, builder, signature, args):
        value = cgutils.create_struct_proxy(LAW_FUNCTION)(context, builder)
        voidptr = context.get_value_type(types.voidptr)
        value.c_addr = builder.inttoptr(args[0], voidptr)
        value.py_addr = builder.inttoptr(args[1], voidptr)
        value.jit_addr = builder.inttoptr(args[2], voidptr)
        return value._getvalue()

    return LAW_FUNCTION(types.int64, types.int64, types.int64), codegen


@njit(cache=True)
def law_functions(addresses):
    """(torque function, length function) of a law from ``ReelControl.addresses``."""
    a = addresses
    return (
        _law_function(a[0, 0], a[0, 1], a[0, 2]),
        _law_function(a[1, 0], a[1, 1], a[1, 2]),
    )


@njit(cache=True)  # compiled for LAW_SIGNATURE on first use (function_address)
def no_torque(c, length, rate, reel_force, mass, gravity, eps_e, r_d, time, dt):
    """Torque function of a kinematic law (never called: the reel is not integrated)."""
    return 0.0


@njit(cache=True)  # compiled for LAW_SIGNATURE on first use (function_address)
def held_length(c, length, rate, reel_force, mass, gravity, eps_e, r_d, time, dt):
    """Length function of a held reel (and of a dynamic law, where it is never called)."""
    return length


def held_reel() -> ReelControl:
    """The reel locked at its length (l' = 0): stationkeeping without a law object."""
    c = np.zeros(CONTROL_SIZE)
    c[CONTROL.kinematic] = 1.0
    c[CONTROL.held] = 1.0
    c[CONTROL.torque_limit] = math.inf
    c[CONTROL.rate_limit] = math.inf
    c[CONTROL.power_limit] = math.inf
    c[CONTROL.motor_efficiency] = 1.0
    return ReelControl.of(c, no_torque, held_length)


@njit(cache=True)
def observe(c: np.ndarray, pos: np.ndarray, vel: np.ndarray) -> None:
    """Write the chord's angles and rates into the observation slots of the control vector
    ``c`` when its law reads them (``c[CONTROL.observes]``; otherwise nothing is done).

    The chord from O to the subsatellite (node 0, position relative to O): Theta =
    atan2(Y_0, X_0), phi = atan2(Z_0, (X_0^2 + Y_0^2)^(1/2)) (3D.28) and their rates, as the
    recorded series ``libration``, ``libration_out_of_plane`` (and their rates) define them.
    """
    if c[CONTROL.observes] == 0.0:
        return
    x, y = pos[0, 0], pos[0, 1]
    rxy2 = x * x + y * y
    c[CONTROL.libration] = math.atan2(y, x)
    c[CONTROL.libration_rate] = (x * vel[0, 1] - y * vel[0, 0]) / rxy2
    if pos.shape[1] == 3:
        z = pos[0, 2]
        rxy = math.sqrt(rxy2)
        radial = x * vel[0, 0] + y * vel[0, 1]
        c[CONTROL.out_of_plane] = math.atan2(z, rxy)
        c[CONTROL.out_of_plane_rate] = (rxy2 * vel[0, 2] - z * radial) / (rxy * (rxy2 + z * z))


@njit(cache=True)
def reel_mass(length: float, drum_mass: float) -> float:
    """Inertia of drum and wound tether on the reel coordinate, m_D/2 + 1 - l (Eq. 2a)."""
    return 0.5 * drum_mass + 1.0 - length


@njit(cache=True)
def limited_command(
    torque: float, limit: float, reel_force: float, mass: float, gravity: float, r_d: float
) -> tuple[float, float, bool]:
    """(drum torque Tr, reel acceleration l'', saturated): ``torque`` limited to ``|Tr| <= limit``.

    Eq. (2a): ``mass l'' + gravity - reel_force + Tr / r_D = 0`` with ``reel_force`` the
    discrete, work-conjugate tension at the reel-out point (``-dE/dl``, eps_{L-l} to
    leading order; docs/model.md, pitfall P6) and ``mass = m_D/2 + 1 - l``.
    """
    saturated = False
    if torque > limit:
        torque = limit
        saturated = True
    elif torque < -limit:
        torque = -limit
        saturated = True
    return torque, (reel_force - torque / r_d - gravity) / mass, saturated


@njit(cache=True)
def motor_command(
    torque: float,
    c: np.ndarray,
    rate: float,
    reel_force: float,
    mass: float,
    gravity: float,
    r_d: float,
) -> tuple[float, float, bool]:
    """(drum torque Tr, reel acceleration l'', saturated): a torque law's ``torque`` within
    the motor's limits of the control vector ``c``, then Eq. (2a) (:func:`limited_command`).

    In order: the power limit ``|Tr l' / r_D| <= P_max`` (a torque limit ``P_max r_D / |l'|``);
    the rate limit ``|l'| <= v_max`` (at or beyond it a torque that would drive ``|l'|``
    further is replaced by the one that holds the rate, l'' = 0, which may exceed the power
    limit: the rate limit stops the runaway a braking power limit would start); the torque
    limit ``|Tr| <= limit`` last (the motor's physical limit).  With every limit infinite
    the result is :func:`limited_command`'s, bit for bit.
    """
    saturated = False
    p_max = c[CONTROL.power_limit]
    if abs(torque) * abs(rate) > p_max * r_d:  # never with p_max = inf
        torque = math.copysign(p_max * r_d / abs(rate), torque)
        saturated = True
    v_max = c[CONTROL.rate_limit]
    if abs(rate) >= v_max:  # never with v_max = inf
        acc = (reel_force - torque / r_d - gravity) / mass
        if acc * rate > 0.0:
            torque = r_d * (reel_force - gravity)
            saturated = True
    torque, acc, sat = limited_command(
        torque, c[CONTROL.torque_limit], reel_force, mass, gravity, r_d
    )
    return torque, acc, saturated or sat


@njit(cache=True)
def electrical_power(torque: float, rate: float, r_d: float, c: np.ndarray) -> float:
    """Electrical power the motor draws (> 0) or returns (< 0) at drum torque Tr and reel rate
    l': P = -Tr l' / r_D mechanical (> 0 when the motor does work on the system), P / eta when
    driving, P eta_regen when braking (0 without regeneration)."""
    p = -torque * rate / r_d
    if p > 0.0:
        return p / c[CONTROL.motor_efficiency]
    return p * c[CONTROL.regenerative_efficiency]
