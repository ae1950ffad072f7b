"""Atmospheric drag on the tether and the subsatellite (``[environment] atmosphere``).

Built by the scenario from its ``[orbit]`` and ``[environment]`` sections (not a
``[[forces]]`` table): ``environment.atmosphere = "exponential"`` or ``"nrlmsis"`` adds this
term.  Dimensionless inside (the paper's scaling, through :class:`~tetherdyn.parameters.Scaling`
only).  docs/model.md (section 4.14) has the equations, docs/environment.md how the models
reach the kernel.

Frame.  The kernels' frame is the orbital (Hill) frame of the reference orbit: the circle of
radius a = ``orbit.semi_major_axis`` turning at Omega = ``system.orbit_rate`` about Z, or the
Kepler ellipse, or the J2-propagated orbit (docs/model.md 4.16-4.17), with X along the
deployment direction: ``system.deployment_direction = "up"`` (the paper's runs, X
radially out, Y along the orbital velocity) or ``"down"``, the same frame turned by pi
about Z (X toward the Earth, Y against the orbital velocity).  The unperturbed dynamics do
not see the difference; this term maps the node states to the physical orbital frame with
S = diag(s, s, 1), s = +1 (up) or -1 (down), and its force and Jacobians back.

Relative wind.  A node at R = d + r (d = (d cos alpha, d sin alpha, 0) the reel-out point's
offset from the centre of mass C, r the node's position relative to O, physical components)
moving at r' relative to the frame has the inertial velocity V_C + omega x R + r', with C at
R_C e_X from the Earth's centre, V_C = (R_C', h / R_C, 0) and omega = (omega_X, 0, h / R_C^2)
(the orbital frame of C's own orbit), so V_C - omega x R_C e_X = R_C' e_X.  The atmosphere
co-rotates with the Earth, omega_E x R_abs with R_abs = R_C e_X + R, and
``v_rel = r' + R_C' e_X + (omega - omega_E) x R_abs``, omega_E = w_E k with k the Earth's
axis in orbital components.  On the circle (``P_ORBIT_N = 0``): R_C = a, R_C' = 0,
omega = Omega e_Z and ``k = (sin i sin u, sin i cos u, cos i)``, u = u_0 + Omega t the
argument of latitude (u_0 = argument of perigee + true anomaly at t = 0); the reference
point on the circle moves at Omega a, so that the frame's kinematics are consistent.  On an
eccentric or J2 orbit the term reads R_C, R_C', omega_X, omega_Z, k and h_ref from its
orbit-state table (:func:`orbit_state_table`: cubic splines through the orbit's samples every
TABLE_TIME_STEP, evaluated once per call by :func:`_frame`, not per node); the circle's
arithmetic is unchanged (its series are bit-identical).  For an inclined orbit v_rel has a
Z component (-w_E R_C sin i cos u, up to 465 sin i m/s): the term is out of the plane (a
3-D run).

Density.  ``exponential``: rho_0 exp(-(h - h_0)/H) at the geocentric altitude
h = |R_abs| - R_E (a spherical Earth of the equatorial radius).  ``nrlmsis``: the table
of :func:`tetherdyn.environment.atmosphere.msis_density_table` along the reference orbit
(sampled every 30 s over the run along the reference orbit's true path, 2 km in geodetic
altitude over the range the tether can reach; the exponential model is tabulated the same
way, over perigee to apogee on an eccentric orbit), read linearly in time and by a
4-point cubic in altitude (the row by index arithmetic on the uniform grid, no search;
clamped beyond it) at the node's geodetic altitude
h = h_ref(t) + (|R_abs| - R_C) + R_E f (sin^2 psi_node - sin^2 psi_ref)
(:func:`tetherdyn.environment.atmosphere.node_altitude`); the table holds the sub-satellite
point's latitude and longitude, so the node's horizontal offset from it is neglected.

Forces (:func:`tetherdyn.environment.atmosphere.cylinder_drag`, ``body_drag``).  Every
segment k (node k to node k + 1, and the segment from the last deployed node m to O) is a
cylinder of diameter d_T = sqrt(4 A_T / pi) and its current (stretched) length l_k; its
cross-flow drag is lumped half to each end node, each half evaluated with that node's own
relative velocity and density: on node j from segment k, ``-1/2 rho_j C_T d_T (l_k / 2)
|w| w`` with ``w = (I - t_k t_k^T) v_rel,j``.  The half of the segment m at O acts on the
main body (whose motion is prescribed) and is left out.  On the subsatellite (node 0) the
body drag ``-1/2 rho_0 C_S A_S |v_rel| v_rel`` is added.  Velocity Jacobian: exact
(``-c (|w| P + w w^T / |w|)`` per half segment, ``-c (|v| I + v v^T / |v|)`` for the body).
Position Jacobian: ``J_v (A + (d ln rho / d R))``-type terms, with A = dv_rel/dR the
frame's and the Earth's rotation and the density's altitude gradient; the change of the
tangents and lengths with the positions is left out (the elastic forces dominate there).
Power ``sum_j f_j . r'_j`` (non-conservative: the steppers integrate it into ``force_work``).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Literal

import numpy as np
from numba import njit
from pydantic import Field

from ..environment.atmosphere import (
    DEFAULT_BAND,
    DEFAULT_BODY_DRAG_COEFFICIENT,
    DEFAULT_TETHER_DRAG_COEFFICIENT,
    SpaceWeather,
    exponential_density,
    msis_density_table,
    tether_diameter,
)
from ..environment.constants import EARTH_RADIUS, EARTH_ROTATION_RATE, WGS84_FLATTENING
from ..environment.orbit import OrbitalElements, ReferenceOrbit, j2_orbit, kepler_orbit
from ..environment.tables import check_uniform
from ..parameters import DimensionlessSystem, Real, Scaling
from ..physics.force_terms import F_FORCE, F_JACOBIAN, F_POWER
from .base import ForceSettings, ForceTerm

#: Time step of the NRLMSIS table along the run, s (docs/environment.md: about 5e-5 error).
TABLE_TIME_STEP = 30.0
#: Altitude step of the density tables, m, read by cubic (4-point Lagrange) interpolation in
#: altitude: against NRLMSIS 2.1 on a 100 m grid, at most 7.1e-4 relative error over
#: 100-150 km and 1.4e-5 over 150-400 km (the linear reading on 500 m erred by 1.3e-3 and
#: 1.1e-4; docs/environment.md), with a quarter of the table's points.
TABLE_ALTITUDE_STEP = 2000.0
#: Margin of the NRLMSIS table's altitude range beyond the reach of the tether, m.
TABLE_ALTITUDE_MARGIN = 10e3

SIXTH = 1.0 / 6.0  # of the cubic's weights (a product, not a division per node)

# parameter vector layout (dimensionless)
P_SIGN = 0  # +1: X up (deployment "up"), -1: X down
P_RADIUS = 1  # a
P_RATE = 2  # Omega (frame rate and rate of the argument of latitude)
P_EARTH_RATE = 3  # w_E
P_U0 = 4  # argument of latitude at t = 0, rad
P_SIN_I = 5
P_COS_I = 6
P_OFFSET_X = 7  # d cos(alpha) (kernel frame)
P_OFFSET_Y = 8  # d sin(alpha) (kernel frame)
P_TETHER = 9  # 1/2 C_T d_T
P_BODY = 10  # 1/2 C_S A_S
P_SHAPE = 11  # R_E f for the geodetic altitude (nrlmsis), 0 for the geocentric (exponential)
P_T0 = 12  # table: first time, time step, first altitude, altitude step, sizes
P_DT = 13
P_HT0 = 14
P_DH = 15
P_NT = 16
P_NH = 17
P_ORBIT_N = 18  # intervals of the orbit-state table (0: the circular reference orbit)
P_ORBIT_STEP = 19  # its time step
P_ORBIT_AT = 20  # its first entry's index in the vector
P_HEADER = 21  # then h_ref(t) (nt values), rho (nt x nh, row-major), the orbit-state table

#: Quantities of the orbit-state table (an eccentric or J2 reference orbit), each a cubic in
#: the local time of its interval (4 coefficients, tau^3 first), physical orbital components,
#: dimensionless: the orbit radius R, its rate R', the frame's angular velocity omega_X,
#: omega_Z (omega_Y = 0 in the orbital frame), the Earth's axis z_ECI (3), the reference
#: point's altitude h_ref (geodetic for nrlmsis, R - R_E for exponential).
ORBIT_QUANTITIES = 8
#: (The table is on the density table's samples, every TABLE_TIME_STEP: a not-a-knot cubic
#: spline, error about (n step)^4 / 384 of each quantity's variation, 4e-9 at 30 s.)


class OrbitalTermSettings(ForceSettings):
    """What a term of the environment needs of the orbit: the reference orbit's elements at
    t = 0 and its gravity (the circle, the Kepler ellipse or the J2 orbit), the side of the
    deployment, the run's duration and the tether's reach (for its tables)."""

    direction: Literal["up", "down"] = Field("up", description="Deployment direction")
    semi_major_axis: Real = Field(description="Orbit radius a", json_schema_extra={"unit": "m"})
    inclination: Real = Field(0.0, description="Inclination i", json_schema_extra={"unit": "rad"})
    raan: Real = Field(0.0, description="Right ascension of the ascending node", json_schema_extra={"unit": "rad"})  # fmt: skip
    argument_of_latitude: Real = Field(
        0.0, description="Argument of latitude at t = 0", json_schema_extra={"unit": "rad"}
    )
    epoch: str = Field("2025-03-20T12:00:00", description="UTC epoch of t = 0 (ISO 8601)")
    duration: Real = Field(0.0, description="Run duration", json_schema_extra={"unit": "s"})
    reach: Real = Field(
        0.0, description="Longest deployed length (table range)", json_schema_extra={"unit": "m"}
    )
    eccentricity: Real = Field(0.0, description="Eccentricity e of the reference orbit")
    argument_of_perigee: Real = Field(
        0.0, description="Argument of perigee", json_schema_extra={"unit": "rad"}
    )
    true_anomaly: Real = Field(
        0.0, description="True anomaly at t = 0", json_schema_extra={"unit": "rad"}
    )
    gravity: Literal["central", "j2"] = Field("central", description="Gravity of the orbit")

    @property
    def circular(self) -> bool:
        """The circular reference orbit of central gravity (the constant frame)."""
        return self.eccentricity == 0.0 and self.gravity == "central"

    def elements(self, rate: float) -> OrbitalElements:
        """The reference orbit's elements at t = 0 with mu = rate^2 a^3 (``rate`` [rad/s] the
        mean motion, as the kernels' frame has it): the circle (the argument of latitude as
        its true anomaly) or the eccentric orbit's own elements."""
        a = self.semi_major_axis
        if self.circular:
            return OrbitalElements(
                a, 0.0, self.inclination, self.raan, 0.0, self.argument_of_latitude,
                self.epoch, rate * rate * a**3,
            )  # fmt: skip
        return OrbitalElements(
            a, self.eccentricity, self.inclination, self.raan, self.argument_of_perigee,
            self.true_anomaly, self.epoch, rate * rate * a**3,
        )  # fmt: skip

    def orbit_samples(self, rate: float, step: float) -> ReferenceOrbit:
        """The reference orbit along the run, at 0, step, ... to one step beyond its end
        (SI): Kepler's solution (the circle, or the ellipse), or the J2 propagation
        (:func:`tetherdyn.environment.orbit.j2_orbit`, the frame the kernels fly)."""
        steps = max(1, math.ceil(self.duration / step))
        if self.gravity == "j2":
            return j2_orbit(self.elements(rate), step * (steps + 1), step)
        return kepler_orbit(self.elements(rate), step * np.arange(steps + 2))


