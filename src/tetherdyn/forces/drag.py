"""Atmospheric drag on the tether and the subsatellite (``[environment] atmosphere``).

Built by the scenario from its ``[orbit]`` and ``[environment]`` sections (not a
``[[forces]]`` table): ``environment.atmosphere = "exponential"`` or ``"nrlmsis"`` adds this
term.  Dimensionless inside (the paper's scaling, through :class:`~tetherdyn.parameters.Scaling`
only).  docs/model.md (section 4.14) has the equations, docs/environment.md how the models
reach the kernel.

Frame.  The kernels' frame is the orbital (Hill) frame of a circular reference orbit of
radius a = ``orbit.semi_major_axis`` turning at Omega = ``system.orbit_rate`` about Z, with X
along the deployment direction: ``system.deployment_direction = "up"`` (the paper's runs, X
radially out, Y along the orbital velocity) or ``"down"``, the same frame turned by pi
about Z (X toward the Earth, Y against the orbital velocity).  The unperturbed dynamics do
not see the difference; this term maps the node states to the physical orbital frame with
S = diag(s, s, 1), s = +1 (up) or -1 (down), and its force and Jacobians back.

Relative wind.  A node at R = d + r (d = (d cos alpha, d sin alpha, 0) the reel-out point's
offset from the centre of mass, r the node's position relative to O, physical components)
moving at r' relative to the frame has the inertial velocity
``V = (0, Omega a, 0) + Omega e_Z x R + r'`` (the reference point on the circle moves at
Omega a: the orbit is the kernels' circle, so that the frame's kinematics are consistent).
The atmosphere co-rotates with the Earth: its velocity is ``omega_E x (a e_X + R)`` with
``omega_E = w_E (sin i sin u, sin i cos u, cos i)`` in orbital components, u = u_0 + Omega t
the argument of latitude (u_0 = argument of perigee + true anomaly at t = 0).
``v_rel = V - omega_E x (a e_X + R)``.  For an inclined orbit v_rel has a Z component
(-w_E a sin i cos u, up to 465 sin i m/s): the term is out of the plane (a 3-D run).

Density.  ``exponential``: rho_0 exp(-(h - h_0)/H) at the geocentric altitude
h = |a e_X + R| - R_E (a spherical Earth of the equatorial radius).  ``nrlmsis``: the table
of :func:`tetherdyn.environment.atmosphere.msis_density_table` along the reference orbit
(sampled every 30 s over the run, 500 m in geodetic altitude over the range the tether can
reach), read by a clamped log-bilinear lookup at the node's geodetic altitude
h = h_ref(t) + (|a e_X + R| - a) + R_E f (sin^2 psi_node - sin^2 psi_ref)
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
    msis_density_table,
    tether_diameter,
)
from ..environment.constants import EARTH_RADIUS, EARTH_ROTATION_RATE, WGS84_FLATTENING
from ..environment.orbit import OrbitalElements, kepler_orbit
from ..parameters import DimensionlessSystem, Real, Scaling
from ..physics.force_terms import F_FORCE, F_JACOBIAN, F_POWER
from .base import ForceSettings, ForceTerm

#: Time step of the NRLMSIS table along the run, s (docs/environment.md: about 5e-5 error).
TABLE_TIME_STEP = 30.0
#: Altitude step of the NRLMSIS table, m (at most 4.2e-4 error over 100-400 km).
TABLE_ALTITUDE_STEP = 500.0
#: Margin of the NRLMSIS table's altitude range beyond the reach of the tether, m.
TABLE_ALTITUDE_MARGIN = 10e3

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
P_MODEL = 11  # 0 exponential, 1 table
P_RHO0 = 12
P_H0 = 13
P_SCALE = 14
P_EARTH_RADIUS = 15
P_FLATTENING = 16
P_T0 = 17
P_DT = 18
P_HT0 = 19
P_DH = 20
P_NT = 21
P_NH = 22
P_HEADER = 23  # then h_ref(t) (nt values), then ln rho (nt x nh, row-major)


class DragSettings(ForceSettings):
    """Atmospheric drag on the tether and the subsatellite (from [orbit] and [environment])."""

    kind: Literal["drag"] = Field("drag", description="Force term")
    atmosphere: Literal["exponential", "nrlmsis"] = Field(description="Density model")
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

    def elements(self, rate: float) -> OrbitalElements:
        """The circular reference orbit turning at ``rate`` [rad/s] (mu = rate^2 a^3)."""
        a = self.semi_major_axis
        return OrbitalElements(
            a, 0.0, self.inclination, self.raan, 0.0, self.argument_of_latitude,
            self.epoch, rate * rate * a**3,
        )  # fmt: skip


def density_table(settings: DragSettings, rate: float):
    """The NRLMSIS table the term reads (:class:`~tetherdyn.environment.atmosphere.DensityTable`):
    every TABLE_TIME_STEP over the run, the altitudes the tether can reach plus a margin."""
    s = settings
    steps = max(1, math.ceil(s.duration / TABLE_TIME_STEP))
    times = TABLE_TIME_STEP * np.arange(steps + 2)
    orbit = kepler_orbit(s.elements(rate), times)
    from ..environment.atmosphere import subsatellite_points

    _, _, href = subsatellite_points(orbit)
    lo = max(float(href.min()) - s.reach - TABLE_ALTITUDE_MARGIN, 0.0)
    hi = min(float(href.max()) + s.reach + TABLE_ALTITUDE_MARGIN, 1000e3)
    lo = TABLE_ALTITUDE_STEP * math.floor(lo / TABLE_ALTITUDE_STEP)
    hi = min(TABLE_ALTITUDE_STEP * math.ceil(hi / TABLE_ALTITUDE_STEP), 1000e3)
    weather = SpaceWeather(s.f107, s.f107a, s.ap)
    return msis_density_table(orbit, weather, lo, hi, TABLE_ALTITUDE_STEP, None)


@njit(cache=True, inline="always")
def _lookup(p, t, h):
    """(ln rho, d ln rho / dh) of the table at time t and altitude h (clamped to the grid)."""
    nt = int(p[P_NT])
    nh = int(p[P_NH])
    s = (t - p[P_T0]) / p[P_DT]
    if s < 0.0:
        s = 0.0
    if s > nt - 1:
        s = nt - 1.0
    i = min(int(s), nt - 2)
    w = s - i
    q = (h - p[P_HT0]) / p[P_DH]
    inside = 1.0
    if q < 0.0:
        q = 0.0
        inside = 0.0
    if q > nh - 1:
        q = nh - 1.0
        inside = 0.0
    k = min(int(q), nh - 2)
    u = q - k
    base = P_HEADER + nt + i * nh + k
    a00 = p[base]
    a01 = p[base + 1]
    a10 = p[base + nh]
    a11 = p[base + nh + 1]
    value = (1.0 - w) * ((1.0 - u) * a00 + u * a01) + w * ((1.0 - u) * a10 + u * a11)
    slope = inside * ((1.0 - w) * (a01 - a00) + w * (a11 - a10)) / p[P_DH]
    return value, slope


@njit(cache=True, inline="always")
def _reference_altitude(p, t):
    """Geodetic altitude of the reference point at time t (linear in the table's times)."""
    nt = int(p[P_NT])
    s = (t - p[P_T0]) / p[P_DT]
    if s < 0.0:
        s = 0.0
    if s > nt - 1:
        s = nt - 1.0
    i = min(int(s), nt - 2)
    w = s - i
    return (1.0 - w) * p[P_HEADER + i] + w * p[P_HEADER + i + 1]


@njit(cache=True, inline="always")
def _node_density(p, t, href, sx, sy, cz, rx, ry, rz):
    """(rho, d ln rho / d R along the radial direction) at the node R_abs = (rx, ry, rz)
    (physical orbital components from the Earth's centre)."""
    r = math.sqrt(rx * rx + ry * ry + rz * rz)
    if p[P_MODEL] == 0.0:
        h = r - p[P_EARTH_RADIUS]
        return p[P_RHO0] * math.exp(-(h - p[P_H0]) / p[P_SCALE]), -1.0 / p[P_SCALE], r
    sin_node = (rx * sx + ry * sy + rz * cz) / r
    shape = p[P_EARTH_RADIUS] * p[P_FLATTENING] * (sin_node * sin_node - sx * sx)
    h = href + r - p[P_RADIUS] + shape
    ln_rho, slope = _lookup(p, t, h)
    return math.exp(ln_rho), slope, r


@njit(cache=True)
def drag_state(t, p, pos, vel, j, out):
    """Node j's physical relative wind and density: ``out`` (8,) = (v_rel (3), rho,
    d ln rho / dh, R_abs (3)) in physical orbital components (dimensionless).  The
    recorder's and the tests' view of what the term sees."""
    ndim = pos.shape[1]
    sg = p[P_SIGN]
    a = p[P_RADIUS]
    om = p[P_RATE]
    we = p[P_EARTH_RATE]
    u = p[P_U0] + om * t
    sx = p[P_SIN_I] * math.sin(u)
    sy = p[P_SIN_I] * math.cos(u)
    cz = p[P_COS_I]
    href = _reference_altitude(p, t) if p[P_MODEL] != 0.0 else 0.0
    rx = sg * (p[P_OFFSET_X] + pos[j, 0])
    ry = sg * (p[P_OFFSET_Y] + pos[j, 1])
    rz = pos[j, 2] if ndim == 3 else 0.0
    vx = sg * vel[j, 0]
    vy = sg * vel[j, 1]
    vz = vel[j, 2] if ndim == 3 else 0.0
    ax = a + rx
    wx = vx - om * ry - we * (sy * rz - cz * ry)
    wy = vy + om * ax - we * (cz * ax - sx * rz)
    wz = vz - we * (sx * ry - sy * ax)
    rho, slope, _ = _node_density(p, t, href, sx, sy, cz, ax, ry, rz)
    out[0] = wx
    out[1] = wy
    out[2] = wz
    out[3] = rho
    out[4] = slope
    out[5] = ax
    out[6] = ry
    out[7] = rz


@njit(cache=True)
def drag(t, p, pos, vel, mass, m, out, jac_r, jac_v, flags):
    """Drag on nodes 0..m (module doc): force into ``out``, Jacobian blocks into ``jac_r``,
    ``jac_v`` (row-major ndim x ndim), or the power ``sum_j f_j . v_j`` (dimensionless)."""
    ndim = pos.shape[1]
    want_jac = (flags & F_JACOBIAN) != 0
    want_power = (flags & F_POWER) != 0
    want_force = (flags & F_FORCE) != 0
    if not (want_jac or want_power or want_force):
        return 0.0
    sg = p[P_SIGN]
    a = p[P_RADIUS]
    om = p[P_RATE]
    we = p[P_EARTH_RATE]
    u = p[P_U0] + om * t
    sx = p[P_SIN_I] * math.sin(u)
    sy = p[P_SIN_I] * math.cos(u)
    cz = p[P_COS_I]
    ct = p[P_TETHER]
    cb = p[P_BODY]
    href = _reference_altitude(p, t) if p[P_MODEL] != 0.0 else 0.0
    power = 0.0
    # the tangent and length of the segment j-1 (node j-1 to node j), carried along
    tpx = 0.0
    tpy = 0.0
    tpz = 0.0
    lp = 0.0
    for j in range(m + 1):
        # physical components of the node's position from O and velocity
        px = sg * pos[j, 0]
        py = sg * pos[j, 1]
        pz = pos[j, 2] if ndim == 3 else 0.0
        vx = sg * vel[j, 0]
        vy = sg * vel[j, 1]
        vz = vel[j, 2] if ndim == 3 else 0.0
        # segment j: node j to node j + 1 (to O for j = m)
        if j < m:
            qx = sg * pos[j + 1, 0]
            qy = sg * pos[j + 1, 1]
            qz = pos[j + 1, 2] if ndim == 3 else 0.0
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
        # the node from the Earth's centre, the relative wind
        ax = a + sg * p[P_OFFSET_X] + px
        ry = sg * p[P_OFFSET_Y] + py
        rz = pz
        wx = vx - om * ry - we * (sy * rz - cz * ry)
        wy = vy + om * ax - we * (cz * ax - sx * rz)
        wz = vz - we * (sx * ry - sy * ax)
        rho, slope, r = _node_density(p, t, href, sx, sy, cz, ax, ry, rz)
        fx = 0.0
        fy = 0.0
        fz = 0.0
        # velocity Jacobian (physical components), symmetric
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
            if ndim == 3:
                out[j, 2] += fz
        if want_power:
            power += fx * vx + fy * vy + fz * vz
        if want_jac:
            # kernel blocks S J S (S = diag(s, s, 1)): the X-Z and Y-Z couplings take s
            jv = (j00, j01, sg * j02, j01, j11, sg * j12, sg * j02, sg * j12, j22)
            # dv_rel/dR = A: Omega e_Z x - omega_E x; the density's gradient along R / r
            a00, a01, a02 = 0.0, -om + we * cz, -we * sy
            a10, a11, a12 = om - we * cz, 0.0, we * sx
            a20, a21, a22 = we * sy, -we * sx, 0.0
            g = slope / r  # d ln rho / dR = slope R_abs / r (radial)
            gx, gy, gz = g * ax, g * ry, g * rz
            # physical J_r = J_v A + f g^T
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
            if ndim == 3:
                for i in range(9):
                    jac_v[j, i] += jv[i]
                    jac_r[j, i] += jr[i]
            else:
                jac_v[j, 0] += jv[0]
                jac_v[j, 1] += jv[1]
                jac_v[j, 2] += jv[3]
                jac_v[j, 3] += jv[4]
                jac_r[j, 0] += jr[0]
                jac_r[j, 1] += jr[1]
                jac_r[j, 2] += jr[3]
                jac_r[j, 3] += jr[4]
        tpx, tpy, tpz, lp = tx, ty, tz, ln
    if want_power:
        return power
    return 0.0


@njit(cache=True)
def subsatellite_drag(t, p, pos, vel, out):
    """The body drag on the subsatellite alone: ``out`` (4,) = (F (3) physical orbital
    components, geodetic or geocentric altitude of node 0), dimensionless."""
    st = np.empty(8)
    drag_state(t, p, pos, vel, 0, st)
    sp = math.sqrt(st[0] * st[0] + st[1] * st[1] + st[2] * st[2])
    c = p[P_BODY] * st[3]
    for k in range(3):
        out[k] = -c * sp * st[k]
    ax, ry, rz = st[5], st[6], st[7]
    r = math.sqrt(ax * ax + ry * ry + rz * rz)
    if p[P_MODEL] == 0.0:
        out[3] = r - p[P_EARTH_RADIUS]
    else:
        u = p[P_U0] + p[P_RATE] * t
        sx = p[P_SIN_I] * math.sin(u)
        sy = p[P_SIN_I] * math.cos(u)
        sin_node = (ax * sx + ry * sy + rz * p[P_COS_I]) / r
        shape = p[P_EARTH_RADIUS] * p[P_FLATTENING] * (sin_node * sin_node - sx * sx)
        out[3] = _reference_altitude(p, t) + r - p[P_RADIUS] + shape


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
        head[P_EARTH_RADIUS] = EARTH_RADIUS / length
        head[P_FLATTENING] = WGS84_FLATTENING
        if s.atmosphere == "exponential":
            head[P_MODEL] = 0.0
            head[P_RHO0] = sc.to_dimensionless(s.reference_density, "density")
            head[P_H0] = s.reference_altitude / length
            head[P_SCALE] = s.scale_height / length
            return head
        table = density_table(s, rate)
        t0, dt, h0, dh, log_density = table.kernel_args()
        head[P_MODEL] = 1.0
        head[P_T0] = sc.to_dimensionless(t0, "time")
        head[P_DT] = sc.to_dimensionless(dt, "time")
        head[P_HT0] = h0 / length
        head[P_DH] = dh / length
        head[P_NT], head[P_NH] = log_density.shape
        ln_unit = math.log(sc.unit("density"))
        return np.concatenate(
            [
                head,
                table.reference_altitude / length,
                (log_density - ln_unit).reshape(-1),
            ]
        )


def diameter_of(cross_section: float) -> float:
    """The tether's diameter [m] from its cross section [m^2] (Table 1: 2.0 mm)."""
    return tether_diameter(cross_section)
