"""Geomagnetic field (dipole, IGRF) and the Lorentz force on a current-carrying tether.

Field models
------------
* **Dipole** (:func:`dipole_field`, compiled :func:`dipole_field_at`): with the "moment"
  k = mu_0 m / (4 pi) [T m^3]::

      B(r) = (3 (k . r_hat) r_hat - k) / r^3

  This is -grad of V = k . r / r^3, the n = 1 term of the IGRF potential with
  k = a^3 (g11, h11, g10) in ECEF (a = 6371.2 km the IGRF reference radius;
  :func:`igrf_dipole_moment`, coefficients interpolated linearly in time as ppigrf does).
  The **aligned dipole** (:func:`aligned_dipole_moment`) has k = -B0 R_E^3 z with
  B0 = 3.12e-5 T (:data:`DIPOLE_B0`, the textbook equatorial surface field of the centred
  dipole, e.g. Wertz, *Spacecraft Attitude Determination and Control*, 1978, App. H; the
  IGRF-2025 value a^3 |(g10, g11, h11)| / R_E^3 is 2.96e-5 T).  Sign convention: the Earth's
  dipole points to geographic south (g10 < 0), so the field at the magnetic equator points
  north: in a prograde equatorial orbit B = +B0 (R_E/r)^3 e_Z, i.e. B_Z = -g10' (R_E/r)^3
  with g10' = -B0 the signed axial coefficient at R_E.
* **IGRF-14** through ``ppigrf`` (:func:`igrf_field`): spherical harmonics to degree 13,
  valid 1900-2030 (:data:`IGRF_EPOCH_RANGE`; refused outside).  ppigrf's geocentric
  (r, colatitude, east longitude) inputs and its (B_r, B_theta, B_phi) output are converted to
  ECEF, then to ECI with the GMST rotation (:mod:`tetherdyn.environment.earth`).
  :func:`igrf_field_table` tabulates B in orbital-frame components on (time along the run,
  radial offset from the reference point) for the compiled bilinear lookup
  :func:`table_field`.  The coefficients are evaluated once per day of the run (at the middle
  of each day after the epoch): the secular variation, below 200 nT/yr, changes the field by
  less than 1e-5 of itself in a day.

Grid spacing.  Along the orbit the field's orbital-frame components vary mostly at twice the
orbital rate (a dipole seen from a circular orbit), so linear interpolation with a 30 s step
(:data:`DEFAULT_FIELD_TIME_STEP`) errs by about (30 s x 2 omega)^2 / 8 = 6e-4 of |B|
(measured at 2000 random points of a 51.6 deg orbit: at most 6e-4, 5e-4 at the 99th
percentile, all of it from the time interpolation); radially B ~ r^-3, so a 10 km step errs
by (10 km)^2 x 12 / (8 r^2) = 3e-6 (measured 5e-6).  Halving the time step quarters the error.  The tests check the table against direct ppigrf calls to
0.1 % of |B|.  A day at the defaults (2881 x 25 points) builds in 3.6 s.

Neglected: the external (magnetospheric, ionospheric) fields, tens of nT at LEO in quiet
times; the horizontal offset of a tether node from the reference point's radial line (read
the table at t + y / (r omega_Z) for an along-track offset y, as for the density).

Lorentz force
-------------
A straight segment dl carrying the current I feels dF = I dl x B (:func:`lorentz_force`).
Sign convention: **I > 0 flows from the main body toward the subsatellite**, and dl is the
segment vector in the same direction (from the node nearer the main body to the next one).
The work rate on a segment moving with velocity v is dF . v = -I (v x B) . dl
(:func:`lorentz_power`): with v the velocity relative to the co-rotating plasma,
(v x B) . dl is the motional EMF along dl (:func:`motional_emf`), and a current driven by
that EMF (I (v x B) . dl > 0) makes the force a drag.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from tetherdyn.environment.constants import EARTH_RADIUS, SECONDS_PER_DAY
from tetherdyn.environment.earth import as_epoch, ecef_to_eci, eci_to_ecef, epoch_times, gmst
from tetherdyn.environment.orbit import ReferenceOrbit, to_orbital
from tetherdyn.environment.tables import check_uniform, lookup_2d

FloatArray = NDArray[np.float64]

DIPOLE_B0 = 3.12e-5
"""Equatorial surface field of the aligned dipole [T] (textbook value)."""

IGRF_REFERENCE_RADIUS = 6371.2e3
"""Reference radius a of the IGRF spherical-harmonic expansion [m]."""

IGRF_EPOCH_RANGE = (np.datetime64("1900-01-01", "ns"), np.datetime64("2030-01-01", "ns"))
"""Dates covered by the IGRF-14 coefficients shipped with ppigrf, [start, end]."""

DEFAULT_FIELD_TIME_STEP = 30.0
"""Time step [s] of the IGRF table along the orbit."""

DEFAULT_RADIAL_STEP = 10e3
"""Radial step [m] of the IGRF table."""

NANOTESLA = 1e-9


def aligned_dipole_moment(b0: float = DIPOLE_B0) -> FloatArray:
    """k = mu_0 m / (4 pi) = -B0 R_E^3 z [T m^3] of the dipole aligned with the Earth's axis."""
    return np.array([0.0, 0.0, -b0 * EARTH_RADIUS**3])