class DragSettings(OrbitalTermSettings):
    """Atmospheric drag on the tether and the subsatellite (from [orbit] and [environment])."""

    kind: Literal["drag"] = Field("drag", description="Force term")
    atmosphere: Literal["exponential", "nrlmsis"] = Field(description="Density model")
    tether_diameter: Real = Field(description="Tether diameter", json_schema_extra={"unit": "m"})
    drag_coefficient_tether: Real = Field(DEFAULT_TETHER_DRAG_COEFFICIENT)
    drag_coefficient_subsatellite: Real = Field(DEFAULT_BODY_DRAG_COEFFICIENT)
    subsatellite_area: Real = Field(1.0, json_schema_extra={"unit": "m^2"})
    f107: Real = 150.0
    f107a: Real = 150.0
    ap: Real = 4.0
    reference_density: Real = Field(DEFAULT_BAND[0], json_schema_extra={"unit": "kg/m^3"})
    reference_altitude: Real = Field(DEFAULT_BAND[1], json_schema_extra={"unit": "m"})
    scale_height: Real = Field(DEFAULT_BAND[2], json_schema_extra={"unit": "m"})

    @property
    def out_of_plane(self) -> bool:
        """An inclined orbit: the co-rotating wind has a component across the orbit plane."""
        return abs(math.sin(self.inclination)) > 1e-12


