"""The discrete tether: node masses, elastic forces, Hill accelerations and energy.

Dimensionless throughout (the paper's scaling).  Notation and layout
------------------------------------------------------------------
The tether is a Lagrangian mesh: node ``j`` is the material point at unstretched
distance ``j * dx`` from the subsatellite (node 0 *is* the subsatellite).  Nodes
``0 .. m`` are deployed; the reel-out point O (origin of all positions) is at
unstretched distance ``l`` from the subsatellite, so the segment between node ``m``
and O has reference length ``h = l - m dx`` (kept in ``[dx, 2 dx)`` by the mesh).

``pos[j] = (X_j, Y_j)`` (a planar run) or ``(X_j, Y_j, Z_j)`` (a 3-D run) is the position
of node ``j`` relative to O in the orbital (Hill) frame: X along the local vertical
(radially out), Y along the orbital velocity, Z along the orbit normal (the component axis
has the run's dimension; every per-node loop runs over it, and the functions that carry
tuples take a ``proto`` zero tuple of that length, :mod:`tetherdyn.physics.vector`).
The frame rotates at Omega from X towards Y.  The tether axis x runs from O to the
subsatellite at the libration angle Theta from the local vertical (and the out-of-plane
angle phi above the orbit plane, docs/model_3d.md, Eqs. 3D.5-3D.6, 3D.28):
``e_x = (cos Theta, sin Theta)``, ``e_y = (-sin Theta, cos Theta)`` in the plane
(:func:`frame_of`), and the paper's displacements are ``x + u = pos . e_x``,
``v = pos . e_y`` (and ``w = pos . e_z``; so ``v_L = w_L = 0``, Eq. 3c).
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
from numba.extending import overload

from . import environment as env_mod
from .layout import Parameters, slots
from .strain import energy_density, half_square_sum, reel_force, strain, tension
from .vector import NDIM, ZERO, row_as, tuple_setitem

# Layout of the diagnostics vector returned by :func:`diagnostics`.
DIAGNOSTICS = slots(
    "Diagnostics",
    libration="Theta",
    libration_rate="Theta'",
    distance="|OS| = l + u_L",
    hat_h="modified Hamiltonian, Eq. (9)",
    h="Hamiltonian, Eq. (8)",
    eps_min="smallest strain on the deployed tether",
    eps_min_node="segment index where it occurs",
    eps_max="largest strain",
    out_of_plane="phi, the out-of-plane angle (0 in a planar run)",
    out_of_plane_rate="phi'",
)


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


def frame_of(r):  # pragma: no cover - the compiled versions are the overloads below
    """The tether frame for the subsatellite at ``r`` (a tuple of 2 or 3): ``(E, rho)`` with
    ``rho = |r|`` and ``E`` the flat ndim x ndim tuple of the basis vectors as rows,
    ``E[k * ndim + c]`` component c of e_k: ``e_x = r / rho``, ``e_y`` = e_x turned by
    +90 deg in the orbit plane (``E = (cos, sin, -sin, cos)`` of Theta).

    In 3-D (docs/model_3d.md, Eqs. 3D.5-3D.6): ``e_y = z x e_x / cos(phi)``, horizontal, and
    ``e_z = e_x x e_y``; on the orbit normal (cos(phi) = 0, where Theta is undefined) e_y is
    taken as Y: the forces do not depend on the choice of the transverse pair (3D.31-3D.33).
    Compiled per tuple length (numba overloads), so each specialization sees its own code.
    """
    raise NotImplementedError("frame_of is compiled only (numba)")


def _frame_planar(r):
    r2 = r[0] * r[0] + r[1] * r[1]
    rho = math.sqrt(r2)
    c = r[0] / rho
    s = r[1] / rho
    return (c, s, -s, c), rho


def _frame_3d(r):
    x, y, z = r[0], r[1], r[2]
    rxy2 = x * x + y * y
    rho = math.sqrt(rxy2 + z * z)
    rxy = math.sqrt(rxy2)
    ex0, ex1, ex2 = x / rho, y / rho, z / rho
    if rxy > 0.0:
        ey0, ey1 = -y / rxy, x / rxy
        cos_phi = rxy / rho
        ez0, ez1 = -ex2 * ex0 / cos_phi, -ex2 * ex1 / cos_phi
    else:  # along the orbit normal: any horizontal e_y (Theta undefined)
        ey0, ey1 = 0.0, 1.0
        cos_phi = 0.0
        ez0, ez1 = -ex2, 0.0
    return (ex0, ex1, ex2, ey0, ey1, 0.0, ez0, ez1, cos_phi), rho


@overload(frame_of, inline="always")
def _frame_of_overload(r):
    if len(r) == 2:
        return _frame_planar
    if len(r) == 3:
        return _frame_3d
    return None


@njit(cache=True, inline="always")
def axis_frame(pos):
    """:func:`frame_of` the subsatellite position ``pos[0]`` (planar: an (n, 2) array)."""
    r = ZERO
    for c in range(NDIM):
        r = tuple_setitem(r, c, pos[0, c])
    return frame_of(r)


@njit(cache=True, inline="always")
def axis_frame_as(pos, proto):
    """:func:`frame_of` the subsatellite position ``pos[0]``, ndim = ``len(proto)``."""
    return frame_of(row_as(pos, 0, proto))


@njit(cache=True, inline="always")
def project(pos, j, frame, k):
    """Frame coordinate k of node j, ``pos[j] . e_k`` (k = 0: q = x + u; k = 1: v; k = 2: w)."""
    nd = 2 if len(frame) == 4 else 3
    s = pos[j, 0] * frame[k * nd]
    for c in range(1, nd):
        s += pos[j, c] * frame[k * nd + c]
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
    """Elastic forces ``force[j] = -dE/dpos[j]`` on nodes 0..m, Eqs. (2b)-(2e), (3b), of a
    planar state (``pos`` of shape (n, 2); :func:`elastic_forces_nd` for either dimension).

    Fills ``eps_out[j]`` with the strain of segment j (node j to node j+1, or to O).
    Returns ``(strain_energy, eps_reelout, transverse_slopes_reelout, reel_force)`` (the
    slopes a tuple of NDIM - 1).  Allocates its scratch space; the time steppers call
    :func:`elastic_forces_into`.
    """
    scratch = np.empty((pos.shape[0] + 1, 2 * NDIM))
    return elastic_forces_into(pos, m, h, dx, model, compression, force, eps_out, scratch)


@njit(cache=True)
def elastic_forces_into(pos, m, h, dx, model, compression, force, eps_out, scratch):
    """:func:`elastic_forces` with caller-provided ``scratch`` of shape (>= m + 2, 2 NDIM)
    (planar: :func:`elastic_forces_nd` with the planar ``proto``)."""
    return elastic_forces_nd(ZERO, pos, m, h, dx, model, compression, force, eps_out, scratch)


@njit(cache=True)
def elastic_forces_nd(proto, pos, m, h, dx, model, compression, force, eps_out, scratch):
    """:func:`elastic_forces` for ndim = ``len(proto)`` (2 or 3) space dimensions, with
    caller-provided ``scratch`` of shape (>= m + 2, 2 ndim).

    Three vectorizable passes: projections on the tether frame (columns 0..ndim-1 of
    ``scratch``: q, v (, w)), segment strains and pulls (columns ndim..: N, N t (, N b)),
    node forces and the moments dE/dTheta (and the out-of-plane twin, 3D.32: one per
    transverse direction).  In 3-D these are Eqs. (3D.29)-(3D.34); the sin(phi) part of
    dE/dTheta is the identically vanishing sum (3D.31) and is not formed.
    """
    NDIM = len(proto)  # the specialization's dimension (shadows the planar constant)
    ZERO_T = proto[1:]
    frame, rho = axis_frame_as(pos, proto)
    for j in range(1, m + 1):  # q = pos . e_x, v = pos . e_y (, w = pos . e_z)
        r_j = proto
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
    """Discrete modified Hamiltonian H_hat, Eq. (9), of the deployed tether and subsatellite
    (a planar state; :func:`modified_hamiltonian_nd` for either dimension)."""
    return modified_hamiltonian_nd(ZERO, pos, vel, m, length, length_rate, prm, strain_energy, 0.0)


@njit(cache=True)
def modified_hamiltonian_nd(proto, pos, vel, m, length, length_rate, prm, strain_energy, time):
    """Discrete modified Hamiltonian H_hat, Eq. (9) (3D.40 in 3-D), ndim = ``len(proto)``.

    Kinetic energy relative to the orbital frame, the environment's potential
    (``-(3/2) Omega^2 X^2``, and ``+(1/2) Omega^2 Z^2`` out of the plane,
    :func:`tetherdyn.physics.environment.potential_energy`) and strain
    energy.  The half segment at the reel-out point (mass h/2, at O, moving with the reel
    at l') is included so the deployed mass is l.  ``time``: the time of the state (an
    eccentric orbit's frame makes the potential depend on it; a circular orbit's does not).
    """
    NDIM = len(proto)  # the specialization's dimension (shadows the planar constant)
    env = env_mod.at(time, prm)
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
        potential = env_mod.potential_accumulate(env, row_as(pos, j, proto), j, mj, potential)
    kinetic += 0.25 * h * length_rate * length_rate
    potential = env_mod.potential_accumulate(env, proto, -1, 0.5 * h, potential)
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
def frame_power_nd(proto, env, pos, vel, m, length, length_rate, prm):
    """The rate dH_hat/dt that an eccentric orbit's time-dependent frame puts into the
    modified Hamiltonian (:func:`tetherdyn.physics.environment.frame_power` of nodes 0..m and
    of the half segment at O, moving out along the reel-out segment at l'); 0.0 on a
    circular orbit.  The steppers integrate it into ``SCALARS.frame_work``."""
    if env.kind is None:
        return 0.0
    dx = prm.dx
    h = first_segment_length(length, m, dx)
    p = 0.0
    for j in range(m + 1):
        mj = node_mass(j, m, h, dx, prm.subsatellite_mass)
        p += env_mod.frame_power(env, row_as(pos, j, proto), row_as(vel, j, proto), mj)
    r_m = row_as(pos, m, proto)
    norm = 0.0
    for c in range(len(proto)):
        norm += r_m[c] * r_m[c]
    scale = length_rate / math.sqrt(norm) if norm > 0.0 else 0.0
    v_o = proto
    for c in range(len(proto)):
        v_o = tuple_setitem(v_o, c, scale * r_m[c])
    return p + env_mod.frame_power(env, proto, v_o, 0.5 * h)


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
    """Fill ``out`` (layout ``D_*``) with the scalar diagnostics of a planar state."""
    diagnostics_nd(ZERO, pos, vel, m, length, length_rate, prm, force, eps, out, 0.0)


@njit(cache=True)
def diagnostics_nd(proto, pos, vel, m, length, length_rate, prm, force, eps, out, time):
    """Fill ``out`` (layout ``D_*``) with the scalar diagnostics of the current state,
    ndim = ``len(proto)``: Theta = atan2(Y_0, X_0), phi = atan2(Z_0, (X_0^2 + Y_0^2)^(1/2))
    (3D.28) and their rates."""
    dx = prm.dx
    h = first_segment_length(length, m, dx)
    scratch = np.empty((pos.shape[0] + 1, 2 * len(proto)))
    energy, _, _, _ = elastic_forces_nd(
        proto, pos, m, h, dx, prm.strain_model, prm.compression, force, eps, scratch
    )
    frame, rho = axis_frame_as(pos, proto)
    out[DIAGNOSTICS.libration] = math.atan2(frame[1], frame[0])
    if len(proto) == 3:
        x, y, z = pos[0, 0], pos[0, 1], pos[0, 2]
        rxy2 = x * x + y * y
        rxy = math.sqrt(rxy2)  # = rho at Z = 0: the planar value to the last bit
        out[DIAGNOSTICS.libration_rate] = (x * vel[0, 1] - y * vel[0, 0]) / (rxy * rxy)
        out[DIAGNOSTICS.out_of_plane] = math.atan2(z, rxy)
        radial = x * vel[0, 0] + y * vel[0, 1]
        out[DIAGNOSTICS.out_of_plane_rate] = (rxy2 * vel[0, 2] - z * radial) / (rxy * rho * rho)
    else:
        out[DIAGNOSTICS.libration_rate] = (pos[0, 0] * vel[0, 1] - pos[0, 1] * vel[0, 0]) / (
            rho * rho
        )
        out[DIAGNOSTICS.out_of_plane] = 0.0
        out[DIAGNOSTICS.out_of_plane_rate] = 0.0
    out[DIAGNOSTICS.distance] = rho
    hh = modified_hamiltonian_nd(proto, pos, vel, m, length, length_rate, prm, energy, time)
    out[DIAGNOSTICS.hat_h] = hh
    out[DIAGNOSTICS.h] = hh + reel_hamiltonian(length, length_rate, prm)
    jmin = 0
    jmax = 0
    for j in range(m + 1):
        if eps[j] < eps[jmin]:
            jmin = j
        if eps[j] > eps[jmax]:
            jmax = j
    out[DIAGNOSTICS.eps_min] = eps[jmin]
    out[DIAGNOSTICS.eps_min_node] = jmin
    out[DIAGNOSTICS.eps_max] = eps[jmax]


@njit(cache=True)
def displacements(
    pos: np.ndarray, m: int, length: float, dx: float, u: np.ndarray, v: np.ndarray
) -> None:
    """The paper's u, v at nodes 0..m: ``x + u = pos . e_x``, ``v = pos . e_y``, x = l - j dx
    (a planar state).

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


@njit(cache=True)
def displacements_nd(proto, pos, m, length, dx, u, v, w):
    """u, v and (in 3-D) w = pos . e_z at nodes 0..m, ndim = ``len(proto)``; a planar
    state's w is 0.  Undeployed nodes get NaN."""
    frame, _ = axis_frame_as(pos, proto)
    for j in range(u.shape[0]):
        if j <= m:
            u[j] = project(pos, j, frame, 0) - (length - j * dx)
            v[j] = project(pos, j, frame, 1)
            w[j] = project(pos, j, frame, 2) if len(proto) == 3 else 0.0
        else:
            u[j] = np.nan
            v[j] = np.nan
            w[j] = np.nan
    v[0] = 0.0
    w[0] = 0.0
