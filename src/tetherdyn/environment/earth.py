"""Time, Earth rotation and WGS84 geodetic coordinates.

Frames
------
ECI
    The inertial frame of the mean equator and equinox of the epoch (z towards the mean
    pole, x towards the mean vernal equinox).  It is held fixed over a run: precession over a
    day is 0.14 arcsec and is neglected, and so are nutation (up to 17 arcsec), polar motion
    (0.3 arcsec) and UT1 - UTC (at most 0.9 s, 6.6e-5 rad of Earth rotation, 0.4 km of
    longitude at the equator).  Times are UTC and are used as UT1.
ECEF
    Earth-fixed: the ECI frame turned about z by the Greenwich mean sidereal time,
    ``r_ecef = R3(GMST) r_eci``.

GMST is the IAU 1982 expression (Aoki et al. 1982; Vallado, *Fundamentals of Astrodynamics
and Applications*, 4th ed., Eq. 3-45)::

    GMST [s] = 67310.54841 + (876600 h + 8640184.812866 s) T + 0.093104 T^2 - 6.2e-6 T^3

with T the Julian centuries of UT1 from J2000.0 (2000-01-01 12:00).

Geodetic coordinates are on the WGS84 ellipsoid; the inverse conversion (ECEF -> latitude,
longitude, height) iterates Bowring's formula to machine precision.
"""

from __future__ import annotations

import datetime as _dt

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tetherdyn.environment.constants import EARTH_RADIUS, SECONDS_PER_DAY, WGS84_E2

FloatArray = NDArray[np.float64]

J2000 = np.datetime64("2000-01-01T12:00:00", "ns")
"""The J2000.0 epoch (UT1 taken as UTC)."""


def as_epoch(epoch: object) -> np.datetime64:
    """An epoch as ``numpy.datetime64[ns]`` in UTC.

    Accepts a ``numpy.datetime64``, a ``datetime.datetime`` (naive: UTC; aware: converted to
    UTC), a ``datetime.date`` (midnight UTC) or an ISO 8601 string ("2024-03-20T12:00:00").
    Raises ValueError for anything else.
    """
    if isinstance(epoch, np.datetime64):
        if np.isnat(epoch):
            raise ValueError("epoch is NaT (not a time)")
        return epoch.astype("datetime64[ns]")
    if isinstance(epoch, _dt.datetime):
        if epoch.tzinfo is not None:
            epoch = epoch.astimezone(_dt.UTC).replace(tzinfo=None)
        return np.datetime64(epoch, "ns")
    if isinstance(epoch, _dt.date):
        return np.datetime64(epoch, "D").astype("datetime64[ns]")
    if isinstance(epoch, str):
        try:
            return np.datetime64(epoch.rstrip("Z"), "ns")
        except ValueError as exc:
            raise ValueError(f"epoch {epoch!r} is not an ISO 8601 date/time") from exc
    raise ValueError(f"epoch {epoch!r} is not a date/time (datetime64, datetime or ISO text)")


def epoch_times(epoch: object, time: ArrayLike) -> NDArray[np.datetime64]:
    """UTC date-times ``epoch + time`` for times [s] after the epoch (ns resolution)."""
    base = as_epoch(epoch)
    offsets = np.rint(np.asarray(time, dtype=float) * 1e9).astype("int64")
    return base + offsets.astype("timedelta64[ns]")


def days_since_j2000(epoch: object, time: ArrayLike = 0.0) -> FloatArray:
    """Days of UT1 (= UTC here) from J2000.0 to ``epoch + time``; ``time`` in s."""
    base = (as_epoch(epoch) - J2000) / np.timedelta64(1, "ns") / 1e9 / SECONDS_PER_DAY
    return np.asarray(base + np.asarray(time, dtype=float) / SECONDS_PER_DAY, dtype=float)


def gmst(epoch: object, time: ArrayLike = 0.0) -> FloatArray:
    """Greenwich mean sidereal time [rad, in 0..2 pi) at ``epoch + time`` (IAU 1982).

    ``time`` [s] after the epoch.  Accurate to the formula (about 0.1 ms of time); UT1 - UTC
    is neglected (module docstring).
    """
    days = days_since_j2000(epoch, time)
    centuries = days / 36525.0
    # (876600 h) T = 86400 s per day since J2000.0: whole days are whole turns and drop out,
    # which keeps the precision of the day fraction
    seconds = (
        67310.54841
        + (days - np.floor(days)) * SECONDS_PER_DAY
        + 8640184.812866 * centuries
        + 0.093104 * centuries**2
        - 6.2e-6 * centuries**3
    )
    angle = np.mod(seconds, SECONDS_PER_DAY) * (2.0 * np.pi / SECONDS_PER_DAY)
    return np.asarray(angle, dtype=float)


