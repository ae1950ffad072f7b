"""What the orbit and the surroundings put on the tether: one compiled place for both schemes.

Dimensionless (the paper's scaling).  Every node is a point mass in the orbital (Hill)
frame, origin at the reel-out point O, X along the local vertical, Y along the orbital
velocity (and, in a 3-D run, Z along the orbit normal), rotating at Omega about Z.
Today's terms (Sec. II, Eq. 8; docs/model_3d.md, Eqs. 3D.2-3D.3 for Z):

* gravity gradient and centrifugal force, ``3 Omega^2 X_abs e_X`` with
  ``X_abs = d cos(alpha) + X`` the radial coordinate from the centre of mass, potential
  ``-(3/2) Omega^2 X_abs^2`` per unit mass;
* out of the plane (3-D runs only), the restoring gravity gradient ``-Omega^2 Z e_Z``,
  potential ``+(1/2) Omega^2 Z^2`` per unit mass (there is no centrifugal Z term: the
  frame rotates about Z);
* Coriolis, ``-2 Omega z x v = 2 Omega (v_Y, -v_X, 0)``, which does no work and does not
  touch Z;
* on the reel coordinate: the gravity-gradient force on the wound tether, ``G(l)`` of
  Eq. (2a) (:func:`reel_gravity_force`).

On an eccentric orbit (``Parameters.orbit`` the Kepler vector, :func:`kepler_vector`) the
frame turns at nu' with the Euler term nu''; on the J2 orbit (``Parameters.orbit`` the
2-D table of :func:`frame_table`) the general rotating, accelerating frame acts, per unit
mass ``S rho - omega' x rho - 2 omega x v`` with omega = (omega_X, omega_Y, omega_Z) and the
symmetric ``S = G + |omega|^2 I - omega omega^T`` (docs/model.md, sections 4.16-4.17).  The
general terms exist only in the 3-D specialization.

Design
------
**Parameters.**  The environment's parameters are the ``omega``, ``d_cos_alpha`` fields of
the kernel parameters (:class:`tetherdyn.physics.layout.Parameters`); only this module reads
them.
:func:`at` turns them, at a time ``t``, into an :class:`Environment` (a numba named tuple
of scalars) that the kernels evaluate once per force pass and hand to the per-node
functions, so a time-dependent term (an orbit rate that varies along an elliptic orbit)
is computed once per pass, not per node.

**Per-node functions** take the environment, the node's position ``r`` and velocity ``v``
(tuples of the run's dimension, relative to O in the orbital frame) and the node index ``j`` (so a term may
act on one node only, e.g. a force on the subsatellite, node 0), and the node's lumped
mass where a force is meant; they return tuples (the kernels keep them in registers):

* :func:`add_acceleration` adds every term but the frame's Coriolis term to node j's
  acceleration ``a`` (a tuple of the run's dimension; returns the sum; the explicit scheme, the node events);
* :func:`add_force` adds ``mass *`` the same to a force tuple (the implicit scheme's
  mass-weighted right-hand side, the static equilibrium);
* :func:`add_predictor_force` is what the implicit scheme's predictor takes: the force at
  the step's start minus its linearization in the velocity, ``m (a - J_v v)`` (it equals
  :func:`add_force` while no term but Coriolis depends on the velocity; a drag term adds
  its ``-J_v v`` there);
* :func:`coriolis` (the velocity-linear term of the rotating frame) and
  :func:`coriolis_solve` (the exact implicit half kick ``(I - dt/2 C) v = b`` that both
  schemes take for it);
* :func:`jacobian`: ``(d a/d r, d a/d v)`` of the whole environment acceleration
  (Coriolis included), NDIM x NDIM row-major tuples, for the implicit scheme;
* :func:`potential_accumulate` / :func:`potential_energy`: the potential energy of the
  conservative terms summed over nodes (the Hamiltonian, Eqs. 8-9).

An external force on the nodes (a force on the subsatellite, drag, J2) is not added here:
it is a force term of :mod:`tetherdyn.forces` (a ``[[forces]]`` table, called by the
steppers through :mod:`tetherdyn.physics.force_terms`; docs/extending.md).  A change of what
the orbit itself puts on every node is one addition in each of these functions plus its
parameters in the layout; the steppers do not change.  The
implicit scheme linearizes the environment about the state at the step's start,
``a(r + dr, v+) = a(r, v) + J_r dr + J_v (v+ - v)`` (exact for today's affine terms,
second order for smooth ones), and evaluates it at the step's midpoint time; the explicit
scheme evaluates :func:`add_acceleration` at the drifted positions with the half-kicked
velocities.  The static equilibrium (:mod:`tetherdyn.physics.equilibrium`) uses
:func:`add_force` at O and ``d a_X/d X`` of :func:`jacobian`, so it holds for any term
that is affine in X along the local vertical.  A conservative term also adds its
potential (``tests/test_kernels.py`` checks ``a = -grad V`` and the Jacobian against
finite differences for every term).

The arithmetic of every expression is the one of the code it replaced (results are
bit-identical): e.g. the force is ``(m * 3 Omega^2) * X_abs``, the acceleration
``3 Omega^2 * X_abs``.  The out-of-plane terms act on component 2 only and are compiled
only into the 3-D specialization (``len(r) == 3``, a constant of the tuple type), so the
planar specialization computes exactly what it did.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit, types
from numba.extending import overload

from .vector import tuple_setitem, zero_mat

#: The environment at one time (a numba named tuple of scalars): ``time``; ``omega`` the
#: frame rate (Omega; nu' on an eccentric orbit); ``gradient`` the radial coefficient
#: (3 Omega^2; nu'^2 + 2 mu/R^3); ``offset`` the radial coordinate d cos(alpha) of O from the
#: centre of mass; ``normal`` the out-of-plane coefficient (Omega^2; mu/R^3); and, used only
#: on an eccentric orbit (``kind`` not None): ``along`` the along-track coefficient
#: nu'^2 - mu/R^3 (0 on a circle), ``euler`` the frame's angular acceleration nu'', the
#: time derivatives ``gradient_rate``, ``along_rate``, ``normal_rate`` of the three
#: coefficients (the frame's work).  ``kind`` is None
#: for the circular orbit, so the eccentric terms are compiled out of its kernels; an
#: integer (1) for the eccentric orbit; a float (2.0) for the general frame of the J2 orbit
#: (:func:`frame_table`; docs/model.md, J2 frame), which also fills ``omega_x``,
#: ``omega_y`` (the frame rate's X, Y components), ``euler_x``, ``euler_y`` (omega'_X,
#: omega'_Y), the cross entries ``s_xy``, ``s_xz``, ``s_yz`` of the symmetric
#: S = G + |omega|^2 I - omega omega^T (whose diagonal is ``gradient``, ``along``,
#: ``-normal``) and their rates; the other orbits leave these zero.
Environment = namedtuple(
    "Environment",
    [
        "time",
        "omega",
        "gradient",
        "offset",
        "normal",
        "along",
        "euler",
        "gradient_rate",
        "along_rate",
        "normal_rate",
        "kind",
        "omega_x",
        "omega_y",
        "euler_x",
        "euler_y",
        "s_xy",
        "s_xz",
        "s_yz",
        "s_xy_rate",
        "s_xz_rate",
        "s_yz_rate",
    ],
)

#: Zero accumulators of :func:`potential_accumulate` (the radial sum m X_abs^2, the
#: out-of-plane sum m Z^2, zero in a planar run, the along-track sum m Y^2, used on an
#: eccentric orbit only, and the cross sums m X_abs Y, m X_abs Z, m Y Z of the general frame).
POTENTIAL_ZERO = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

#: The general (J2) frame's table (``Parameters.orbit`` a 2-D array, :func:`frame_table`):
#: row 0 the header (step, number of intervals), row 1 + k the cubic of interval k in the
#: local time tau = t - k step, 4 coefficients (tau^3, tau^2, tau, 1) per quantity, the
#: quantities in the order omega_X, omega_Y, omega_Z, S_XX, S_YY, S_ZZ, S_XY, S_XZ, S_YZ.
FRAME_TABLE_STEP = 0
FRAME_TABLE_INTERVALS = 1
FRAME_QUANTITIES = 9

#: Entries of the eccentric orbit's vector (:func:`kepler_vector`, dimensionless).
KEPLER_MEAN_MOTION = 0
KEPLER_ECCENTRICITY = 1
KEPLER_MEAN_ANOMALY = 2
KEPLER_SEMI_MAJOR_AXIS = 3
KEPLER_SIZE = 4


def kepler_vector(
    mean_motion: float, eccentricity: float, mean_anomaly: float, semi_major_axis: float
) -> np.ndarray:
    """The eccentric reference orbit as the kernels take it (``Parameters.orbit``):
    mean motion n, eccentricity e, mean anomaly at t = 0 (rad) and semi-major axis a,
    dimensionless.  The gravitational parameter is ``mu = n^2 a^3``, so that e -> 0 is the
    circular orbit at ``Omega = n`` exactly (docs/model.md, eccentric orbit)."""
    e = float(eccentricity)
    if not 0.0 < e < 1.0:
        raise ValueError(f"eccentricity {e:g} must lie in (0, 1) for the eccentric kernels")
    out = np.zeros(KEPLER_SIZE)
    out[KEPLER_MEAN_MOTION] = mean_motion
    out[KEPLER_ECCENTRICITY] = e
    out[KEPLER_MEAN_ANOMALY] = mean_anomaly
    out[KEPLER_SEMI_MAJOR_AXIS] = semi_major_axis
    return out


@njit(cache=True, inline="always")
def orbit_rate(t, prm):
    """Orbit rate Omega of the circular orbit (constant)."""
    return prm.omega


@njit(cache=True)
def kepler_state(t, orbit):
    """``(R, nu, nu', nu'', R')`` of the eccentric reference orbit at time ``t``
    (dimensionless): Kepler's equation ``E - e sin E = M0 + n t`` by Newton's method to
    round-off, ``R = a (1 - e cos E)``, the true anomaly ``nu``, ``nu' = h / R^2`` with
    ``h = sqrt(mu p)``, ``R' = (mu / h) e sin(nu)`` and ``nu'' = -2 nu' R' / R``."""
    n = orbit[KEPLER_MEAN_MOTION]
    e = orbit[KEPLER_ECCENTRICITY]
    a = orbit[KEPLER_SEMI_MAJOR_AXIS]
    mean = orbit[KEPLER_MEAN_ANOMALY] + n * t
    big_e = mean + e * math.sin(mean)
    for _ in range(50):
        step = (big_e - e * math.sin(big_e) - mean) / (1.0 - e * math.cos(big_e))
        big_e -= step
        if abs(step) < 1e-15 * (1.0 + abs(big_e)):
            break
    cos_e = math.cos(big_e)
    radius = a * (1.0 - e * cos_e)
    nu = 2.0 * math.atan2(
        math.sqrt(1.0 + e) * math.sin(0.5 * big_e), math.sqrt(1.0 - e) * math.cos(0.5 * big_e)
    )
    mu = n * n * a * a * a
    h = math.sqrt(mu * a * (1.0 - e * e))
    nu_dot = h / (radius * radius)
    r_dot = mu / h * e * math.sin(nu)
    nu_ddot = -2.0 * nu_dot * r_dot / radius
    return radius, nu, nu_dot, nu_ddot, r_dot


