"""Lagrangian mesh in the material coordinate and the state of the discrete system.

Node ``j`` is the material point at unstretched distance ``j dx`` from the
subsatellite.  In an initial state it is deployed when it lies at least ``dx`` inside the
reel-out point, so the segment next to the reel-out point has reference length ``h`` in
``[dx, 2 dx)``.  While the reel moves, nodes are deployed and wound with the hysteresis
``ACTIVATION_HYSTERESIS`` (``numerics.boundary``), which keeps ``h`` in
``[0.95 dx, 2.05 dx]`` (a segment much shorter than ``dx`` would break the explicit
stability limit; docs/model.md, pitfall P4).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..parameters import DimensionlessSystem
from ..physics.equilibrium import discrete_equilibrium
from ..physics.force_terms import WORK_SLOTS, ForceSet
from ..physics.layout import slots
from ..physics.tether import last_deployed_node, node_count

# layout of State.scalars
SCALARS = slots(
    "Scalars",
    time="t, the time",
    length="l, the deployed length (Eq. 2a)",
    rate="l', the reel-out rate",
    dissipation="integral of k l'^2 dt (mission function law), Eq. (16)",
    reel_work="integral of (-dE/dl) l' dt: work of the deployed tether on the reel",
    inflow="integral of l' (l'^2/2 - (3/2) Omega^2 (d cos alpha)^2) dt: energy carried in at O",
    torque="drum torque at the last step",
    torque_integral="integral of the drum torque over time (interval means)",
    force_work="integral of the power of the non-conservative force terms ([[forces]])",
    frame_work="integral of dH_hat/dt from an eccentric orbit's time-dependent frame",
    motor_energy="integral of the motor's electrical power (physics.reel.electrical_power)",
    term_work="work of the non-conservative terms of work slot 0 (physics.force_terms.X_SLOT)",
    term_work_1="work of the non-conservative terms of work slot 1",
    term_work_2="work of the non-conservative terms of work slot 2",
    term_work_3="work of the non-conservative terms of work slot 3 (and any further terms)",
)
#: The scalars of the work slots, slot by slot (consecutive: the kernels index
#: ``SCALARS.term_work + slot``).
TERM_WORK = (SCALARS.term_work, SCALARS.term_work_1, SCALARS.term_work_2, SCALARS.term_work_3)
assert TERM_WORK == tuple(range(SCALARS.term_work, SCALARS.term_work + WORK_SLOTS))


@njit(cache=True)
def add_term_work(scalars, factor, pa, pb, slots):
    """The work of one step's (or half kick's) non-conservative terms, per work slot:
    ``factor (pa[s] + pb[s])`` into ``scalars[SCALARS.term_work + s]``, their sum into
    ``scalars[SCALARS.force_work]`` (with one slot the same increment, bit for bit)."""
    total = 0.0
    for s in range(slots):
        dw = factor * (pa[s] + pb[s])
        scalars[SCALARS.term_work + s] += dw
        total += dw
    scalars[SCALARS.force_work] += total


# layout of State.integers
INTEGERS = slots(
    "Integers",
    m="m, the index of the last deployed node",
    step="steps taken",
    activations="nodes activated at O (reel-out)",
    deactivations="nodes merged at O (reel-in)",
    saturated="steps with the torque at its limit",
    status="STATUS_* below",
    node_steps="sum over steps of the deployed node count (node updates)",
)

#: Rows of the implicit scheme's work array ``jac`` (JAC_ROWS, n, NDIM^2): segment tangents,
#: block inverses, the two substitution products and their two-node products
#: (:mod:`tetherdyn.numerics.imex`; allocated by :class:`tetherdyn.numerics.schemes.Workspace`).
JAC_ROWS = 6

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

    ``pos``/``vel``: (n_nodes, ndim) node positions relative to O and velocities in the
    orbital frame (ndim = 2 for a planar run, 3 for a 3-D run: :attr:`ndim`); ``scalars`` (layout ``S_*``: time, deployed length l, reel rate l',
    running integrals, last torque); ``integers`` (layout ``I_*``: m = last deployed
    node, step count, node activations/deactivations, saturated steps, status).
    """

    pos: np.ndarray
    vel: np.ndarray
    scalars: np.ndarray = field(default_factory=lambda: np.zeros(len(SCALARS)))
    integers: np.ndarray = field(default_factory=lambda: np.zeros(len(INTEGERS), dtype=np.int64))

    @property
    def time(self) -> float:
        return float(self.scalars[SCALARS.time])

    @property
    def length(self) -> float:
        return float(self.scalars[SCALARS.length])

    @property
    def length_rate(self) -> float:
        return float(self.scalars[SCALARS.rate])

    @property
    def ndim(self) -> int:
        """Number of space dimensions of the node arrays (2: planar, 3: with Z)."""
        return int(self.pos.shape[1])

    @property
    def m(self) -> int:
        return int(self.integers[INTEGERS.m])

    @property
    def step(self) -> int:
        return int(self.integers[INTEGERS.step])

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
    forces: ForceSet | None = None,
    out_of_plane: float = 0.0,
    out_of_plane_rate: float = 0.0,
    w_modes: tuple[float, ...] = (),
    ndim: int | None = None,
) -> State:
    """Build the state from the paper's variables (Eqs. 20-21).

    ``u = u_factor * u_e`` (discrete equilibrium on this mesh) unless ``u_profile``
    (u at nodes 0..m) is given (``forces``: the configured force terms, which the
    equilibrium includes); ``v = sum_n A_n sin(n pi x / l)`` with amplitudes
    ``v_modes`` (dimensionless); du/dt = dv/dt = 0 at fixed material points.

    Out of the plane (docs/model_3d.md, Eqs. 3D.5-3D.6, 3D.10, 3D.14): the out-of-plane
    angle phi = ``out_of_plane`` (rad) and its rate, ``w = sum_n B_n sin(n pi x / l)``
    with amplitudes ``w_modes``, dw/dt = 0.  ``ndim``: 2 (planar) or 3; None takes 3 when
    any out-of-plane value is non-zero.  A planar state is built exactly as before; a 3-D
    state with no out-of-plane values has the planar X, Y and Z = 0.
    """
    oop = out_of_plane != 0.0 or out_of_plane_rate != 0.0 or any(a != 0.0 for a in w_modes)
    if ndim is None:
        ndim = 3 if oop else 2
    if ndim not in (2, 3):
        raise ValueError(f"ndim must be 2 or 3, not {ndim}")
    if ndim == 2 and oop:
        raise ValueError("a planar state (ndim = 2) cannot have out-of-plane motion")
    n = node_count(dx)
    m = last_deployed_node(length, dx)
    x = length - dx * np.arange(m + 1)
    if u_profile is None:
        q_e = discrete_equilibrium(length, m, dx, sys, forces)
        u = u_factor * (q_e - x)
    else:
        u = np.asarray(u_profile, dtype=float)
    v = np.zeros(m + 1)
    for k, amp in enumerate(v_modes, start=1):
        v += amp * np.sin(k * math.pi * x / length)
    v[0] = 0.0
    q = x + u
    c, s = math.cos(libration), math.sin(libration)
    pos = np.zeros((n, ndim))
    vel = np.zeros((n, ndim))
    if not oop:
        e_x = (c, s)  # the tether frame at the libration angle (in the orbit plane)
        e_y = (-s, c)
        # relative velocity (l' + u_t - v Theta') e_x + (v_t + (x + u) Theta') e_y, Eq. (8)
        va = length_rate - v * libration_rate
        vt = q * libration_rate
        for k in range(2):
            pos[: m + 1, k] = q * e_x[k] + v * e_y[k]
            vel[: m + 1, k] = va * e_x[k] + vt * e_y[k]
    else:
        w = np.zeros(m + 1)
        for k, amp in enumerate(w_modes, start=1):
            w += amp * np.sin(k * math.pi * x / length)
        w[0] = 0.0
        cp, sp = math.cos(out_of_plane), math.sin(out_of_plane)
        e3 = np.array(
            [[cp * c, cp * s, sp], [-s, c, 0.0], [-sp * c, -sp * s, cp]]
        )  # e_x, e_y, e_z of (3D.5)-(3D.6)
        dth, dph = libration_rate, out_of_plane_rate
        # frame components of the relative velocity (3D.14) with u_t = v_t = w_t = 0
        v1 = length_rate - v * dth * cp - w * dph
        v2 = q * dth * cp - w * dth * sp
        v3 = q * dph + v * dth * sp
        pos[: m + 1] = np.outer(q, e3[0]) + np.outer(v, e3[1]) + np.outer(w, e3[2])
        vel[: m + 1] = np.outer(v1, e3[0]) + np.outer(v2, e3[1]) + np.outer(v3, e3[2])
    state = State(pos=pos, vel=vel)
    state.scalars[SCALARS.length] = length
    state.scalars[SCALARS.rate] = length_rate
    state.integers[INTEGERS.m] = m
    return state
