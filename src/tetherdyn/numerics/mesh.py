"""Lagrangian mesh in the material coordinate and the state of the discrete system.

Node ``j`` is the material point at unstretched distance ``j dx`` from the
subsatellite; it is deployed when it lies at least ``dx`` inside the reel-out point,
so the segment next to the reel-out point has reference length ``h`` in ``[dx, 2 dx)``
(a shorter one would break the explicit stability limit, ERRATA pitfalls).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..parameters import DimensionlessSystem
from ..physics.equilibrium import discrete_equilibrium
from ..physics.tether import last_deployed_node, node_count
from ..physics.vector import NDIM

#: Layout of State.scalars: one record (a structured array of length 1) of the float state
#: besides the nodes; the kernels read and write ``scalars[0].time`` etc.
SCALARS = np.dtype(
    [
        ("time", np.float64),
        ("length", np.float64),  # deployed length l
        ("rate", np.float64),  # reel rate l'
        ("dissipation", np.float64),  # integral of k l'^2 dt (mission function law), Eq. (16)
        ("reel_work", np.float64),  # integral of (-dE/dl) l' dt: work of the tether on the reel
        (
            "inflow",
            np.float64,
        ),  # integral of l' (l'^2/2 + inflow potential) dt: energy carried in at O
        ("torque", np.float64),  # drum torque at the last step
        ("torque_integral", np.float64),  # integral of the drum torque over time (interval means)
    ]
)
#: Layout of State.integers (the same, integer counters and flags).
INTEGERS = np.dtype(
    [
        ("m", np.int64),  # last deployed node
        ("step", np.int64),
        ("activations", np.int64),
        ("deactivations", np.int64),
        ("saturated", np.int64),  # steps with the torque at its limit
        ("status", np.int64),  # STATUS_* below
        ("node_steps", np.int64),  # sum over steps of the deployed node count (node updates)
    ]
)


STATUS_OK = 0
STATUS_NONFINITE = 1
STATUS_REELED_IN = 2  # fewer than two segments left
STATUS_REELED_OUT = 3  # no undeployed node left
STATUS_MESSAGES = {
    STATUS_OK: "",
    STATUS_NONFINITE: "a non-finite value (NaN or inf) appeared in the state",
    STATUS_REELED_IN: "the tether was reeled fully in",
    STATUS_REELED_OUT: "the tether was reeled fully out",
}

#: Hysteresis of node activation: the reel-out segment h stays in [(1-eta) dx, (2+eta) dx].
ACTIVATION_HYSTERESIS = 0.05


@dataclass
class State:
    """State of the discrete system at one time level (dimensionless).

    ``pos``/``vel``: (n_nodes, NDIM) node positions relative to O and velocities in the
    orbital frame; ``scalars`` (one record of :data:`SCALARS`: time, deployed length l, reel
    rate l', running integrals, last torque); ``integers`` (one record of :data:`INTEGERS`:
    m = last deployed node, step count, node activations/deactivations, saturated steps,
    status).
    """

    pos: np.ndarray
    vel: np.ndarray
    scalars: np.ndarray = field(default_factory=lambda: np.zeros(1, dtype=SCALARS))
    integers: np.ndarray = field(default_factory=lambda: np.zeros(1, dtype=INTEGERS))

    @property
    def time(self) -> float:
        return float(self.scalars["time"][0])

    @property
    def length(self) -> float:
        return float(self.scalars["length"][0])

    @property
    def length_rate(self) -> float:
        return float(self.scalars["rate"][0])

    @property
    def m(self) -> int:
        return int(self.integers["m"][0])

    @property
    def step(self) -> int:
        return int(self.integers["step"][0])

    def copy(self) -> State:
        return State(self.pos.copy(), self.vel.copy(), self.scalars.copy(), self.integers.copy())


def initial_state(
    sys: DimensionlessSystem,
    dx: float,
    length: float,
    *,
    length_rate: float = 0.0,
    libration: float = 0.0,
    libration_rate: float = 0.0,
    u_factor: float = 1.0,
    v_modes: tuple[float, ...] = (),
    u_profile: np.ndarray | None = None,
) -> State:
    """Build the state from the paper's variables (Eqs. 20-21).

    ``u = u_factor * u_e`` (discrete equilibrium on this mesh) unless ``u_profile``
    (u at nodes 0..m) is given; ``v = sum_n A_n sin(n pi x / l)`` with amplitudes
    ``v_modes`` (dimensionless); du/dt = dv/dt = 0 at fixed material points.
    """
    n = node_count(dx)
    m = last_deployed_node(length, dx)
    x = length - dx * np.arange(m + 1)
    if u_profile is None:
        q_e = discrete_equilibrium(length, m, dx, sys)
        u = u_factor * (q_e - x)
    else:
        u = np.asarray(u_profile, dtype=float)
    v = np.zeros(m + 1)
    for k, amp in enumerate(v_modes, start=1):
        v += amp * np.sin(k * math.pi * x / length)
    v[0] = 0.0
    q = x + u
    c, s = math.cos(libration), math.sin(libration)
    e_x = (c, s)  # the tether frame at the libration angle (in the orbit plane)
    e_y = (-s, c)
    pos = np.zeros((n, NDIM))
    vel = np.zeros((n, NDIM))
    # relative velocity (l' + u_t - v Theta') e_x + (v_t + (x + u) Theta') e_y, Eq. (8)
    va = length_rate - v * libration_rate
    vt = q * libration_rate
    for k in range(2):
        pos[: m + 1, k] = q * e_x[k] + v * e_y[k]
        vel[: m + 1, k] = va * e_x[k] + vt * e_y[k]
    state = State(pos=pos, vel=vel)
    state.scalars["length"][0] = length
    state.scalars["rate"][0] = length_rate
    state.integers["m"][0] = m
    return state