@njit(cache=True, inline="always")
def at(t, prm):
    """The :class:`Environment` at time ``t`` from the kernel parameters ``prm`` (the
    circular or the eccentric orbit, as ``prm.orbit`` is None or not)."""
    return _at(t, prm)


def _at(t, prm):  # pragma: no cover - compiled only (the overload below)
    raise NotImplementedError("compiled only (numba)")


@overload(_at, inline="always")
def _at_overload(t, prm):
    """Circular orbit (``prm.orbit`` None): today's constant terms; eccentric: the Kepler
    state at t (the frame's rate and acceleration, the gravity gradient mu/R^3)."""
    orbit_type = prm.types[prm.fields.index("orbit")] if hasattr(prm, "fields") else None
    if orbit_type is None or isinstance(orbit_type, (types.NoneType, types.Omitted)):

        def circular(t, prm):
            omega = orbit_rate(t, prm)
            return Environment(
                t,
                omega,
                3.0 * omega * omega,
                prm.d_cos_alpha,
                omega * omega,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                None,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            )

        return circular

    if isinstance(orbit_type, types.Array) and orbit_type.ndim == 2:

        def general(t, prm):
            return _general_at(t, prm)

        return general

    def eccentric(t, prm):
        radius, _, nu_dot, nu_ddot, r_dot = kepler_state(t, prm.orbit)
        n = prm.orbit[KEPLER_MEAN_MOTION]
        a = prm.orbit[KEPLER_SEMI_MAJOR_AXIS]
        k = n * n * (a / radius) ** 3  # mu / R^3
        spin = nu_dot * nu_dot
        spin_rate = 2.0 * nu_dot * nu_ddot
        k_rate = -3.0 * k * r_dot / radius
        return Environment(
            t,
            nu_dot,
            spin + 2.0 * k,
            prm.d_cos_alpha,
            k,
            spin - k,
            nu_ddot,
            spin_rate + 2.0 * k_rate,
            spin_rate - k_rate,
            k_rate,
            1,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        )

    return eccentric