def density_table(settings: DragSettings, rate: float, orbit: ReferenceOrbit | None = None):
    """The NRLMSIS table the term reads (:class:`~tetherdyn.environment.atmosphere.DensityTable`):
    every TABLE_TIME_STEP over the run along the reference orbit's true path (``orbit``, by
    default :meth:`DragSettings.orbit_samples`), the altitudes the tether can reach plus a
    margin: on the deployment's side of the orbit only (the tether hangs below the main body
    when deployed down, above it when up; the margin covers its bows and the libration's
    swing across the orbit's altitude), which halves the NRLMSIS calls."""
    s = settings
    if orbit is None:
        orbit = s.orbit_samples(rate, TABLE_TIME_STEP)
    from ..environment.atmosphere import subsatellite_points

    _, _, href = subsatellite_points(orbit)
    below = s.reach if s.direction == "down" else 0.0
    above = s.reach if s.direction == "up" else 0.0
    lo = max(float(href.min()) - below - TABLE_ALTITUDE_MARGIN, 0.0)
    hi = min(float(href.max()) + above + TABLE_ALTITUDE_MARGIN, 1000e3)
    lo = TABLE_ALTITUDE_STEP * math.floor(lo / TABLE_ALTITUDE_STEP)
    hi = min(TABLE_ALTITUDE_STEP * math.ceil(hi / TABLE_ALTITUDE_STEP), 1000e3)
    weather = SpaceWeather(s.f107, s.f107a, s.ap)
    return msis_density_table(orbit, weather, lo, hi, TABLE_ALTITUDE_STEP, None)


@njit(cache=True, inline="always")
def _time_cell(p, t):
    """(row offset of the time cell in the density table, weight, h_ref(t)) at time t
    (clamped to the table's times)."""
    nt = int(p[P_NT])
    s = (t - p[P_T0]) / p[P_DT]
    if s < 0.0:
        s = 0.0
    if s > nt - 1:
        s = nt - 1.0
    i = min(int(s), nt - 2)
    w = s - i
    href = (1.0 - w) * p[P_HEADER + i] + w * p[P_HEADER + i + 1]
    return P_HEADER + nt + i * int(p[P_NH]), w, href


@njit(cache=True, inline="always")
def _cubic_weights(q, nh):
    """(first row s0, weights w0..w3) of the 4-point Lagrange interpolation at the
    fractional row q (clamped to [0, nh - 1]) of a uniform table of nh >= 4 rows: the
    stencil s0..s0 + 3 around q, shifted inside the table at its ends."""
    s0 = min(max(int(q) - 1, 0), nh - 4)
    t = q - s0
    t1 = t - 1.0
    t2 = t - 2.0
    t3 = t - 3.0
    a = t * t1
    b = t2 * t3
    return s0, -SIXTH * t1 * b, 0.5 * t * b, -0.5 * a * t3, SIXTH * a * t2