def check_igrf_epochs(dates: NDArray[np.datetime64]) -> None:
    """ValueError naming the first date outside :data:`IGRF_EPOCH_RANGE`."""
    lo, hi = IGRF_EPOCH_RANGE
    bad = (dates < lo) | (dates > hi)
    if np.any(bad):
        raise ValueError(
            f"epoch {dates[bad][0]} is outside the IGRF-14 range {lo.astype('datetime64[D]')} "
            f"to {hi.astype('datetime64[D]')}"
        )


def igrf_dipole_moment(epoch: object) -> FloatArray:
    """k = a^3 (g11, h11, g10) [T m^3] in ECEF: the dipole (n = 1) part of IGRF at ``epoch``."""
    from ppigrf.ppigrf import read_shc

    date = as_epoch(epoch)
    check_igrf_epochs(np.atleast_1d(date))
    g, h = read_shc()
    when = g.index.values.astype("datetime64[ns]").astype("int64").astype(float)
    x = float(date.astype("int64"))
    g10 = np.interp(x, when, g[(1, 0)].to_numpy(dtype=float))
    g11 = np.interp(x, when, g[(1, 1)].to_numpy(dtype=float))
    h11 = np.interp(x, when, h[(1, 1)].to_numpy(dtype=float))
    return np.array([g11, h11, g10]) * NANOTESLA * IGRF_REFERENCE_RADIUS**3


def dipole_field(position: ArrayLike, moment: ArrayLike) -> FloatArray:
    """Dipole field (3 (k . r_hat) r_hat - k) / r^3 [T] at positions [m, ..., 3].

    ``moment`` k [T m^3] in the same frame as the positions (ECEF for the IGRF dipole; the
    aligned dipole is the same in ECI and ECEF).
    """
    r_vec = np.asarray(position, dtype=float)
    k = np.asarray(moment, dtype=float)
    r = np.linalg.norm(r_vec, axis=-1, keepdims=True)
    u = r_vec / r
    kr = np.sum(k * u, axis=-1, keepdims=True)
    return np.asarray((3.0 * kr * u - k) / r**3, dtype=float)


@njit(cache=True)
def dipole_field_at(position: np.ndarray, moment: np.ndarray, out: np.ndarray) -> None:
    """Compiled dipole field [T] at one position (3,) [m], moment (3,) [T m^3], into out (3,)."""
    r = np.sqrt(position[0] ** 2 + position[1] ** 2 + position[2] ** 2)
    kr = (moment[0] * position[0] + moment[1] * position[1] + moment[2] * position[2]) / r
    r3 = r * r * r
    for i in range(3):
        out[i] = (3.0 * kr * position[i] / r - moment[i]) / r3


def igrf_field_ecef(
    date: object, position_ecef: ArrayLike, max_degree: int = 13, min_degree: int = 1
) -> FloatArray:
    """IGRF field [T, ..., 3] in ECEF components at ECEF positions [m, ..., 3], on one date.

    Through ``ppigrf.igrf_gc`` (geocentric spherical inputs); degrees ``min_degree`` to
    ``max_degree``.  ValueError for a date outside :data:`IGRF_EPOCH_RANGE`.
    """
    import ppigrf

    when = as_epoch(date)
    check_igrf_epochs(np.atleast_1d(when))
    p = np.asarray(position_ecef, dtype=float)
    shape = p.shape
    p = p.reshape(-1, 3)
    r = np.linalg.norm(p, axis=-1)
    theta = np.arccos(np.clip(p[:, 2] / r, -1.0, 1.0))
    phi = np.arctan2(p[:, 1], p[:, 0])
    stamp = when.astype("datetime64[us]").item()
    br, bt, bp = ppigrf.igrf_gc(
        r / 1000.0,
        np.degrees(theta),
        np.degrees(phi),
        stamp,
        min_degree=min_degree,
        max_degree=max_degree,
    )
    br, bt, bp = (np.asarray(b, dtype=float).reshape(-1) for b in (br, bt, bp))
    st, ct, sp, cp = np.sin(theta), np.cos(theta), np.sin(phi), np.cos(phi)
    bx = br * st * cp + bt * ct * cp - bp * sp
    by = br * st * sp + bt * ct * sp + bp * cp
    bz = br * ct - bt * st
    return (np.stack([bx, by, bz], axis=-1) * NANOTESLA).reshape(shape)


