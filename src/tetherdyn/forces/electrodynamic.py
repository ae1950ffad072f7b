"""The electrodynamic (Lorentz) force on a current-carrying tether (``[environment]
magnetic_field``, ``current``).

Built by the scenario from ``[orbit]`` and ``[environment]`` (not a ``[[forces]]`` table):
``environment.magnetic_field = "dipole"`` (the dipole aligned with the Earth's axis,
B_0 = 3.12e-5 T at the equatorial surface) or ``"igrf"`` (IGRF-14) adds this term when
``environment.current`` is not zero.  Dimensionless inside (through
:class:`~tetherdyn.parameters.Scaling` only).

Sign convention: **I > 0 flows along the tether from the main body (the reel-out point O)
toward the subsatellite** (docs/environment.md, "Lorentz force").  Segment k, from node k + 1
(or O for k = m) to node k, carries ``dl_k = r_k - r_{k+1}`` (r_{m+1} = O) and feels
``F_k = I dl_k x B``, lumped half to each end node (the half at O acts on the main body and is
left out); B is read at each end node.  For an upward tether in a prograde equatorial orbit
(B = +B_0 (R_E/r)^3 e_Z) a positive current gives a force along -Y, against the orbital
velocity (a drag; the tether's electromotive force drives such a current).

Field: a table in orbital components on (time along the run every 30 s, radial offset from
the reference every 5 km over the tether's reach), built before the run along the reference
orbit's true path (the circle, the Kepler ellipse or the J2 propagation, as for the drag:
:meth:`tetherdyn.forces.drag.OrbitalTermSettings.orbit_samples`),
read bilinearly at the node's radial offset (its horizontal offset is neglected: about 1e-3
of B per 10 km along track).  Frame: as the drag, S = diag(s, s, 1) maps the kernel frame to
the physical one (``system.deployment_direction``).

The force depends on the positions only (jac_v = 0); its position Jacobian on node j's own
position vanishes for a uniform field (the two half segments' dependences cancel), so the
blocks are left zero.  Power ``sum_j f_j . v_j`` (non-conservative: ``force_work``).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Literal

import numpy as np
from numba import njit
from pydantic import Field

from ..environment.magnetic import aligned_dipole_moment, dipole_field, igrf_field
from ..parameters import DimensionlessSystem, Real, Scaling
from ..physics.force_terms import F_FORCE, F_POWER
from .base import ForceTerm
from .drag import OrbitalTermSettings

#: Time step of the field table along the run, s.
FIELD_TIME_STEP = 30.0
#: Radial step of the field table, m (B varies as r^-3: linear interpolation errs by
#: about (3/2)(step/r)^2 ... below 1e-6).
FIELD_RADIAL_STEP = 5e3
#: Margin of the field table's radial range beyond the reach of the tether, m.
FIELD_MARGIN = 10e3

Q_SIGN = 0
Q_OFFSET_X = 1
Q_T0 = 2
Q_DT = 3
Q_X0 = 4
Q_DX = 5
Q_NT = 6
Q_NX = 7
Q_HEADER = 8  # then I B L / F_unit (nt x nx x 3), orbital components


class ElectrodynamicSettings(OrbitalTermSettings):
    """The Lorentz force I dl x B on the tether (from [orbit] and [environment])."""

    kind: Literal["electrodynamic"] = Field("electrodynamic", description="Force term")
    magnetic_field: Literal["dipole", "igrf"] = Field(description="Field model")
    current: Real = Field(description="Current I (> 0 from O to the subsatellite)", json_schema_extra={"unit": "A"})  # fmt: skip

    @property
    def out_of_plane(self) -> bool:
        """Out of the plane unless the aligned dipole is seen from an equatorial orbit (then
        B is along the orbit normal and I dl x B lies in the plane)."""
        if self.magnetic_field == "igrf":
            return True
        return abs(math.sin(self.inclination)) > 1e-12


def field_table(s: ElectrodynamicSettings, rate: float):
    """(times [s], radial offsets [m], B (nt, nx, 3) [T] in orbital components) along the
    reference orbit's true path (:meth:`~tetherdyn.forces.drag.OrbitalTermSettings.orbit_samples`:
    the circle, the Kepler ellipse or the J2 propagation), every FIELD_TIME_STEP, at radial
    offsets from the reference point along its own local vertical e_X(t)."""
    orbit = s.orbit_samples(rate, FIELD_TIME_STEP)
    times = orbit.time
    reach = s.reach + FIELD_MARGIN
    count = 2 * math.ceil(reach / FIELD_RADIAL_STEP) + 1
    offsets = -FIELD_RADIAL_STEP * (count // 2) + FIELD_RADIAL_STEP * np.arange(count)
    e_x = orbit.rotation[:, 0, :]
    points = orbit.position[:, None, :] + offsets[None, :, None] * e_x[:, None, :]
    if s.magnetic_field == "dipole":
        b_eci = dipole_field(points, aligned_dipole_moment())
    else:
        flat = igrf_field(orbit.epoch, np.repeat(times, count), points.reshape(-1, 3))
        b_eci = flat.reshape(times.size, count, 3)
    b_orb = np.einsum("nij,nkj->nki", orbit.rotation, b_eci)
    return times, offsets, b_orb


@njit(cache=True)
def electrodynamic(t, p, pos, vel, mass, m, out, jac_r, jac_v, flags):
    """I dl x B on nodes 0..m (module doc): force into ``out`` or the power."""
    want_force = (flags & F_FORCE) != 0
    want_power = (flags & F_POWER) != 0
    if not (want_force or want_power):
        return 0.0
    ndim = pos.shape[1]
    sg = p[Q_SIGN]
    nt = int(p[Q_NT])
    s = (t - p[Q_T0]) / p[Q_DT]
    s = min(max(s, 0.0), nt - 1.0)
    i = min(int(s), nt - 2)
    w = s - i
    power = 0.0
    # dl of the segment j-1 (node j to node j-1), carried along
    ppx = ppy = ppz = 0.0
    for j in range(m + 1):
        px = sg * pos[j, 0]
        py = sg * pos[j, 1]
        pz = pos[j, 2] if ndim == 3 else 0.0
        if j < m:
            qx = sg * pos[j + 1, 0]
            qy = sg * pos[j + 1, 1]
            qz = pos[j + 1, 2] if ndim == 3 else 0.0
        else:
            qx = qy = qz = 0.0
        lx = px - qx  # dl of segment j: from node j + 1 (or O) to node j
        ly = py - qy
        lz = pz - qz
        # B at the node: bilinear in (time, radial offset)
        b0, b1, b2 = _field_at(p, i, w, px)
        sx = lx
        sy = ly
        sz = lz
        if j > 0:
            sx += ppx
            sy += ppy
            sz += ppz
        # half of each adjacent segment: 1/2 (dl_j + dl_{j-1}) x (I B)
        fx = 0.5 * (sy * b2 - sz * b1)
        fy = 0.5 * (sz * b0 - sx * b2)
        fz = 0.5 * (sx * b1 - sy * b0)
        if want_force:
            out[j, 0] += sg * fx
            out[j, 1] += sg * fy
            if ndim == 3:
                out[j, 2] += fz
        vz = vel[j, 2] if ndim == 3 else 0.0
        power += fx * sg * vel[j, 0] + fy * sg * vel[j, 1] + fz * vz
        ppx, ppy, ppz = lx, ly, lz
    return power


@njit(cache=True, inline="always")
def _field_at(p, i, w, x):
    """I B L / F_unit at radial offset x (kernel frame, from O: x = 0 at O) in the time cell
    (i, w) of the table: bilinear, clamped to the table's offsets."""
    nx = int(p[Q_NX])
    q = (p[Q_OFFSET_X] * p[Q_SIGN] + x - p[Q_X0]) / p[Q_DX]
    q = min(max(q, 0.0), nx - 1.0)
    k = min(int(q), nx - 2)
    u = q - k
    r0 = Q_HEADER + (i * nx + k) * 3
    r1 = r0 + nx * 3
    b0 = (1.0 - w) * ((1.0 - u) * p[r0] + u * p[r0 + 3]) + w * ((1.0 - u) * p[r1] + u * p[r1 + 3])
    b1 = (1.0 - w) * ((1.0 - u) * p[r0 + 1] + u * p[r0 + 4]) + w * (
        (1.0 - u) * p[r1 + 1] + u * p[r1 + 4]
    )
    b2 = (1.0 - w) * ((1.0 - u) * p[r0 + 2] + u * p[r0 + 5]) + w * (
        (1.0 - u) * p[r1 + 2] + u * p[r1 + 5]
    )
    return b0, b1, b2