@njit(cache=True, inline="always")
def _density(p, row, w, h):
    """(rho, d rho / dh) at altitude h in the time cell (``row``, ``w``) of the table:
    linear in time, cubic (4-point Lagrange) in altitude on the uniform altitude grid,
    the row by index arithmetic (clamped: constant beyond the table's altitudes)."""
    nh = int(p[P_NH])
    q = (h - p[P_HT0]) / p[P_DH]
    inside = 1.0
    if q < 0.0:
        q = 0.0
        inside = 0.0
    if q > nh - 1:
        q = nh - 1.0
        inside = 0.0
    s0, c0, c1, c2, c3 = _cubic_weights(q, nh)
    t = q - s0
    t1 = t - 1.0
    t2 = t - 2.0
    t3 = t - 3.0
    d0 = -SIXTH * (t2 * t3 + t1 * t3 + t1 * t2)
    d1 = 0.5 * (t2 * t3 + t * t3 + t * t2)
    d2 = -0.5 * (t1 * t3 + t * t3 + t * t1)
    d3 = SIXTH * (t1 * t2 + t * t2 + t * t1)
    b = row + s0
    w0 = 1.0 - w
    r0 = w0 * p[b] + w * p[b + nh]
    r1 = w0 * p[b + 1] + w * p[b + nh + 1]
    r2 = w0 * p[b + 2] + w * p[b + nh + 2]
    r3 = w0 * p[b + 3] + w * p[b + nh + 3]
    rho = c0 * r0 + c1 * r1 + c2 * r2 + c3 * r3
    drho = inside * (d0 * r0 + d1 * r1 + d2 * r2 + d3 * r3) / p[P_DH]
    return rho, drho