def igrf_field(
    epoch: object, time: ArrayLike, position_eci: ArrayLike, max_degree: int = 13
) -> FloatArray:
    """IGRF field [T] in ECI components at ECI positions [m, (N, 3)] and times [s, (N,)].

    The coefficients are taken once per day of the run (the middle of each day after the
    epoch; module docstring); the Earth's rotation by GMST at each time.
    """
    t = np.atleast_1d(np.asarray(time, dtype=float))
    p = np.asarray(position_eci, dtype=float).reshape(-1, 3)
    if p.shape[0] != t.size:
        raise ValueError("one time per position is needed")
    check_igrf_epochs(epoch_times(epoch, t[[0, -1]] if t.size else t))
    angle = gmst(epoch, t)
    ecef = eci_to_ecef(p, angle)
    out = np.empty_like(ecef)
    day = np.floor(t / SECONDS_PER_DAY)
    for d in np.unique(day):
        sel = day == d
        date = epoch_times(epoch, np.array([(d + 0.5) * SECONDS_PER_DAY]))[0]
        out[sel] = igrf_field_ecef(date, ecef[sel], max_degree)
    return ecef_to_eci(out, angle)


@dataclass(frozen=True)
class FieldTable:
    """Magnetic field in orbital-frame components on (time, radial offset), for kernels.

    ``field`` [T] has shape (n_time, n_offset, 3) on the uniform grids ``time`` [s after
    ``epoch``] and ``radial_offset`` [m, along e_X from the reference point].
    """

    epoch: np.datetime64
    time: FloatArray
    radial_offset: FloatArray
    field: FloatArray

    def kernel_args(self) -> tuple[float, float, float, float, FloatArray]:
        """(t0, dt, x0, dx, field) for :func:`table_field`."""
        t0, dt = check_uniform(self.time, "time")
        x0, dx = check_uniform(self.radial_offset, "radial offset")
        return t0, dt, x0, dx, np.ascontiguousarray(self.field)

    def field_at(self, time: ArrayLike, radial_offset: ArrayLike) -> FloatArray:
        """Interpolated B [T, ..., 3] (orbital components) at times [s] and offsets [m].

        ValueError naming the value and the table's range outside the table.
        """
        t, x = np.broadcast_arrays(np.asarray(time, float), np.asarray(radial_offset, float))
        for values, grid, what, unit in (
            (t, self.time, "time", "s"),
            (x, self.radial_offset, "radial offset", "m"),
        ):
            span = 1e-9 * max(1.0, abs(grid[-1] - grid[0]))
            bad = ~((values >= grid[0] - span) & (values <= grid[-1] + span))
            if np.any(bad):
                raise ValueError(
                    f"{what} {float(values[bad].flat[0]):.6g} {unit} is outside the field "
                    f"table {grid[0]:.6g} {unit} to {grid[-1]:.6g} {unit}"
                )
        t0, dt, x0, dx, table = self.kernel_args()
        out = np.empty((*t.shape, 3))
        _table_field_many(t0, dt, x0, dx, table, t.ravel(), x.ravel(), out.reshape(-1, 3))
        return out


@njit(cache=True)
def table_field(
    t0: float,
    dt: float,
    x0: float,
    dx: float,
    field: np.ndarray,
    t: float,
    x: float,
    out: np.ndarray,
) -> None:
    """Compiled B [T] (orbital components) at time t [s], radial offset x [m], into out (3,).

    Bilinear interpolation (arguments from :meth:`FieldTable.kernel_args`); ValueError outside
    the table.
    """
    lookup_2d(t0, dt, x0, dx, field, t, x, out)


@njit(cache=True)
def _table_field_many(
    t0: float,
    dt: float,
    x0: float,
    dx: float,
    field: np.ndarray,
    t: np.ndarray,
    x: np.ndarray,
    out: np.ndarray,
) -> None:
    for k in range(t.size):
        lookup_2d(t0, dt, x0, dx, field, t[k], x[k], out[k])