@njit(cache=True, inline="always")
def _cubic(tab, row, q, tau):
    """Value and time derivative of quantity ``q`` of the frame table's interval row
    ``row`` at the local time ``tau`` (Horner)."""
    c = 4 * q
    c3, c2, c1, c0 = tab[row, c], tab[row, c + 1], tab[row, c + 2], tab[row, c + 3]
    return ((c3 * tau + c2) * tau + c1) * tau + c0, (3.0 * c3 * tau + 2.0 * c2) * tau + c1


@njit(cache=True, inline="always")
def _general_at(t, prm):
    """The general frame at ``t`` from its table (:func:`frame_table`): the piecewise cubic
    of the frame rate vector omega and of the symmetric S = G + |omega|^2 I - omega omega^T
    (G the gravity-gradient tensor), and their exact time derivatives (omega' the Euler
    term, S' the frame's work), so that the energy balance holds for the interpolated frame
    itself.  Before 0 and after the table's end the first and last cubic are extrapolated."""
    tab = prm.orbit
    step = tab[0, FRAME_TABLE_STEP]
    n = int(tab[0, FRAME_TABLE_INTERVALS])
    k = int(t // step)
    k = min(max(k, 0), n - 1)
    tau = t - k * step
    row = k + 1
    wx, wx_dot = _cubic(tab, row, 0, tau)
    wy, wy_dot = _cubic(tab, row, 1, tau)
    wz, wz_dot = _cubic(tab, row, 2, tau)
    sxx, sxx_dot = _cubic(tab, row, 3, tau)
    syy, syy_dot = _cubic(tab, row, 4, tau)
    szz, szz_dot = _cubic(tab, row, 5, tau)
    sxy, sxy_dot = _cubic(tab, row, 6, tau)
    sxz, sxz_dot = _cubic(tab, row, 7, tau)
    syz, syz_dot = _cubic(tab, row, 8, tau)
    return Environment(
        t,
        wz,
        sxx,
        prm.d_cos_alpha,
        -szz,
        syy,
        wz_dot,
        sxx_dot,
        syy_dot,
        -szz_dot,
        2.0,
        wx,
        wy,
        wx_dot,
        wy_dot,
        sxy,
        sxz,
        syz,
        sxy_dot,
        sxz_dot,
        syz_dot,
    )


def frame_table(time: np.ndarray, omega: np.ndarray, gradient: np.ndarray) -> np.ndarray:
    """The general frame as the kernels take it (``Parameters.orbit``, a 2-D array; layout
    :data:`FRAME_TABLE_STEP` ...): the frame's angular velocity ``omega`` (N, 3) and the
    gravity-gradient tensor ``gradient`` (N, 3, 3), both in orbital components, on the
    uniform grid ``time`` (N,) from 0, dimensionless.  Each of omega and
    S = G + |omega|^2 I - omega omega^T is a cubic spline in time (not-a-knot: C2, error
    O(step^4)); the kernels differentiate the same cubics for omega' and S'."""
    from scipy.interpolate import CubicSpline

    t = np.asarray(time, dtype=float)
    w = np.asarray(omega, dtype=float)
    g = np.asarray(gradient, dtype=float)
    if t.ndim != 1 or t.size < 4 or t[0] != 0.0:
        raise ValueError("the frame table needs at least 4 times from 0")
    step = float(t[1] - t[0])
    if not np.allclose(np.diff(t), step, rtol=1e-9, atol=0.0):
        raise ValueError("the frame table's times must be uniform")
    spin = np.einsum("ni,ni->n", w, w)
    s = g + spin[:, None, None] * np.eye(3) - np.einsum("ni,nj->nij", w, w)
    values = np.column_stack(
        [
            w[:, 0],
            w[:, 1],
            w[:, 2],
            s[:, 0, 0],
            s[:, 1, 1],
            s[:, 2, 2],
            s[:, 0, 1],
            s[:, 0, 2],
            s[:, 1, 2],
        ]
    )
    spline = CubicSpline(t, values, axis=0, bc_type="not-a-knot")
    n = t.size - 1
    out = np.zeros((n + 1, 4 * FRAME_QUANTITIES))
    out[0, FRAME_TABLE_STEP] = step
    out[0, FRAME_TABLE_INTERVALS] = n
    # spline.c: (4, n, quantities), highest power first, in tau = t - t_k
    out[1:] = np.transpose(spline.c, (1, 2, 0)).reshape(n, 4 * FRAME_QUANTITIES)
    return out


def general(env):  # pragma: no cover - compiled only (the overload below)
    """True for the general frame's :class:`Environment` (a compile-time constant)."""
    raise NotImplementedError("compiled only (numba)")


@overload(general, inline="always")
def _general_overload(env):
    """The general frame's ``kind`` is a float (2.0); the eccentric orbit's an integer, the
    circular orbit's None: a distinction of types, so each specialization compiles only its
    own terms."""
    kind = env.types[env.fields.index("kind")] if hasattr(env, "fields") else None
    if isinstance(kind, types.Float):
        return lambda env: True
    return lambda env: False


@njit(cache=True, inline="always")
def add_acceleration(env, r, v, j, a):
    """``a`` (node j's acceleration, a tuple of the run's dimension) plus the environment's
    acceleration of node j without the Coriolis term: gravity gradient and centrifugal force
    ``3 Omega^2 (d cos(alpha) + X_j) e_X`` (Eq. 2c), and in 3-D ``-Omega^2 Z_j e_Z`` (3D.3).
    On an eccentric orbit (docs/model.md): ``(nu'^2 + 2 mu/R^3) X_abs + nu'' Y`` along X and
    ``(nu'^2 - mu/R^3) Y - nu'' X_abs`` along Y (centrifugal, gravity gradient and the
    frame's angular acceleration, the Euler term ``-nu'' z x rho``)."""
    a = tuple_setitem(a, 0, a[0] + env.gradient * (env.offset + r[0]))
    if len(a) == 3:
        k = len(a) - 1
        a = tuple_setitem(a, k, a[k] - env.normal * r[k])
    if env.kind is not None:
        x_abs = env.offset + r[0]
        a = tuple_setitem(a, 0, a[0] + env.euler * r[1])
        a = tuple_setitem(a, 1, a[1] + (env.along * r[1] - env.euler * x_abs))
        if len(a) == 3:
            if general(env):
                a = _add_general(env, r, x_abs, a, 1.0)
    return a


@njit(cache=True, inline="always")
def _add_general(env, r, x_abs, a, mass):
    """``a + mass (S rho - omega' x rho)`` less the terms the eccentric orbit's code has
    already added (S_XX, S_YY, S_ZZ and omega'_Z): the cross terms of S and the Euler terms
    of omega'_X, omega'_Y (general frame, 3-D; docs/model.md, J2 frame)."""
    k = len(r) - 1  # 2 (the caller's 3-D branch; an index valid in every specialization)
    y = r[1]
    z = r[k]
    ax = env.s_xy * y + env.s_xz * z - env.euler_y * z
    ay = env.s_xy * x_abs + env.s_yz * z + env.euler_x * z
    az = env.s_xz * x_abs + env.s_yz * y - env.euler_x * y + env.euler_y * x_abs
    a = tuple_setitem(a, 0, a[0] + mass * ax)
    a = tuple_setitem(a, 1, a[1] + mass * ay)
    a = tuple_setitem(a, k, a[k] + mass * az)
    return a


@njit(cache=True, inline="always")
def add_force(env, r, v, j, mass, f):
    """``f`` (a force on node j, a tuple of the run's dimension) plus ``mass`` times
    :func:`add_acceleration`'s acceleration of node j."""
    f = tuple_setitem(f, 0, f[0] + mass * env.gradient * (env.offset + r[0]))
    if len(f) == 3:
        k = len(f) - 1
        f = tuple_setitem(f, k, f[k] - mass * env.normal * r[k])
    if env.kind is not None:
        x_abs = env.offset + r[0]
        f = tuple_setitem(f, 0, f[0] + mass * (env.euler * r[1]))
        f = tuple_setitem(f, 1, f[1] + mass * (env.along * r[1] - env.euler * x_abs))
        if len(f) == 3:
            if general(env):
                f = _add_general(env, r, x_abs, f, mass)
    return f


@njit(cache=True, inline="always")
def add_predictor_force(env, r, v, j, mass, f):
    """``f + mass (a - J_v v)`` with ``a`` the acceleration of :func:`add_acceleration` and
    ``J_v`` its velocity Jacobian: what the implicit scheme's right-hand side takes (its
    Jacobian carries ``J_v`` of :func:`jacobian`).  No term but Coriolis depends on the
    velocity today, so this is :func:`add_force`."""
    return add_force(env, r, v, j, mass, f)


@njit(cache=True, inline="always")
def coriolis(env, v):
    """Coriolis acceleration ``-2 Omega z x v = 2 Omega (v_Y, -v_X, 0)`` at velocity ``v``
    (tuples; no Z component)."""
    c = v
    c = tuple_setitem(c, 0, 2.0 * env.omega * v[1])
    c = tuple_setitem(c, 1, -2.0 * env.omega * v[0])
    if len(c) == 3:
        c = tuple_setitem(c, len(c) - 1, 0.0)
        if general(env):  # -2 omega x v with omega = (omega_X, omega_Y, omega_Z)
            k = len(c) - 1
            c = tuple_setitem(c, 0, c[0] - 2.0 * env.omega_y * v[k])
            c = tuple_setitem(c, 1, c[1] + 2.0 * env.omega_x * v[k])
            c = tuple_setitem(c, k, 2.0 * (env.omega_y * v[0] - env.omega_x * v[1]))
    return c


@njit(cache=True, inline="always")
def coriolis_solve(env, half_dt, b):
    """The implicit half kick of the Coriolis term: ``v`` with ``v - half_dt C v = b``
    (``C v`` = :func:`coriolis`), in closed form ``((b_X + a b_Y), (b_Y - a b_X)) / (1 + a^2)``,
    ``a = Omega dt``; a Z component is ``b_Z`` (Coriolis does not touch it)."""
    if len(b) == 3:
        if general(env):  # v + c x v = b, c = 2 omega half_dt: v = (b - c x b + (c.b) c)/(1 + c^2)
            k = len(b) - 1
            cx = 2.0 * env.omega_x * half_dt
            cy = 2.0 * env.omega_y * half_dt
            cz = 2.0 * env.omega * half_dt
            cb = cx * b[0] + cy * b[1] + cz * b[k]
            inv3 = 1.0 / (1.0 + cx * cx + cy * cy + cz * cz)
            v = b
            v = tuple_setitem(v, 0, (b[0] - (cy * b[k] - cz * b[1]) + cb * cx) * inv3)
            v = tuple_setitem(v, 1, (b[1] - (cz * b[0] - cx * b[k]) + cb * cy) * inv3)
            v = tuple_setitem(v, k, (b[k] - (cx * b[1] - cy * b[0]) + cb * cz) * inv3)
            return v
    a = 2.0 * env.omega * half_dt
    inv = 1.0 / (1.0 + a * a)
    v = b
    v = tuple_setitem(v, 0, (b[0] + a * b[1]) * inv)
    v = tuple_setitem(v, 1, (b[1] - a * b[0]) * inv)
    return v


@njit(cache=True, inline="always")
def jacobian(env, r, v, j):
    """``(d a/d r, d a/d v)`` of node j's whole environment acceleration (Coriolis included),
    ndim x ndim row-major tuples (ndim = len(r)): ``d a_X/d X = 3 Omega^2`` (and
    ``d a_Z/d Z = -Omega^2`` in 3-D); ``d a/d v = 2 Omega [[0, 1], [-1, 0]]`` in (X, Y)."""
    nd = len(r)
    zm = zero_mat(r)
    jr = tuple_setitem(zm, 0, env.gradient)
    if nd == 3:
        jr = tuple_setitem(jr, nd * nd - 1, -env.normal)
    if env.kind is not None:  # eccentric: the along-track and Euler terms
        jr = tuple_setitem(jr, 1, env.euler)
        jr = tuple_setitem(jr, nd, -env.euler)
        jr = tuple_setitem(jr, nd + 1, env.along)
        if nd == 3:
            if general(env):  # S - [omega']_x in full (indices (row, col) -> row nd + col)
                jr = tuple_setitem(jr, 1, env.s_xy + env.euler)
                jr = tuple_setitem(jr, nd - 1, env.s_xz - env.euler_y)
                jr = tuple_setitem(jr, nd, env.s_xy - env.euler)
                jr = tuple_setitem(jr, 2 * nd - 1, env.s_yz + env.euler_x)
                jr = tuple_setitem(jr, 2 * nd, env.s_xz + env.euler_y)
                jr = tuple_setitem(jr, 2 * nd + 1, env.s_yz - env.euler_x)
    jv = tuple_setitem(zm, 1, 2.0 * env.omega)
    jv = tuple_setitem(jv, nd, -2.0 * env.omega)
    if nd == 3:
        if general(env):  # -2 [omega]_x in full
            jv = tuple_setitem(jv, nd - 1, -2.0 * env.omega_y)
            jv = tuple_setitem(jv, 2 * nd - 1, 2.0 * env.omega_x)
            jv = tuple_setitem(jv, 2 * nd, 2.0 * env.omega_y)
            jv = tuple_setitem(jv, 2 * nd + 1, -2.0 * env.omega_x)
    return jr, jv


@njit(cache=True, inline="always")
def potential_accumulate(env, r, j, mass, acc):
    """Add node j's share (mass ``mass`` at ``r``) to the potential-energy accumulators
    ``acc`` (from :data:`POTENTIAL_ZERO`): ``m X_abs^2`` for the gravity gradient, and in 3-D
    ``m Z^2`` for its out-of-plane part.  ``j = -1`` is the material at O (``r`` = 0)."""
    x = env.offset + r[0]
    y2 = acc[2]
    if env.kind is not None:
        y2 = acc[2] + mass * r[1] * r[1]
    if len(r) == 3:
        z = r[len(r) - 1]
        if general(env):
            y = r[1]
            return (
                acc[0] + mass * x * x,
                acc[1] + mass * z * z,
                y2,
                acc[3] + mass * x * y,
                acc[4] + mass * x * z,
                acc[5] + mass * y * z,
            )
        return (acc[0] + mass * x * x, acc[1] + mass * z * z, y2, acc[3], acc[4], acc[5])
    return (acc[0] + mass * x * x, acc[1], y2, acc[3], acc[4], acc[5])


@njit(cache=True, inline="always")
def potential_energy(env, acc):
    """Potential energy from the accumulators: ``-(3/2) Omega^2 sum m X_abs^2`` (Eq. 8), plus
    ``(1/2) Omega^2 sum m Z^2`` out of the plane (3D.40; that sum is exactly 0 in a planar
    run, and adding 0.0 leaves the planar value's bits unchanged)."""
    if env.kind is not None:  # eccentric: V = -(1/2)(g_X X_abs^2 + g_Y Y^2 - g_Z Z^2) per mass
        e = -0.5 * (env.gradient * acc[0] + env.along * acc[2]) + 0.5 * env.normal * acc[1]
        if general(env):  # V = -(1/2) rho^T S rho: the cross terms
            e -= env.s_xy * acc[3] + env.s_xz * acc[4] + env.s_yz * acc[5]
        return e
    return -(1.5 * env.omega * env.omega * acc[0]) + 0.5 * env.normal * acc[1]


@njit(cache=True, inline="always")
def inflow_potential(env):
    """Minus the potential per unit mass at O, ``(3/2) Omega^2 (d cos(alpha))^2``: the energy
    that the material reeled out at O carries in besides its kinetic energy (Sec. 2.7)."""
    if env.kind is not None:
        return 0.5 * env.gradient * env.offset * env.offset
    return 1.5 * env.omega * env.omega * env.offset * env.offset


@njit(cache=True, inline="always")
def reel_gravity_force(env, length, r_d):
    """G(l) = 3 r_D Omega^2 sin(l/r_D) [d cos(alpha) + r_D sin(l/r_D)/2], the gravity-gradient
    force of the wound tether on the reel coordinate (Eq. 2a)."""
    s = math.sin(length / r_d)
    if env.kind is not None:  # eccentric: the radial coefficient nu'^2 + 2 mu/R^3 for 3 Omega^2
        return r_d * env.gradient * s * (env.offset + 0.5 * r_d * s)
    return 3.0 * r_d * env.omega * env.omega * s * (env.offset + 0.5 * r_d * s)


@njit(cache=True, inline="always")
def frame_power(env, r, v, mass):
    """The power the frame's time dependence puts into the Hamiltonian at a point mass
    ``mass`` at ``r`` moving at ``v`` (dH/dt = sum of it; 0 on a circular orbit): the Euler
    force's ``mass nu'' (v_X Y - v_Y X_abs)`` and ``dV/dt = -(mass/2)(g_X' X_abs^2 +
    g_Y' Y^2 - g_Z' Z^2)`` (docs/model.md, eccentric orbit)."""
    if env.kind is None:
        return 0.0
    x = env.offset + r[0]
    y = r[1]
    p = env.euler * (v[0] * y - v[1] * x) - 0.5 * (
        env.gradient_rate * x * x + env.along_rate * y * y
    )
    if len(r) == 3:
        z = r[len(r) - 1]
        p += 0.5 * env.normal_rate * z * z
        if general(env):
            k = len(v) - 1  # -v . (omega' x rho) - (1/2) rho^T S' rho: the remaining terms
            p -= env.euler_y * (v[0] * z - v[k] * x) + env.euler_x * (v[k] * y - v[1] * z)
            p -= env.s_xy_rate * x * y + env.s_xz_rate * x * z + env.s_yz_rate * y * z
    return mass * p