@njit(cache=True, inline="always")
def _frame(p, t):
    """The reference orbit at time t, as the term reads it once per call: ``(row, w, href,
    R, R', omega_Z, omega_X, k_X, k_Y, k_Z)`` with (row, w) the density table's time cell,
    h_ref the reference point's altitude, R its distance from the Earth's centre, omega the
    frame's angular velocity and k the Earth's axis, in physical orbital components.  The
    circular orbit (P_ORBIT_N = 0): R = a, R' = 0, omega = Omega e_Z, k from the argument
    of latitude u_0 + Omega t, h_ref linear in the density table's header.  Otherwise the
    cubics of the orbit-state table (Horner; the first and last extrapolated)."""
    row, w, href = _time_cell(p, t)
    n = int(p[P_ORBIT_N])
    if n == 0:
        om = p[P_RATE]
        u = p[P_U0] + om * t
        si = p[P_SIN_I]
        return row, w, href, p[P_RADIUS], 0.0, om, 0.0, si * math.sin(u), si * math.cos(u), p[P_COS_I]  # fmt: skip
    step = p[P_ORBIT_STEP]
    k = min(max(int(t // step), 0), n - 1)
    tau = t - k * step
    b = int(p[P_ORBIT_AT]) + 4 * ORBIT_QUANTITIES * k
    rad = ((p[b] * tau + p[b + 1]) * tau + p[b + 2]) * tau + p[b + 3]
    rd = ((p[b + 4] * tau + p[b + 5]) * tau + p[b + 6]) * tau + p[b + 7]
    ox = ((p[b + 8] * tau + p[b + 9]) * tau + p[b + 10]) * tau + p[b + 11]
    om = ((p[b + 12] * tau + p[b + 13]) * tau + p[b + 14]) * tau + p[b + 15]
    kx = ((p[b + 16] * tau + p[b + 17]) * tau + p[b + 18]) * tau + p[b + 19]
    ky = ((p[b + 20] * tau + p[b + 21]) * tau + p[b + 22]) * tau + p[b + 23]
    kz = ((p[b + 24] * tau + p[b + 25]) * tau + p[b + 26]) * tau + p[b + 27]
    href = ((p[b + 28] * tau + p[b + 29]) * tau + p[b + 30]) * tau + p[b + 31]
    return row, w, href, rad, rd, om, ox, kx, ky, kz


@njit(cache=True, inline="always")
def _altitude(p, href, rad, sx, sy, cz, ax, ry, rz, r):
    """Altitude of the node at (ax, ry, rz) from the Earth's centre (|.| = r), the reference
    point at distance rad: geodetic (nrlmsis: h_ref + r - R + R_E f (sin^2 psi_node -
    sin^2 psi_ref)) or geocentric above the equatorial radius (exponential: P_SHAPE = 0,
    h_ref = R - R_E)."""
    h = href + r - rad
    if p[P_SHAPE] != 0.0:
        sin_node = (ax * sx + ry * sy + rz * cz) / r
        h += p[P_SHAPE] * (sin_node * sin_node - sx * sx)
    return h


@njit(cache=True)
def drag_state(t, p, pos, vel, j, out):
    """Node j's physical relative wind and density: ``out`` (9,) = (v_rel (3), rho,
    d rho / dh, R_abs (3), altitude) in physical orbital components (dimensionless).  The
    recorder's and the tests' view of what the term sees."""
    ndim = pos.shape[1]
    sg = p[P_SIGN]
    we = p[P_EARTH_RATE]
    row, w, href, a, rd, om, ox, sx, sy, cz = _frame(p, t)
    ax = a + sg * (p[P_OFFSET_X] + pos[j, 0])
    ry = sg * (p[P_OFFSET_Y] + pos[j, 1])
    rz = pos[j, 2] if ndim == 3 else 0.0
    vx = sg * vel[j, 0]
    vy = sg * vel[j, 1]
    vz = vel[j, 2] if ndim == 3 else 0.0
    r = math.sqrt(ax * ax + ry * ry + rz * rz)
    h = _altitude(p, href, a, sx, sy, cz, ax, ry, rz, r)
    rho, drho = _density(p, row, w, h)
    out[0] = vx - om * ry - we * (sy * rz - cz * ry)
    out[1] = vy + om * ax - we * (cz * ax - sx * rz)
    out[2] = vz - we * (sx * ry - sy * ax)
    if p[P_ORBIT_N] != 0.0:  # the frame's radial velocity R' e_X and its turn omega_X e_X
        out[0] += rd
        out[1] -= ox * rz
        out[2] += ox * ry
    out[3] = rho
    out[4] = drho
    out[5] = ax
    out[6] = ry
    out[7] = rz
    out[8] = h


@njit(cache=True)
def drag(t, p, pos, vel, mass, m, out, jac_r, jac_v, flags):
    """Drag on nodes 0..m (module doc): force into ``out``, Jacobian blocks into ``jac_r``,
    ``jac_v`` (row-major ndim x ndim), or the power ``sum_j f_j . v_j`` (dimensionless)."""
    want_jac = (flags & F_JACOBIAN) != 0
    want_power = (flags & F_POWER) != 0
    want_force = (flags & F_FORCE) != 0
    if not (want_jac or want_power or want_force):
        return 0.0
    if pos.shape[1] == 2:
        if want_jac or m < 2:
            return _drag_planar(t, p, pos, vel, m, out, jac_r, jac_v, want_force, want_jac, 0, m)
        return _drag_planar_fast(t, p, pos, vel, m, out, jac_r, jac_v, want_force)
    return _drag_3d(t, p, pos, vel, m, out, jac_r, jac_v, want_force, want_jac)


@njit(cache=True)
def _drag_planar(t, p, pos, vel, m, out, jac_r, jac_v, want_force, want_jac, j_lo, j_hi):
    """The planar drag (an equatorial orbit: the wind is in the plane).  In the plane the
    cross flow is along the segment's normal n~ = (-d_Y, d_X) (d the segment, |n~| = l_k),
    so each half segment's force is ``-1/2 c rho (v.n~) |v.n~| n~ / l_k^2`` (c = 1/2 C_T d_T
    times 2 for the two halves' 1/2: no square root) and its velocity Jacobian
    ``-c rho |v.n~| n~ n~^T / l_k^2``.  Nodes j_lo..j_hi only (of the deployed 0..m).
    Returns their power."""
    sg = p[P_SIGN]
    we = p[P_EARTH_RATE]
    row, w, href, a, rd, om, _, _, _, cz = _frame(p, t)
    k_rot = om - we * cz  # the wind is (Omega - w_E cos i) e_Z x R in the plane (+ R' e_X)
    ct = p[P_TETHER]
    ox = a + sg * p[P_OFFSET_X]
    oy = sg * p[P_OFFSET_Y]
    power = 0.0
    # the unnormalized normal and squared length of the segment j-1 (node j-1 to node j)
    npx = 0.0
    npy = 0.0
    inv_p = 0.0
    if j_lo > 0:
        dx = sg * (pos[j_lo - 1, 0] - pos[j_lo, 0])
        dy = sg * (pos[j_lo - 1, 1] - pos[j_lo, 1])
        l2 = dx * dx + dy * dy
        inv_p = 1.0 / l2 if l2 > 0.0 else 0.0
        npx = -dy
        npy = dx
    for j in range(j_lo, j_hi + 1):
        px = sg * pos[j, 0]
        py = sg * pos[j, 1]
        vx = sg * vel[j, 0]
        vy = sg * vel[j, 1]
        if j < m:
            dx = px - sg * pos[j + 1, 0]
            dy = py - sg * pos[j + 1, 1]
        else:
            dx = px
            dy = py
        l2 = dx * dx + dy * dy
        inv = 1.0 / l2 if l2 > 0.0 else 0.0
        nx = -dy
        ny = dx
        ax = ox + px
        ry = oy + py
        wx = vx - k_rot * ry
        if rd != 0.0:
            wx += rd
        wy = vy + k_rot * ax
        r = math.sqrt(ax * ax + ry * ry)
        h = href + r - a  # in an equatorial orbit the node's latitude is the reference's
        rho, drho = _density(p, row, w, h)
        c = 0.5 * ct * rho
        vn = wx * nx + wy * ny
        g = -c * abs(vn) * vn * inv
        fx = g * nx
        fy = g * ny
        if want_jac:
            e = -2.0 * c * abs(vn) * inv
            j00 = e * nx * nx
            j01 = e * nx * ny
            j11 = e * ny * ny
        if j > 0:
            vp = wx * npx + wy * npy
            g = -c * abs(vp) * vp * inv_p
            fx += g * npx
            fy += g * npy
            if want_jac:
                e = -2.0 * c * abs(vp) * inv_p
                j00 += e * npx * npx
                j01 += e * npx * npy
                j11 += e * npy * npy
        else:  # the subsatellite's body drag
            cb = p[P_BODY] * rho
            sp = math.sqrt(wx * wx + wy * wy)
            fx -= cb * sp * wx
            fy -= cb * sp * wy
            if want_jac:
                isp = 1.0 / sp if sp > 0.0 else 0.0
                j00 -= cb * (sp + wx * wx * isp)
                j01 -= cb * (wx * wy * isp)
                j11 -= cb * (sp + wy * wy * isp)
        if want_force:
            out[j, 0] += sg * fx
            out[j, 1] += sg * fy
        power += fx * vx + fy * vy
        if want_jac:
            jac_v[j, 0] += j00
            jac_v[j, 1] += j01
            jac_v[j, 2] += j01
            jac_v[j, 3] += j11
            # J_r = J_v A + f grad(ln rho)^T, A = dv_rel/dR = k_rot [[0, -1], [1, 0]]
            gl = drho / (rho * r) if rho > 0.0 else 0.0
            jac_r[j, 0] += k_rot * j01 + fx * gl * ax
            jac_r[j, 1] += -k_rot * j00 + fx * gl * ry
            jac_r[j, 2] += k_rot * j11 + fy * gl * ax
            jac_r[j, 3] += -k_rot * j01 + fy * gl * ry
        npx = nx
        npy = ny
        inv_p = inv
    return power


@njit(cache=True)
def _drag_planar_fast(t, p, pos, vel, m, out, jac_r, jac_v, want_force):
    """:func:`_drag_planar` without the Jacobian (the explicit scheme's force pass, the
    power): the interior nodes 1..m-1 in one loop without branches, each segment's
    normal and 1 / l_k^2 computed once and carried to the next node (one division per
    segment), the density read by index arithmetic on the uniform altitude table (no
    search) from the time cell's column, blended in time once per call (one small array);
    the end nodes 0 and m (the body drag, the segment to O) by
    :func:`_drag_planar` on their own.  The same forces to rounding (tests/test_drag.py)."""
    sg = p[P_SIGN]
    row, w, href, a, rd, om, _, _, _, cz = _frame(p, t)
    k_rot = om - p[P_EARTH_RATE] * cz
    half_ct = 0.5 * p[P_TETHER]
    ox = a + sg * p[P_OFFSET_X]
    oy = sg * p[P_OFFSET_Y]
    nh = int(p[P_NH])
    qmax = nh - 1.0
    h_off = href - a - p[P_HT0]
    idh = 1.0 / p[P_DH]
    w0 = 1.0 - w
    # the density column of the time cell, linear in time, once per call (the same
    # products as per node, so the same numbers): per node four reads of it
    col = np.empty(nh)
    for i in range(nh):
        col[i] = w0 * p[row + i] + w * p[row + nh + i]
    power = 0.0
    # segment 0 (node 1 to node 0), carried as the segment "b" of node 1
    px = sg * pos[1, 0] if m >= 1 else 0.0
    py = sg * pos[1, 1] if m >= 1 else 0.0
    dxb = sg * pos[0, 0] - px
    dyb = sg * pos[0, 1] - py
    invb = 1.0 / (dxb * dxb + dyb * dyb)
    for j in range(1, m):
        x2 = sg * pos[j + 1, 0]
        y2 = sg * pos[j + 1, 1]
        vx = sg * vel[j, 0]
        vy = sg * vel[j, 1]
        dxa = px - x2
        dya = py - y2
        inva = 1.0 / (dxa * dxa + dya * dya)
        ax = ox + px
        ry = oy + py
        wx = vx - k_rot * ry + rd
        wy = vy + k_rot * ax
        q = (math.sqrt(ax * ax + ry * ry) + h_off) * idh
        q = min(max(q, 0.0), qmax)
        s0, c0, c1, c2, c3 = _cubic_weights(q, nh)
        c = half_ct * (c0 * col[s0] + c1 * col[s0 + 1] + c2 * col[s0 + 2] + c3 * col[s0 + 3])
        vna = wy * dxa - wx * dya
        vnb = wy * dxb - wx * dyb
        ga = -c * abs(vna) * vna * inva
        gb = -c * abs(vnb) * vnb * invb
        fx = -(ga * dya + gb * dyb)
        fy = ga * dxa + gb * dxb
        if want_force:
            out[j, 0] += sg * fx
            out[j, 1] += sg * fy
        power += fx * vx + fy * vy
        # segment j becomes the next node's segment "b"
        dxb = dxa
        dyb = dya
        invb = inva
        px = x2
        py = y2
    # the end nodes: the body drag on node 0, the segment to O on node m
    power += _drag_planar(t, p, pos, vel, m, out, jac_r, jac_v, want_force, False, 0, 0)
    power += _drag_planar(t, p, pos, vel, m, out, jac_r, jac_v, want_force, False, m, m)
    return power


@njit(cache=True)
def _drag_3d(t, p, pos, vel, m, out, jac_r, jac_v, want_force, want_jac):
    """The 3-D drag (any inclination).  Returns the power."""
    sg = p[P_SIGN]
    we = p[P_EARTH_RATE]
    row, w, href, a, rd, om, ox, sx, sy, cz = _frame(p, t)
    moving = p[P_ORBIT_N] != 0.0  # the frame's R' e_X and omega_X e_X (not on the circle)
    ct = p[P_TETHER]
    cb = p[P_BODY]
    power = 0.0
    # the tangent and length of the segment j-1 (node j-1 to node j), carried along
    tpx = 0.0
    tpy = 0.0
    tpz = 0.0
    lp = 0.0
    for j in range(m + 1):
        px = sg * pos[j, 0]
        py = sg * pos[j, 1]
        pz = pos[j, 2]
        vx = sg * vel[j, 0]
        vy = sg * vel[j, 1]
        vz = vel[j, 2]
        if j < m:
            qx = sg * pos[j + 1, 0]
            qy = sg * pos[j + 1, 1]
            qz = pos[j + 1, 2]
        else:
            qx = 0.0
            qy = 0.0
            qz = 0.0
        dx = px - qx
        dy = py - qy
        dz = pz - qz
        ln = math.sqrt(dx * dx + dy * dy + dz * dz)
        inv = 1.0 / ln if ln > 0.0 else 0.0
        tx = dx * inv
        ty = dy * inv
        tz = dz * inv
        ax = a + sg * p[P_OFFSET_X] + px
        ry = sg * p[P_OFFSET_Y] + py
        rz = pz
        wx = vx - om * ry - we * (sy * rz - cz * ry)
        wy = vy + om * ax - we * (cz * ax - sx * rz)
        wz = vz - we * (sx * ry - sy * ax)
        if moving:
            wx += rd
            wy -= ox * rz
            wz += ox * ry
        r = math.sqrt(ax * ax + ry * ry + rz * rz)
        h = _altitude(p, href, a, sx, sy, cz, ax, ry, rz, r)
        rho, drho = _density(p, row, w, h)
        fx = 0.0
        fy = 0.0
        fz = 0.0
        j00 = j01 = j02 = j11 = j12 = j22 = 0.0
        for side in range(2):
            if side == 0:
                if j == 0:
                    continue
                ex, ey, ez, half = tpx, tpy, tpz, 0.5 * lp
            else:
                ex, ey, ez, half = tx, ty, tz, 0.5 * ln
            c = ct * rho * half
            vt = wx * ex + wy * ey + wz * ez
            nx = wx - vt * ex
            ny = wy - vt * ey
            nz = wz - vt * ez
            sp = math.sqrt(nx * nx + ny * ny + nz * nz)
            fx -= c * sp * nx
            fy -= c * sp * ny
            fz -= c * sp * nz
            if want_jac:
                isp = 1.0 / sp if sp > 0.0 else 0.0
                j00 -= c * (sp * (1.0 - ex * ex) + nx * nx * isp)
                j01 -= c * (sp * (-ex * ey) + nx * ny * isp)
                j02 -= c * (sp * (-ex * ez) + nx * nz * isp)
                j11 -= c * (sp * (1.0 - ey * ey) + ny * ny * isp)
                j12 -= c * (sp * (-ey * ez) + ny * nz * isp)
                j22 -= c * (sp * (1.0 - ez * ez) + nz * nz * isp)
        if j == 0:  # the subsatellite's body drag
            c = cb * rho
            sp = math.sqrt(wx * wx + wy * wy + wz * wz)
            fx -= c * sp * wx
            fy -= c * sp * wy
            fz -= c * sp * wz
            if want_jac:
                isp = 1.0 / sp if sp > 0.0 else 0.0
                j00 -= c * (sp + wx * wx * isp)
                j01 -= c * (wx * wy * isp)
                j02 -= c * (wx * wz * isp)
                j11 -= c * (sp + wy * wy * isp)
                j12 -= c * (wy * wz * isp)
                j22 -= c * (sp + wz * wz * isp)
        if want_force:
            out[j, 0] += sg * fx
            out[j, 1] += sg * fy
            out[j, 2] += fz
        power += fx * vx + fy * vy + fz * vz
        if want_jac:
            # kernel blocks S J S (S = diag(s, s, 1)): the X-Z and Y-Z couplings take s
            jv = (j00, j01, sg * j02, j01, j11, sg * j12, sg * j02, sg * j12, j22)
            # dv_rel/dR = A: omega x - omega_E x; the density's gradient along R / r
            a00, a01, a02 = 0.0, -om + we * cz, -we * sy
            a10, a11, a12 = om - we * cz, 0.0, we * sx
            a20, a21, a22 = we * sy, -we * sx, 0.0
            if moving:
                a12 -= ox
                a21 += ox
            g = drho / (rho * r) if rho > 0.0 else 0.0
            gx, gy, gz = g * ax, g * ry, g * rz
            # physical J_r = J_v A + f grad(ln rho)^T
            jr0 = j00 * a00 + j01 * a10 + j02 * a20 + fx * gx
            jr1 = j00 * a01 + j01 * a11 + j02 * a21 + fx * gy
            jr2 = j00 * a02 + j01 * a12 + j02 * a22 + fx * gz
            jr3 = j01 * a00 + j11 * a10 + j12 * a20 + fy * gx
            jr4 = j01 * a01 + j11 * a11 + j12 * a21 + fy * gy
            jr5 = j01 * a02 + j11 * a12 + j12 * a22 + fy * gz
            jr6 = j02 * a00 + j12 * a10 + j22 * a20 + fz * gx
            jr7 = j02 * a01 + j12 * a11 + j22 * a21 + fz * gy
            jr8 = j02 * a02 + j12 * a12 + j22 * a22 + fz * gz
            jr = (jr0, jr1, sg * jr2, jr3, jr4, sg * jr5, sg * jr6, sg * jr7, jr8)
            for i in range(9):
                jac_v[j, i] += jv[i]
                jac_r[j, i] += jr[i]
        tpx, tpy, tpz, lp = tx, ty, tz, ln
    return power


@njit(cache=True)
def subsatellite_drag(t, p, pos, vel, out):
    """The body drag on the subsatellite alone: ``out`` (4,) = (F (3) physical orbital
    components, altitude of node 0: geodetic for nrlmsis, geocentric for exponential),
    dimensionless."""
    st = np.empty(9)
    drag_state(t, p, pos, vel, 0, st)
    sp = math.sqrt(st[0] * st[0] + st[1] * st[1] + st[2] * st[2])
    c = p[P_BODY] * st[3]
    for k in range(3):
        out[k] = -c * sp * st[k]
    out[3] = st[8]


class Drag(ForceTerm):
    """Atmospheric drag (exponential or NRLMSIS density, co-rotating atmosphere)."""

    name = "drag"
    Settings = DragSettings
    conservative = False
    function = staticmethod(drag)
    #: set by the scenario's ``[environment]`` section, not by a ``[[forces]]`` table
    environment_key: ClassVar[str | None] = "environment.atmosphere"

    @classmethod
    def parameters(cls, settings: Any, scaling: Scaling, system: DimensionlessSystem) -> np.ndarray:
        s: DragSettings = settings
        sc = scaling
        length = sc.unit("length")
        rate = system.omega / sc.unit("time")  # Omega, rad/s
        head = np.zeros(P_HEADER)
        head[P_SIGN] = 1.0 if s.direction == "up" else -1.0
        head[P_RADIUS] = s.semi_major_axis / length
        head[P_RATE] = system.omega
        head[P_EARTH_RATE] = sc.to_dimensionless(EARTH_ROTATION_RATE, "rate")
        head[P_U0] = s.argument_of_latitude
        head[P_SIN_I] = math.sin(s.inclination)
        head[P_COS_I] = math.cos(s.inclination)
        head[P_OFFSET_X] = system.d_cos_alpha
        head[P_OFFSET_Y] = system.d_sin_alpha
        head[P_TETHER] = 0.5 * s.drag_coefficient_tether * s.tether_diameter / length
        head[P_BODY] = (
            0.5 * s.drag_coefficient_subsatellite * sc.to_dimensionless(s.subsatellite_area, "area")
        )
        orbit = None if s.circular else s.orbit_samples(rate, TABLE_TIME_STEP)
        if s.atmosphere == "exponential":
            times, href, altitude, rho = exponential_table(s, orbit)
        else:
            table = density_table(s, rate, orbit)
            times, href = table.time, table.reference_altitude
            altitude, rho = table.altitude, np.exp(table.log_density)
            head[P_SHAPE] = EARTH_RADIUS * WGS84_FLATTENING / length
        t0, dt = check_uniform(times, "time")
        h0, dh = check_uniform(altitude, "altitude")
        head[P_T0] = sc.to_dimensionless(t0, "time")
        head[P_DT] = sc.to_dimensionless(dt, "time")
        head[P_HT0] = h0 / length
        head[P_DH] = dh / length
        head[P_NT], head[P_NH] = rho.shape
        parts = [head, np.asarray(href) / length, (rho / sc.unit("density")).reshape(-1)]
        if orbit is not None:
            # h_ref along the samples: the table's (nrlmsis, geodetic) or R - R_E (exponential)
            h_samples = orbit.radius - EARTH_RADIUS if s.atmosphere == "exponential" else href
            table = orbit_state_table(orbit, h_samples, sc)
            head[P_ORBIT_N] = table.shape[0]
            head[P_ORBIT_STEP] = sc.to_dimensionless(TABLE_TIME_STEP, "time")
            head[P_ORBIT_AT] = P_HEADER + href.size + rho.size
            parts.append(table.reshape(-1))
        return np.concatenate(parts)


def orbit_state_table(orbit: ReferenceOrbit, href: np.ndarray, scaling: Scaling) -> np.ndarray:
    """The orbit-state table of an eccentric or J2 reference orbit (layout
    :data:`ORBIT_QUANTITIES`; one row of 4 x 8 cubic coefficients per interval of the
    orbit's uniform samples, dimensionless): the not-a-knot cubic spline in time of R, R',
    omega_X, omega_Z, the Earth's axis in orbital components (the third column of the
    rotation ECI -> orbital) and h_ref (``href`` [m], one per sample), as
    :func:`tetherdyn.physics.environment.frame_table` splines the J2 frame."""
    from scipy.interpolate import CubicSpline

    length, time = scaling.unit("length"), scaling.unit("time")
    t = orbit.time / time
    values = np.column_stack(
        [
            orbit.radius / length,
            orbit.radius_rate * (time / length),
            orbit.angular_velocity[:, 0] * time,
            orbit.angular_velocity[:, 2] * time,
            orbit.rotation[:, :, 2],
            np.asarray(href) / length,
        ]
    )
    spline = CubicSpline(t, values, axis=0, bc_type="not-a-knot")
    # spline.c: (4, n, quantities), highest power first, in tau = t - t_k
    return np.ascontiguousarray(np.transpose(spline.c, (1, 2, 0)).reshape(t.size - 1, -1))


def exponential_table(s: DragSettings, orbit: ReferenceOrbit | None = None):
    """(times, h_ref, altitudes, rho) of the exponential atmosphere as the term reads it: two
    time rows (it does not change in time), the geocentric altitudes the tether can reach
    by TABLE_ALTITUDE_STEP (from the circle, or over the altitudes R - R_E of an eccentric
    or J2 orbit's samples ``orbit``, whose h_ref the orbit-state table holds),
    rho_0 exp(-(h - h_0)/H)."""
    h_orbit = s.semi_major_axis - EARTH_RADIUS
    lo = max(h_orbit - s.reach - TABLE_ALTITUDE_MARGIN, 0.0)
    hi = h_orbit + s.reach + TABLE_ALTITUDE_MARGIN
    if orbit is not None:
        lo = max(float(orbit.radius.min()) - EARTH_RADIUS - s.reach - TABLE_ALTITUDE_MARGIN, 0.0)
        hi = float(orbit.radius.max()) - EARTH_RADIUS + s.reach + TABLE_ALTITUDE_MARGIN
    lo = TABLE_ALTITUDE_STEP * math.floor(lo / TABLE_ALTITUDE_STEP)
    count = math.ceil((hi - lo) / TABLE_ALTITUDE_STEP) + 1
    altitude = lo + TABLE_ALTITUDE_STEP * np.arange(count)
    rho = exponential_density(altitude, s.reference_density, s.reference_altitude, s.scale_height)
    times = np.array([0.0, max(s.duration, TABLE_TIME_STEP)])
    return times, np.full(2, h_orbit), altitude, np.vstack([rho, rho])


def diameter_of(cross_section: float) -> float:
    """The tether's diameter [m] from its cross section [m^2] (Table 1: 2.0 mm)."""
    return tether_diameter(cross_section)
