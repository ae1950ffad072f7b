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

_TOL = 1e-9


def node_count(dx: float) -> int:
    """Number of mesh nodes covering the whole tether (dimensionless length 1)."""
    return math.floor(1.0 / dx + _TOL) + 1


def last_deployed_node(length: float, dx: float) -> int:
    """Index m of the deployed node nearest the reel-out point (h = l - m dx in [dx, 2dx))."""
    m = math.floor(length / dx + _TOL) - 1
    if m < 0:
        raise ValueError("the deployed length must be at least one mesh spacing dx")
    return m


@dataclass
class State:
    """State of the discrete system at one time level (dimensionless).

    ``pos``/``vel``: (n_nodes, 2) node positions relative to O and velocities in the
    orbital frame; ``scalars`` = [time, deployed length l, length rate l'];
    ``integers`` = [m (last deployed node), step count].
    """

    pos: np.ndarray
    vel: np.ndarray
    scalars: np.ndarray = field(default_factory=lambda: np.zeros(3))
    integers: np.ndarray = field(default_factory=lambda: np.zeros(2, dtype=np.int64))

    @property
    def time(self) -> float:
        return float(self.scalars[0])

    @property
    def length(self) -> float:
        return float(self.scalars[1])

    @property
    def length_rate(self) -> float:
        return float(self.scalars[2])

    @property
    def m(self) -> int:
        return int(self.integers[0])

    @property
    def step(self) -> int:
        return int(self.integers[1])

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
    pos = np.zeros((n, 2))
    vel = np.zeros((n, 2))
    pos[: m + 1, 0] = q * c - v * s
    pos[: m + 1, 1] = q * s + v * c
    # relative velocity (l' + u_t - v Theta') e_x + (v_t + (x + u) Theta') e_y, Eq. (8)
    va = length_rate - v * libration_rate
    vt = q * libration_rate
    vel[: m + 1, 0] = va * c - vt * s
    vel[: m + 1, 1] = va * s + vt * c
    return State(
        pos=pos,
        vel=vel,
        scalars=np.array([0.0, length, length_rate]),
        integers=np.array([m, 0], dtype=np.int64),
    )
