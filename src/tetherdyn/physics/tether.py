"""The discrete tether: node masses, elastic forces, Hill accelerations and energy.

Dimensionless throughout (the paper's scaling).  Notation and layout
------------------------------------------------------------------
The tether is a Lagrangian mesh: node ``j`` is the material point at unstretched
distance ``j * dx`` from the subsatellite (node 0 *is* the subsatellite).  Nodes
``0 .. m`` are deployed; the reel-out point O (origin of all positions) is at
unstretched distance ``l`` from the subsatellite, so the segment between node ``m``
and O has reference length ``h = l - m dx`` (kept in ``[dx, 2 dx)`` by the mesh).

``pos[j] = (X_j, Y_j)`` is the position of node ``j`` relative to O in the orbital
(Hill) frame: X along the local vertical (radially out), Y along the orbital velocity
(the component axis has length ``vector.NDIM``; every per-node loop runs over it).
The frame rotates at Omega from X towards Y.  The tether axis x runs from O to the
subsatellite at the libration angle Theta from the local vertical:
``e_x = (cos Theta, sin Theta)``, ``e_y = (-sin Theta, cos Theta)`` (:func:`axis_frame`), and
the paper's displacements are ``x + u = pos . e_x``, ``v = pos . e_y`` (so ``v_L = 0``, Eq. 3c).
What the orbit puts on the nodes (gravity gradient, Coriolis) is
:mod:`tetherdyn.physics.environment`.

The model is the paper's Lagrangian (kinetic and potential parts of Eq. 9, strain of
Eq. 1) discretised by lumped masses.  The elastic forces are the exact gradient of the
discrete strain energy ``E = sum_j W(eps_j) Delta_j``, including its dependence on
Theta through the subsatellite position: this is what makes the libration equation
(2b) a discrete moment balance with the same forces as the node equations (2c)-(2e),
and the discrete Hamiltonian a conserved quantity.  See ``docs/model.md``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import environment as env_mod
from .layout import Parameters
from .strain import energy_density, half_square_sum, reel_force, strain, tension
from .vector import NDIM, ZERO, ZERO_T, row, tuple_setitem

if NDIM != 2:  # pragma: no cover - the out-of-plane angle of the frame is not written yet
    raise NotImplementedError("axis_frame defines the tether frame for NDIM = 2 only")

# Layout of the diagnostics vector returned by :func:`diagnostics`.
D_LIBRATION = 0  # Theta
D_LIBRATION_RATE = 1  # Theta'
D_DISTANCE = 2  # |OS| = l + u_L
D_HAT_H = 3  # modified Hamiltonian, Eq. (9)
D_H = 4  # Hamiltonian, Eq. (8)
D_EPS_MIN = 5  # smallest strain on the deployed tether
D_EPS_MIN_NODE = 6  # segment index where it occurs
D_EPS_MAX = 7  # largest strain
D_SIZE = 8


_MESH_TOL = 1e-9


def node_count(dx: float) -> int:
    """Number of mesh nodes covering the whole tether (dimensionless length 1)."""
    return math.floor(1.0 / dx + _MESH_TOL) + 1


def last_deployed_node(length: float, dx: float) -> int:
    """Index m of the deployed node nearest the reel-out point, so that h = l - m dx is in [dx, 2dx).

    This places the nodes of an initial state.  While the reel moves, nodes are deployed and
    wound with a hysteresis (``numerics.boundary``) that keeps h in [0.95 dx, 2.05 dx]; a
    reel-out segment much shorter than dx (below about dx / sqrt 2) would break the explicit
    stability limit (docs/model.md, pitfall P4).
    """
    m = math.floor(length / dx + _MESH_TOL) - 1
    if m < 0:
        raise ValueError("the deployed length must be at least one mesh spacing dx")
    return m


@njit(cache=True)
def first_segment_length(length: float, m: int, dx: float) -> float:
    """Reference length h = l - m dx of the segment between node m and the reel-out point."""
    return length - m * dx


@njit(cache=True)
def node_mass(j: int, m: int, h: float, dx: float, m_s: float) -> float:
    """Lumped mass of node j: half of each adjacent segment (plus m_S at node 0)."""
    right = h if j == m else dx  # segment towards the reel
    left = 0.0 if j == 0 else dx  # segment towards the subsatellite
    mass = 0.5 * (left + right)
    if j == 0:
        mass += m_s
    return mass


@njit(cache=True)
def node_masses(m: int, h: float, dx: float, m_s: float, out: np.ndarray) -> None:
    for j in range(m + 1):
        out[j] = node_mass(j, m, h, dx, m_s)


@njit(cache=True, inline="always")
def frame_of(r):
    """The tether frame for the subsatellite at ``r`` (an NDIM tuple): ``(E, rho)`` with
    ``rho = |r|`` and ``E`` the flat NDIM x NDIM tuple of the basis vectors as rows,
    ``E[k * NDIM + c]`` component c of e_k: ``e_x = r / rho``, ``e_y`` = e_x turned by
    +90 deg in the orbit plane (``E = (cos, sin, -sin, cos)`` of Theta)."""
    r2 = r[0] * r[0]
    for c in range(1, NDIM):
        r2 += r[c] * r[c]
    rho = math.sqrt(r2)
    c = r[0] / rho
    s = r[1] / rho
    return (c, s, -s, c), rho


@njit(cache=True, inline="always")
def axis_frame(pos):
    """:func:`frame_of` the subsatellite position ``pos[0]``."""
    r = ZERO
    for c in range(NDIM):
        r = tuple_setitem(r, c, pos[0, c])
    return frame_of(r)


@njit(cache=True, inline="always")
def project(pos, j, frame, k):
    """Frame coordinate k of node j, ``pos[j] . e_k`` (k = 0: q = x + u; k >= 1: v)."""
    s = pos[j, 0] * frame[k * NDIM]
    for c in range(1, NDIM):
        s += pos[j, c] * frame[k * NDIM + c]
    return s


@njit(cache=True)
def axis(pos: np.ndarray) -> tuple[float, float, float]:
    """(cos Theta, sin Theta, |OS|) from the subsatellite position (:func:`axis_frame`)."""
    frame, rho = axis_frame(pos)
    return frame[0], frame[1], rho


@njit(cache=True)
def elastic_forces(
    pos: np.ndarray,
    m: int,
    h: float,
    dx: float,
    model: int,
    compression: int,
    force: np.ndarray,
    eps_out: np.ndarray,
):
    """Elastic forces ``force[j] = -dE/dpos[j]`` on nodes 0..m, Eqs. (2b)-(2e), (3b).

    Fills ``eps_out[j]`` with the strain of segment j (node j to node j+1, or to O).
    Returns ``(strain_energy, eps_reelout, transverse_slopes_reelout, reel_force)`` (the
    slopes a tuple of NDIM - 1).  Allocates its scratch space; the time steppers call
    :func:`elastic_forces_into`.
    """
    scratch = np.empty((pos.shape[0] + 1, 2 * NDIM))
    return elastic_forces_into(pos, m, h, dx, model, compression, force, eps_out, scratch)


@njit(cache=True)
def elastic_forces_into(pos, m, h, dx, model, compression, force, eps_out, scratch):
    """:func:`elastic_forces` with caller-provided ``scratch`` of shape (>= m + 2, 2 NDIM).

    Three vectorizable passes: projections on the tether frame (columns 0..NDIM-1 of
    ``scratch``: q, v), segment strains and pulls (columns NDIM..: N, N t), node forces
    and the moments dE/dTheta (one per transverse direction).
    """
    frame, rho = axis_frame(pos)
    for j in range(1, m + 1):  # q = pos . e_x, v = pos . e_y
        r_j = ZERO
        for c in range(NDIM):
            r_j = tuple_setitem(r_j, c, pos[j, c])
        for k in range(NDIM):
            t = r_j[0] * frame[k * NDIM]
            for c in range(1, NDIM):
                t += r_j[c] * frame[k * NDIM + c]
            scratch[j, k] = t
    scratch[0, 0] = rho
    for k in range(1, NDIM):
        scratch[0, k] = 0.0
    for k in range(NDIM):
        scratch[m + 1, k] = 0.0  # the reel-out point O
    energy = 0.0
    inv = 1.0 / dx
    for j in range(m):  # interior segments, reference length dx
        a_s = (scratch[j, 0] - scratch[j + 1, 0]) * inv - 1.0
        t_s = ZERO_T
        for k in range(1, NDIM):
            t_s = tuple_setitem(t_s, k - 1, (scratch[j, k] - scratch[j + 1, k]) * inv)
        eps = strain(a_s, half_square_sum(t_s), model)
        eps_out[j] = eps
        n_j = tension(eps, compression)
        scratch[j, NDIM] = n_j
        for k in range(1, NDIM):
            scratch[j, NDIM + k] = n_j * t_s[k - 1]
        energy += energy_density(eps, compression) * dx
    # the reel-out segment, reference length h
    a_s = scratch[m, 0] / h - 1.0
    t_o = ZERO_T
    for k in range(1, NDIM):
        t_o = tuple_setitem(t_o, k - 1, scratch[m, k] / h)
    half_o = half_square_sum(t_o)
    eps_o = strain(a_s, half_o, model)
    eps_out[m] = eps_o
    n_o = tension(eps_o, compression)
    scratch[m, NDIM] = n_o
    for k in range(1, NDIM):
        scratch[m, NDIM + k] = n_o * t_o[k - 1]
    energy += energy_density(eps_o, compression) * h
    # node forces: dE/dq_j = N_j - N_{j-1}, dE/dv_j = N_j t_j - N_{j-1} t_{j-1}
    g0 = scratch[0, NDIM]
    torque = ZERO_T  # dE/dTheta at fixed node positions, per transverse direction
    for j in range(1, m + 1):
        g = scratch[j, NDIM] - scratch[j - 1, NDIM]
        p = ZERO_T
        for k in range(1, NDIM):
            p = tuple_setitem(p, k - 1, scratch[j, NDIM + k] - scratch[j - 1, NDIM + k])
        for k in range(1, NDIM):
            torque = tuple_setitem(
                torque, k - 1, torque[k - 1] + (g * scratch[j, k] - p[k - 1] * scratch[j, 0])
            )
        for c in range(NDIM):
            f = g * frame[c]
            for k in range(1, NDIM):
                f += p[k - 1] * frame[k * NDIM + c]
            force[j, c] = -f
    # Theta depends on the subsatellite position: dTheta/dpos_0 = e_y / rho.
    for c in range(NDIM):
        f = -g0 * frame[c]
        for k in range(1, NDIM):
            f -= torque[k - 1] / rho * frame[k * NDIM + c]
        force[0, c] = f
    return energy, eps_o, t_o, reel_force(eps_o, half_o, model, compression)


@njit(cache=True)
def modified_hamiltonian(
    pos: np.ndarray,
    vel: np.ndarray,
    m: int,
    length: float,
    length_rate: float,
    prm: Parameters,
    strain_energy: float,
) -> float:
    """Discrete modified Hamiltonian H_hat, Eq. (9), of the deployed tether and subsatellite.

    Kinetic energy relative to the orbital frame, the environment's potential
    (``-(3/2) Omega^2 X^2``, :func:`tetherdyn.physics.environment.potential_energy`) and strain
    energy.  The half segment at the reel-out point (mass h/2, at O, moving with the reel
    at l') is included so the deployed mass is l.
    """
    env = env_mod.at(0.0, prm)
    dx = prm.dx
    h = first_segment_length(length, m, dx)
    kinetic = 0.0
    potential = env_mod.POTENTIAL_ZERO
    for j in range(m + 1):
        mj = node_mass(j, m, h, dx, prm.subsatellite_mass)
        v2 = vel[j, 0] ** 2
        for c in range(1, NDIM):
            v2 += vel[j, c] ** 2
        kinetic += 0.5 * mj * v2
        potential = env_mod.potential_accumulate(env, row(pos, j), j, mj, potential)
    kinetic += 0.25 * h * length_rate * length_rate
    potential = env_mod.potential_accumulate(env, ZERO, -1, 0.5 * h, potential)
    return kinetic + env_mod.potential_energy(env, potential) + strain_energy


@njit(cache=True)
def reel_hamiltonian(length: float, length_rate: float, prm: Parameters) -> float:
    """Drum and undeployed-tether part of Eq. (8) plus the R_0 constants of the deployed part.

    ``H = H_hat + reel_hamiltonian``.  Drum as a solid disc, the wound tether as a thin
    ring at r_D (docs/model.md, correction E13).  The ``R_0`` terms add up to a constant.
    """
    om2 = prm.omega**2
    md = prm.drum_mass
    rd = prm.drum_radius
    dca = prm.d_cos_alpha
    r0 = prm.orbit_radius
    ms = prm.subsatellite_mass
    und = 1.0 - length
    h = 0.25 * md * length_rate**2
    h -= 1.5 * md * r0 * r0 * om2 + 1.5 * md * dca * dca * om2 + 0.375 * md * rd * rd * om2
    h += 0.5 * und * length_rate**2 - 1.5 * und * r0 * r0 * om2
    h -= 1.5 * und * dca * dca * om2 + 0.75 * und * rd * rd * om2
    h += 3.0 * rd * rd * om2 * dca * (1.0 - math.cos(length / rd))
    h -= 0.375 * rd**3 * om2 * math.sin(2.0 * length / rd)
    h -= 1.5 * length * r0 * r0 * om2 + 1.5 * ms * r0 * r0 * om2
    return h


@njit(cache=True)
def diagnostics(
    pos: np.ndarray,
    vel: np.ndarray,
    m: int,
    length: float,
    length_rate: float,
    prm: Parameters,
    force: np.ndarray,
    eps: np.ndarray,
    out: np.ndarray,
) -> None:
    """Fill ``out`` (layout ``D_*``) with the scalar diagnostics of the current state."""
    dx = prm.dx
    h = first_segment_length(length, m, dx)
    energy, _, _, _ = elastic_forces(pos, m, h, dx, prm.strain_model, prm.compression, force, eps)
    frame, rho = axis_frame(pos)
    out[D_LIBRATION] = math.atan2(frame[1], frame[0])
    out[D_LIBRATION_RATE] = (pos[0, 0] * vel[0, 1] - pos[0, 1] * vel[0, 0]) / (rho * rho)
    out[D_DISTANCE] = rho
    hh = modified_hamiltonian(pos, vel, m, length, length_rate, prm, energy)
    out[D_HAT_H] = hh
    out[D_H] = hh + reel_hamiltonian(length, length_rate, prm)
    jmin = 0
    jmax = 0
    for j in range(m + 1):
        if eps[j] < eps[jmin]:
            jmin = j
        if eps[j] > eps[jmax]:
            jmax = j
    out[D_EPS_MIN] = eps[jmin]
    out[D_EPS_MIN_NODE] = jmin
    out[D_EPS_MAX] = eps[jmax]


@njit(cache=True)
def displacements(
    pos: np.ndarray, m: int, length: float, dx: float, u: np.ndarray, v: np.ndarray
) -> None:
    """The paper's u, v at nodes 0..m: ``x + u = pos . e_x``, ``v = pos . e_y``, x = l - j dx.

    Undeployed nodes get NaN.
    """
    frame, _ = axis_frame(pos)
    for j in range(u.shape[0]):
        if j <= m:
            u[j] = project(pos, j, frame, 0) - (length - j * dx)
            v[j] = project(pos, j, frame, 1)
        else:
            u[j] = np.nan
            v[j] = np.nan
    v[0] = 0.0
