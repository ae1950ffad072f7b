"""A kinematic law realized through the reel: a rate loop under the motor's limits (docs/control.md).

A kinematic law prescribes the length at the end of each step, ``f(c, l, l', ..., t, dt)``;
run exactly, its torque is whatever holds the reel to it, and no torque limit can apply.
With ``control.rate_loop_gain`` g the law commands a rate instead, over the horizon
tau = 1/g::

    l'_cmd = (f(c, l, l', ..., t, tau) - l) / tau,      l'' = g (l'_cmd - l')

and the drum torque that gives that l'' through Eq. (2a), m_r l'' = q - Tr/r_D - g_r::

    Tr = r_D (q - g_r - m_r g (l'_cmd - l'))

which the steppers pass through the motor's limits (``reel.motor_command``: power, rate,
torque) like any torque law's, then integrate Eq. (2a).  Below the limits the reel follows
the commanded rate with the first-order lag 1/g; at the torque limit it falls behind.  The
law's own length function is called, so its stop at the target and its own feedback are
kept (dimensionless throughout).
"""

from __future__ import annotations

from functools import cache
from typing import Any

from numba import njit

from ..physics import reel

GAIN = reel.CONTROL.rate_loop_gain


@cache
def rate_loop_torque(length_function: Any) -> Any:
    """The torque function (:data:`tetherdyn.physics.reel.LAW_SIGNATURE`) of the rate loop
    around a kinematic law's ``length_function`` (compiled once per law, on first use)."""

    @njit(reel.LAW_SIGNATURE)
    def torque(
        c, length, rate, reel_force, mass, gravity, eps_e, r_d, time, dt
    ):  # pragma: no cover
        gain = c[GAIN]
        horizon = 1.0 / gain
        target = length_function(c, length, rate, 0.0, 0.0, 0.0, 0.0, r_d, time, horizon)
        command = (target - length) / horizon
        return r_d * (reel_force - gravity - mass * gain * (command - rate))

    return torque