@njit(cache=True)
def lorentz_total(t, p, pos, m, out):
    """The total Lorentz force on the deployed tether, ``out`` (3,) = sum over the segments
    k = 0..m of I dl_k x B (physical orbital components, dimensionless force), each
    segment's two halves with B at its own end (as the term lumps them), the half at O
    included (it acts on the main body, so the term leaves it out of the node forces).
    For a straight tether in a uniform field: I (r_0 - O) x B, of magnitude I L B when the
    chord of length L is perpendicular to B."""
    ndim = pos.shape[1]
    sg = p[Q_SIGN]
    nt = int(p[Q_NT])
    s = (t - p[Q_T0]) / p[Q_DT]
    s = min(max(s, 0.0), nt - 1.0)
    i = min(int(s), nt - 2)
    w = s - i
    fx = fy = fz = 0.0
    for j in range(m + 1):
        px = sg * pos[j, 0]
        py = sg * pos[j, 1]
        pz = pos[j, 2] if ndim == 3 else 0.0
        if j < m:
            qx = sg * pos[j + 1, 0]
            qy = sg * pos[j + 1, 1]
            qz = pos[j + 1, 2] if ndim == 3 else 0.0
        else:
            qx = qy = qz = 0.0
        lx = 0.5 * (px - qx)  # half of segment j (node j + 1, or O, to node j)
        ly = 0.5 * (py - qy)
        lz = 0.5 * (pz - qz)
        # B at both ends of the segment
        b0, b1, b2 = _field_at(p, i, w, px)
        c0, c1, c2 = _field_at(p, i, w, qx)
        b0 += c0
        b1 += c1
        b2 += c2
        fx += ly * b2 - lz * b1
        fy += lz * b0 - lx * b2
        fz += lx * b1 - ly * b0
    out[0] = fx
    out[1] = fy
    out[2] = fz


