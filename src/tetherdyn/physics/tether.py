"""The discrete tether: node masses, elastic forces, Hill accelerations and energy.

Dimensionless throughout (the paper's scaling).  Notation and layout
------------------------------------------------------------------
The tether is a Lagrangian mesh: node ``j`` is the material point at unstretched
distance ``j * dx`` from the subsatellite (node 0 *is* the subsatellite).  Nodes
``0 .. m`` are deployed; the reel-out point O (origin of all positions) is at
unstretched distance ``l`` from the subsatellite, so the segment between node ``m``
and O has reference length ``h = l - m dx`` (kept in ``[dx, 2 dx)`` by the mesh).

``pos[j] = (X_j, Y_j)`` is the position of node ``j`` relative to O in the orbital
(Hill) frame: X along the local vertical (radially out), Y along the orbital velocity.
The frame rotates at Omega from X towards Y.  The tether axis x runs from O to the
subsatellite at the libration angle Theta from the local vertical:
``e_x = (cos Theta, sin Theta)``, ``e_y = (-sin Theta, cos Theta)``, and the paper's
displacements are ``x + u = pos . e_x``, ``v = pos . e_y`` (so ``v_L = 0``, Eq. 3c).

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

from .strain import energy_density, reel_force, strain, tension

# Layout of the float parameter vector passed to the kernels.
P_OMEGA = 0  # Omega
P_DCOSA = 1  # d cos(alpha): radial coordinate of O relative to the centre of mass
P_MS = 2  # m_S
P_MD = 3  # m_D
P_RD = 4  # r_D
P_DX = 5  # dx (unstretched node spacing)
P_R0 = 6  # R_0 (constant terms of Eq. 8 only)
P_STRAIN = 7  # strain model code (strain.py)
P_COMPRESSION = 8  # tension law code (strain.py)
P_SIZE = 9

# Layout of the diagnostics vector returned by :func:`diagnostics`.
D_LIBRATION = 0  # Theta
D_LIBRATION_RATE = 1  # Theta'
D_DISTANCE = 2  # |OS| = l + u_L
D_HAT_H = 3  # modified Hamiltonian, Eq. (9)
D_H = 4  # Hamiltonian, Eq. (8)
D_STRAIN_ENERGY = 5
D_EPS_REELOUT = 6  # strain of the segment at the reel-out point
D_TENSION_REELOUT = 7  # tension of that segment
D_EPS_MIN = 8  # smallest strain on the deployed tether
D_EPS_MIN_NODE = 9  # segment index where it occurs
D_REEL_FORCE = 10  # -dE/dl
D_EPS_MAX = 11
D_SIZE = 12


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


@njit(cache=True)
def axis(pos: np.ndarray) -> tuple[float, float, float]:
    """(cos Theta, sin Theta, |OS|) from the subsatellite position."""
    rho = math.sqrt(pos[0, 0] * pos[0, 0] + pos[0, 1] * pos[0, 1])
    return pos[0, 0] / rho, pos[0, 1] / rho, rho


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
) -> tuple[float, float, float, float]:
    """Elastic forces ``force[j] = -dE/dpos[j]`` on nodes 0..m, Eqs. (2b)-(2e), (3b).

    Fills ``eps_out[j]`` with the strain of segment j (node j to node j+1, or to O).
    Returns ``(strain_energy, eps_reelout, transverse_slope_reelout, reel_force)``.
    Allocates its scratch space; the time steppers call :func:`elastic_forces_into`.
    """
    scratch = np.empty((pos.shape[0] + 1, 4))
    return elastic_forces_into(pos, m, h, dx, model, compression, force, eps_out, scratch)


@njit(cache=True)
def elastic_forces_into(pos, m, h, dx, model, compression, force, eps_out, scratch):
    """:func:`elastic_forces` with caller-provided ``scratch`` of shape (>= m + 2, 4).

    Three vectorizable passes: projections on the tether frame, segment strains and
    tensions, node forces and the moment dE/dTheta.
    """
    cth, sth, rho = axis(pos)
    for j in range(1, m + 1):  # q = pos . e_x, v = pos . e_y
        scratch[j, 0] = pos[j, 0] * cth + pos[j, 1] * sth
        scratch[j, 1] = -pos[j, 0] * sth + pos[j, 1] * cth
    scratch[0, 0] = rho
    scratch[0, 1] = 0.0
    scratch[m + 1, 0] = 0.0  # the reel-out point O
    scratch[m + 1, 1] = 0.0
    energy = 0.0
    inv = 1.0 / dx
    for j in range(m):  # interior segments, reference length dx
        a_s = (scratch[j, 0] - scratch[j + 1, 0]) * inv - 1.0
        t_s = (scratch[j, 1] - scratch[j + 1, 1]) * inv
        eps = strain(a_s, t_s, model)
        eps_out[j] = eps
        n_j = tension(eps, compression)
        scratch[j, 2] = n_j
        scratch[j, 3] = n_j * t_s
        energy += energy_density(eps, compression) * dx
    # the reel-out segment, reference length h
    a_s = scratch[m, 0] / h - 1.0
    t_o = scratch[m, 1] / h
    eps_o = strain(a_s, t_o, model)
    eps_out[m] = eps_o
    n_o = tension(eps_o, compression)
    scratch[m, 2] = n_o
    scratch[m, 3] = n_o * t_o
    energy += energy_density(eps_o, compression) * h
    # node forces: dE/dq_j = N_j - N_{j-1}, dE/dv_j = N_j t_j - N_{j-1} t_{j-1}
    g0 = scratch[0, 2]
    torque = 0.0  # dE/dTheta at fixed node positions
    for j in range(1, m + 1):
        g = scratch[j, 2] - scratch[j - 1, 2]
        p = scratch[j, 3] - scratch[j - 1, 3]
        force[j, 0] = -(g * cth - p * sth)
        force[j, 1] = -(g * sth + p * cth)
        torque += g * scratch[j, 1] - p * scratch[j, 0]
    # Theta depends on the subsatellite position: dTheta/dpos_0 = e_y / rho.
    force[0, 0] = -g0 * cth + torque / rho * sth
    force[0, 1] = -g0 * sth - torque / rho * cth
    return energy, eps_o, t_o, reel_force(eps_o, t_o, model, compression)


@njit(cache=True)
def external_acceleration(x_rel: float, omega: float, d_cos_alpha: float) -> float:
    """Radial gravity-gradient acceleration 3 Omega^2 X, X = d cos(alpha) + x_rel (Hill)."""
    return 3.0 * omega * omega * (d_cos_alpha + x_rel)


@njit(cache=True)
def modified_hamiltonian(
    pos: np.ndarray,
    vel: np.ndarray,
    m: int,
    length: float,
    length_rate: float,
    prm: np.ndarray,
    strain_energy: float,
) -> float:
    """Discrete modified Hamiltonian H_hat, Eq. (9), of the deployed tether and subsatellite.

    Kinetic energy relative to the orbital frame, gravity-gradient potential
    ``-(3/2) Omega^2 X^2`` and strain energy.  The half segment at the reel-out point
    (mass h/2, at O, moving with the reel at l') is included so the deployed mass is l.
    """
    omega = prm[P_OMEGA]
    dca = prm[P_DCOSA]
    dx = prm[P_DX]
    h = first_segment_length(length, m, dx)
    kinetic = 0.0
    potential = 0.0
    for j in range(m + 1):
        mj = node_mass(j, m, h, dx, prm[P_MS])
        kinetic += 0.5 * mj * (vel[j, 0] ** 2 + vel[j, 1] ** 2)
        x = dca + pos[j, 0]
        potential += mj * x * x
    kinetic += 0.25 * h * length_rate * length_rate
    potential += 0.5 * h * dca * dca
    return kinetic - 1.5 * omega * omega * potential + strain_energy


@njit(cache=True)
def reel_hamiltonian(length: float, length_rate: float, prm: np.ndarray) -> float:
    """Drum and undeployed-tether part of Eq. (8) plus the R_0 constants of the deployed part.

    ``H = H_hat + reel_hamiltonian``.  Drum as a solid disc, the wound tether as a thin
    ring at r_D (docs/model.md, correction E13).  The ``R_0`` terms add up to a constant.
    """
    om2 = prm[P_OMEGA] ** 2
    md = prm[P_MD]
    rd = prm[P_RD]
    dca = prm[P_DCOSA]
    r0 = prm[P_R0]
    ms = prm[P_MS]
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
    prm: np.ndarray,
    force: np.ndarray,
    eps: np.ndarray,
    out: np.ndarray,
) -> None:
    """Fill ``out`` (layout ``D_*``) with the scalar diagnostics of the current state."""
    dx = prm[P_DX]
    h = first_segment_length(length, m, dx)
    energy, eps_o, _, q_l = elastic_forces(
        pos, m, h, dx, int(prm[P_STRAIN]), int(prm[P_COMPRESSION]), force, eps
    )
    cth, sth, rho = axis(pos)
    out[D_LIBRATION] = math.atan2(sth, cth)
    out[D_LIBRATION_RATE] = (pos[0, 0] * vel[0, 1] - pos[0, 1] * vel[0, 0]) / (rho * rho)
    out[D_DISTANCE] = rho
    hh = modified_hamiltonian(pos, vel, m, length, length_rate, prm, energy)
    out[D_HAT_H] = hh
    out[D_H] = hh + reel_hamiltonian(length, length_rate, prm)
    out[D_STRAIN_ENERGY] = energy
    out[D_EPS_REELOUT] = eps_o
    out[D_TENSION_REELOUT] = eps_o if (eps_o > 0.0 or prm[P_COMPRESSION] == 0) else 0.0
    jmin = 0
    jmax = 0
    for j in range(m + 1):
        if eps[j] < eps[jmin]:
            jmin = j
        if eps[j] > eps[jmax]:
            jmax = j
    out[D_EPS_MIN] = eps[jmin]
    out[D_EPS_MIN_NODE] = jmin
    out[D_REEL_FORCE] = q_l
    out[D_EPS_MAX] = eps[jmax]


@njit(cache=True)
def displacements(
    pos: np.ndarray, m: int, length: float, dx: float, u: np.ndarray, v: np.ndarray
) -> None:
    """The paper's u, v at nodes 0..m: ``x + u = pos . e_x``, ``v = pos . e_y``, x = l - j dx.

    Undeployed nodes get NaN.
    """
    cth, sth, _ = axis(pos)
    for j in range(u.shape[0]):
        if j <= m:
            q = pos[j, 0] * cth + pos[j, 1] * sth
            u[j] = q - (length - j * dx)
            v[j] = -pos[j, 0] * sth + pos[j, 1] * cth
        else:
            u[j] = np.nan
            v[j] = np.nan
    v[0] = 0.0