def igrf_field_table(
    orbit: ReferenceOrbit,
    radial_min: float = -120e3,
    radial_max: float = 120e3,
    radial_step: float = DEFAULT_RADIAL_STEP,
    time_step: float | None = DEFAULT_FIELD_TIME_STEP,
    max_degree: int = 13,
) -> FieldTable:
    """Tabulate IGRF along the reference orbit on (time, radial offset), orbital components.

    Times: the orbit's samples every ``time_step`` [s] (a whole multiple of the orbit's step;
    ``None``: all).  Offsets from ``radial_min`` to ``radial_max`` [m] by ``radial_step`` [m]
    along e_X (outward) from the reference position.
    """
    if not radial_step > 0.0 or radial_max <= radial_min:
        raise ValueError(
            f"radial grid {radial_min!r} m to {radial_max!r} m by {radial_step!r} m is invalid"
        )
    count = round((radial_max - radial_min) / radial_step) + 1
    offsets = radial_min + radial_step * np.arange(count)
    _, orbit_step = check_uniform(orbit.time, "orbit time")
    stride = 1
    if time_step is not None:
        stride = round(time_step / orbit_step)
        if stride < 1 or abs(stride * orbit_step - time_step) > 1e-6 * time_step:
            raise ValueError(
                f"time_step {time_step!r} s must be a whole multiple of the orbit's step "
                f"{orbit_step!r} s"
            )
    if (orbit.time.size - 1) % stride:
        raise ValueError(
            f"the orbit's duration {orbit.time[-1]!r} s is not a whole number of "
            f"table steps {stride * orbit_step!r} s"
        )
    idx = np.arange(0, orbit.time.size, stride)
    t = orbit.time[idx]
    c = orbit.rotation[idx]
    e_x = c[:, 0, :]
    points = orbit.position[idx][:, None, :] + offsets[None, :, None] * e_x[:, None, :]
    times = np.repeat(t, offsets.size)
    b_eci = igrf_field(orbit.epoch, times, points.reshape(-1, 3), max_degree)
    b_eci = b_eci.reshape(t.size, offsets.size, 3)
    b_orb = np.einsum("nij,nkj->nki", c, b_eci)
    return FieldTable(as_epoch(orbit.epoch), t, np.asarray(offsets, dtype=float), b_orb)


def field_orbital(rotation: ArrayLike, field_eci: ArrayLike) -> FloatArray:
    """Orbital-frame components of ECI field vectors (C B)."""
    return to_orbital(rotation, field_eci)


# ---------------------------------------------------------------------------------------------
# Lorentz force


@njit(cache=True)
def lorentz_force(current: float, segment: np.ndarray, field: np.ndarray, out: np.ndarray) -> None:
    """Lorentz force I dl x B [N] on segments dl (n, 3) [m] in fields B (n, 3) [T], into out.

    ``current`` I [A], positive from the main body toward the subsatellite; dl from the node
    nearer the main body to the next (module docstring).  Any frame, the same for dl and B.
    """
    for k in range(segment.shape[0]):
        out[k, 0] = current * (segment[k, 1] * field[k, 2] - segment[k, 2] * field[k, 1])
        out[k, 1] = current * (segment[k, 2] * field[k, 0] - segment[k, 0] * field[k, 2])
        out[k, 2] = current * (segment[k, 0] * field[k, 1] - segment[k, 1] * field[k, 0])


@njit(cache=True)
def lorentz_power(force: np.ndarray, velocity: np.ndarray) -> float:
    """Work rate sum_k F_k . v_k [W] of forces (n, 3) [N] on segments moving at (n, 3) [m/s]."""
    total = 0.0
    for k in range(force.shape[0]):
        total += force[k, 0] * velocity[k, 0] + force[k, 1] * velocity[k, 1]
        total += force[k, 2] * velocity[k, 2]
    return total


@njit(cache=True)
def motional_emf(segment: np.ndarray, velocity: np.ndarray, field: np.ndarray) -> float:
    """Motional EMF sum_k (v_k x B_k) . dl_k [V] along the tether (main body -> subsatellite).

    ``velocity`` relative to the co-rotating plasma [m/s], ``field`` [T], ``segment`` [m],
    each (n, 3).
    """
    total = 0.0
    for k in range(segment.shape[0]):
        v, b, d = velocity[k], field[k], segment[k]
        total += (v[1] * b[2] - v[2] * b[1]) * d[0]
        total += (v[2] * b[0] - v[0] * b[2]) * d[1]
        total += (v[0] * b[1] - v[1] * b[0]) * d[2]
    return total