class Electrodynamic(ForceTerm):
    """The Lorentz force on the current-carrying tether (dipole or IGRF field)."""

    name = "electrodynamic"
    Settings = ElectrodynamicSettings
    conservative = False
    function = staticmethod(electrodynamic)
    environment_key: ClassVar[str | None] = "environment.magnetic_field"

    @classmethod
    def parameters(cls, settings: Any, scaling: Scaling, system: DimensionlessSystem) -> np.ndarray:
        s: ElectrodynamicSettings = settings
        sc = scaling
        length = sc.unit("length")
        rate = system.omega / sc.unit("time")
        times, offsets, b = field_table(s, rate)
        head = np.zeros(Q_HEADER)
        head[Q_SIGN] = 1.0 if s.direction == "up" else -1.0
        head[Q_OFFSET_X] = system.d_cos_alpha
        head[Q_T0] = sc.to_dimensionless(times[0], "time")
        head[Q_DT] = sc.to_dimensionless(times[1] - times[0], "time")
        head[Q_X0] = offsets[0] / length
        head[Q_DX] = (offsets[1] - offsets[0]) / length
        head[Q_NT], head[Q_NX] = b.shape[0], b.shape[1]
        # F = I dl x B: with dl in length units, I B L / F_unit is the force per unit dl
        q = s.current * b * length / sc.unit("force")
        return np.concatenate([head, q.reshape(-1)])