def rotation_z(angle: ArrayLike) -> FloatArray:
    """Frame rotations R3(angle) [..., 3, 3]: components in a frame turned by +angle about z."""
    a = np.asarray(angle, dtype=float)
    c, s = np.cos(a), np.sin(a)
    out = np.zeros((*a.shape, 3, 3))
    out[..., 0, 0] = c
    out[..., 0, 1] = s
    out[..., 1, 0] = -s
    out[..., 1, 1] = c
    out[..., 2, 2] = 1.0
    return out


def eci_to_ecef(position_eci: ArrayLike, sidereal_angle: ArrayLike) -> FloatArray:
    """ECEF components [m] of ECI vectors ``position_eci`` [..., 3] at GMST ``sidereal_angle`` [rad]."""
    return np.einsum("...ij,...j->...i", rotation_z(sidereal_angle), np.asarray(position_eci))


def ecef_to_eci(vector_ecef: ArrayLike, sidereal_angle: ArrayLike) -> FloatArray:
    """ECI components of ECEF vectors [..., 3] at GMST ``sidereal_angle`` [rad] (any unit)."""
    rot = rotation_z(sidereal_angle)
    return np.einsum("...ji,...j->...i", rot, np.asarray(vector_ecef))


def geodetic_to_ecef(latitude: ArrayLike, longitude: ArrayLike, height: ArrayLike) -> FloatArray:
    """ECEF position [m, ..., 3] of geodetic latitude, longitude [rad] and height [m] (WGS84)."""
    lat = np.asarray(latitude, dtype=float)
    lon = np.asarray(longitude, dtype=float)
    h = np.asarray(height, dtype=float)
    n = EARTH_RADIUS / np.sqrt(1.0 - WGS84_E2 * np.sin(lat) ** 2)
    x = (n + h) * np.cos(lat) * np.cos(lon)
    y = (n + h) * np.cos(lat) * np.sin(lon)
    z = (n * (1.0 - WGS84_E2) + h) * np.sin(lat)
    return np.stack(np.broadcast_arrays(x, y, z), axis=-1)


def ecef_to_geodetic(position_ecef: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Geodetic (latitude [rad], longitude [rad] in -pi..pi, height [m]) of ECEF positions [m].

    WGS84 ellipsoid.  Bowring's iteration on the reduced latitude, started from Bowring's
    1976 closed-form estimate; five iterations reach machine precision from the surface to
    beyond geostationary altitude (round trip with :func:`geodetic_to_ecef`: 2e-16 rad and
    2e-8 m up to 40000 km, 4e-9 m up to 2000 km).  Not for points within 50 km of the Earth's centre.
    """
    p_vec = np.asarray(position_ecef, dtype=float)
    x, y, z = p_vec[..., 0], p_vec[..., 1], p_vec[..., 2]
    a = EARTH_RADIUS
    b = a * np.sqrt(1.0 - WGS84_E2)
    ep2 = (a * a - b * b) / (b * b)
    p = np.hypot(x, y)
    lon = np.arctan2(y, x)
    beta = np.arctan2(z * a, p * b)  # reduced latitude, first guess
    lat = np.arctan2(z + ep2 * b * np.sin(beta) ** 3, p - WGS84_E2 * a * np.cos(beta) ** 3)
    for _ in range(5):
        beta = np.arctan2(b * np.sin(lat), a * np.cos(lat))
        lat = np.arctan2(z + ep2 * b * np.sin(beta) ** 3, p - WGS84_E2 * a * np.cos(beta) ** 3)
    sin_lat, cos_lat = np.sin(lat), np.cos(lat)
    n = a / np.sqrt(1.0 - WGS84_E2 * sin_lat**2)
    # height along the normal, well conditioned at every latitude
    h = p * cos_lat + z * sin_lat - a * a / n
    return lat, lon, h
