"""Atmosphere: density (exponential, NRLMSIS), co-rotating wind and aerodynamic drag.

Density
-------
* **Exponential**: rho = rho_0 exp(-(h - h_0)/H).  :data:`EXPONENTIAL_BANDS` is the
  piecewise table of Vallado, *Fundamentals of Astrodynamics and Applications*, 4th ed.
  (2013), Table 8-4 (US Standard Atmosphere 1976 below 25 km, CIRA-72 above): base altitude
  h_0, density rho_0 and scale height H per band.  :data:`DEFAULT_BAND` is its 200-250 km band
  (rho_0 = 2.789e-10 kg/m^3 at h_0 = 200 km, H = 37.105 km), the band of the paper's 6620 km
  orbit (242 km altitude).
* **NRLMSIS 2.1** through ``pymsis`` (Emmert et al. 2021), at given solar and geomagnetic
  indices (:class:`SpaceWeather`; always passed, so pymsis never downloads index files).
  :func:`msis_density_table` tabulates ln rho on (time along the run, geodetic altitude),
  evaluated at the reference orbit's sub-satellite geodetic latitude and longitude at each
  time sample (the density's dependence on local time, latitude and season along the orbit),
  for a compiled log-bilinear lookup :func:`table_density` usable inside kernels.

Grid spacing.  Linear interpolation of ln rho has the error (step^2 / 8) |d^2 ln rho / dq^2|.
In altitude d^2 ln rho / dh^2 = H'/H^2 is largest at the bottom of the thermosphere (about
5e-3 /km^2 at 100-130 km, 5e-4 /km^2 at 150 km, below 1e-4 /km^2 above 250 km).  Measured
against direct pymsis calls at random points (51.6 deg orbit, 3 h, 4000 points): with a 1 km
step the largest error is 1.0e-3 at 110-120 km, 1.3e-4 above 150 km; with the default 500 m
(:data:`DEFAULT_ALTITUDE_STEP`) 4.2e-4 over all of 100-400 km.  Along the orbit ln rho
varies by about +-0.4 over one revolution (day/night, latitude) with harmonics up to three
times the orbital rate, so a step of 30 s (about T/180; :data:`DEFAULT_TABLE_TIME_STEP`)
keeps the time error near 5e-5 (the error floor above 160 km).  The tests check the lookup
against direct pymsis calls at random points between grid nodes to 0.1 %.

A node of the tether is not at the sub-satellite point: its geodetic altitude is the
reference's plus the radial offset |r_ref + rho| - r_ref plus the ellipsoid's change of
radius between the two sub-points, a f (sin^2 psi_node - sin^2 psi_ref) (:func:`node_altitude`;
about 1 m for offsets of 100 km), and its latitude and longitude differ from the sub-satellite point by the horizontal offset (about 0.5 deg per
50 km): the table neglects that horizontal variation (the density changes by a factor of
about 2 over 180 deg of local time, so roughly 0.4 % per degree).  An along-track offset y
can be folded in by reading the table at t + y / (r omega_Z), where the reference point will
be.

Wind and drag
-------------
The atmosphere co-rotates with the Earth: its velocity at r is omega_E x r with
omega_E = 7.292115e-5 rad/s about the ECI z axis (winds relative to the rotating Earth are
neglected).  The drag forces use the velocity relative to it, v_rel = v - omega_E x r
(:func:`relative_velocity`, in orbital-frame components).

Drag on a tether segment (a cylinder of diameter d = sqrt(4 A_T / pi), only the cross-flow
component of the relative velocity acts; Eq. :func:`cylinder_drag`)::

    f = -1/2 rho C_D d |v_perp| v_perp   [N/m],   v_perp = v_rel - (v_rel . t) t

and on the subsatellite (sphere or a plate of area A facing the flow; :func:`body_drag`)::

    F = -1/2 rho C_D A |v_rel| v_rel   [N]

both with their Jacobians d f / d v_rel for implicit schemes and with F . v_rel <= 0.

Drag coefficients.  In free-molecular, hyperthermal flow all the incident momentum is absorbed
by the projected area (C_D = 2); molecules re-emitted diffusely at the wall temperature add
(pi^{3/2}/4)/s_w for a cylinder in cross flow and (2 sqrt(pi)/3)/s_w for a sphere
(:func:`hyperthermal_drag_coefficient`; s_w = V / sqrt(2 k T_w / m), about 14 for atomic oxygen
on a 300 K wall at 7.7 km/s: 2.10 and 2.09).  Incomplete accommodation and the thermal motion
of the incident gas raise this; the conventional value for satellites, C_D = 2.2 (Cook,
"Satellite drag coefficients", Planet. Space Sci. 13, 929, 1965), is the default for both
(:data:`DEFAULT_TETHER_DRAG_COEFFICIENT`, :data:`DEFAULT_BODY_DRAG_COEFFICIENT`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from tetherdyn.environment.constants import EARTH_RADIUS, EARTH_ROTATION_RATE, WGS84_FLATTENING
from tetherdyn.environment.earth import as_epoch, ecef_to_geodetic, eci_to_ecef, epoch_times, gmst
from tetherdyn.environment.orbit import ReferenceOrbit, to_orbital
from tetherdyn.environment.tables import check_uniform, lookup_2d_scalar

FloatArray = NDArray[np.float64]

# ---------------------------------------------------------------------------------------------
# exponential density

EXPONENTIAL_BANDS = np.array(
    [
        # base altitude [m], density at the base [kg/m^3], scale height [m]
        [0.0, 1.225, 7249.0],
        [25e3, 3.899e-2, 6349.0],
        [30e3, 1.774e-2, 6682.0],
        [40e3, 3.972e-3, 7554.0],
        [50e3, 1.057e-3, 8382.0],
        [60e3, 3.206e-4, 7714.0],
        [70e3, 8.770e-5, 6549.0],
        [80e3, 1.905e-5, 5799.0],
        [90e3, 3.396e-6, 5382.0],
        [100e3, 5.297e-7, 5877.0],
        [110e3, 9.661e-8, 7263.0],
        [120e3, 2.438e-8, 9473.0],
        [130e3, 8.484e-9, 12636.0],
        [140e3, 3.845e-9, 16149.0],
        [150e3, 2.070e-9, 22523.0],
        [180e3, 5.464e-10, 29740.0],
        [200e3, 2.789e-10, 37105.0],
        [250e3, 7.248e-11, 45546.0],
        [300e3, 2.418e-11, 53628.0],
        [350e3, 9.518e-12, 53298.0],
        [400e3, 3.725e-12, 58515.0],
        [450e3, 1.585e-12, 60828.0],
        [500e3, 6.967e-13, 63822.0],
        [600e3, 1.454e-13, 71835.0],
        [700e3, 3.614e-14, 88667.0],
        [800e3, 1.170e-14, 124640.0],
        [900e3, 5.245e-15, 181050.0],
        [1000e3, 3.019e-15, 268000.0],
    ]
)
"""Vallado (2013) Table 8-4: rows (h_0 [m], rho_0 [kg/m^3], H [m]); a band runs to the next h_0."""

DEFAULT_BAND = (2.789e-10, 200e3, 37105.0)
"""(rho_0 [kg/m^3], h_0 [m], H [m]) of the 200-250 km band of :data:`EXPONENTIAL_BANDS`."""


def exponential_density(
    altitude: ArrayLike,
    reference_density: float = DEFAULT_BAND[0],
    reference_altitude: float = DEFAULT_BAND[1],
    scale_height: float = DEFAULT_BAND[2],
) -> FloatArray:
    """rho = rho_0 exp(-(h - h_0)/H) [kg/m^3] at altitudes h [m] (one band; SI parameters)."""
    if scale_height <= 0.0 or reference_density <= 0.0:
        raise ValueError("reference_density and scale_height must be positive")
    h = np.asarray(altitude, dtype=float)
    return np.asarray(reference_density * np.exp(-(h - reference_altitude) / scale_height))


def piecewise_exponential_density(altitude: ArrayLike) -> FloatArray:
    """Density [kg/m^3] at altitudes [m] >= 0 from the bands of :data:`EXPONENTIAL_BANDS`.

    Above 1000 km the last band continues.  ValueError for a negative altitude.
    """
    h = np.asarray(altitude, dtype=float)
    if np.any(~np.isfinite(h)) or np.any(h < 0.0):
        bad = float(h[~(np.isfinite(h) & (h >= 0.0))].flat[0])
        raise ValueError(f"altitude {bad:g} m is outside the exponential table (0 m and up)")
    k = np.searchsorted(EXPONENTIAL_BANDS[:, 0], h, side="right") - 1
    base, rho0, scale = EXPONENTIAL_BANDS[k].T if h.ndim else EXPONENTIAL_BANDS[k]
    return np.asarray(rho0 * np.exp(-(h - base) / scale))


@njit(cache=True)
def exponential_density_at(
    altitude: float, reference_density: float, reference_altitude: float, scale_height: float
) -> float:
    """Compiled rho_0 exp(-(h - h_0)/H) [kg/m^3] at one altitude [m] (for kernels)."""
    return reference_density * np.exp(-(altitude - reference_altitude) / scale_height)


# ---------------------------------------------------------------------------------------------
# NRLMSIS

MSIS_EPOCH_RANGE = (np.datetime64("1957-10-01", "ns"), np.datetime64("2100-01-01", "ns"))
"""Epochs accepted for NRLMSIS, [start, end): from the start of the observed F10.7/Ap record
that pymsis distributes (CelesTrak, 1957-10-01) to 2100 (the model itself reads only the day
of the year and the UT; the range keeps the GMST formula and the inputs physical)."""

MSIS_ALTITUDE_RANGE = (0.0, 1000e3)
"""Geodetic altitudes [m] accepted for NRLMSIS (the model's domain)."""

F107_RANGE = (0.0, 500.0)
"""Accepted F10.7 and F10.7a, (0, 500] sfu (observed daily values: about 60-460)."""

AP_RANGE = (0.0, 400.0)
"""Accepted ap/Ap values, [0, 400] (the index's scale ends at 400)."""

DEFAULT_ALTITUDE_STEP = 500.0
"""Altitude step [m] of the NRLMSIS table (interpolation error < 0.05 % from 100 km up)."""

DEFAULT_TABLE_TIME_STEP = 30.0
"""Time step [s] of the NRLMSIS table along the orbit (about T/180)."""


@dataclass(frozen=True)
class SpaceWeather:
    """Solar and geomagnetic indices for NRLMSIS, held constant over a run.

    Parameters
    ----------
    f107
        Daily F10.7 solar radio flux of the previous day [sfu = 1e-22 W m^-2 Hz^-1]
        (default 150: moderate solar activity).
    f107a
        81-day average of F10.7 centred on the day [sfu] (default 150).
    ap
        Daily Ap index (default 4: geomagnetically quiet), or the 7 values NRLMSIS takes in
        its storm-time mode: daily Ap, the 3-hour ap of the current time, 3, 6 and 9 hours
        before, and the averages of the eight 3-hour values 12-33 and 36-57 hours before.
        Giving 7 values selects the storm-time mode (pymsis ``geomagnetic_activity=-1``).
    """

    f107: float = 150.0
    f107a: float = 150.0
    ap: float | tuple[float, ...] = 4.0

    def __post_init__(self) -> None:
        for name in ("f107", "f107a"):
            value = getattr(self, name)
            if not (np.isfinite(value) and F107_RANGE[0] < value <= F107_RANGE[1]):
                raise ValueError(
                    f"{name} = {float(value):g} sfu is outside the accepted range "
                    f"({F107_RANGE[0]:g}, {F107_RANGE[1]:g}] sfu"
                )
        aps = np.atleast_1d(np.asarray(self.ap, dtype=float))
        if aps.size not in (1, 7) or aps.ndim != 1:
            raise ValueError(f"ap must be one daily value or 7 values, got {aps.size}")
        for value in aps:
            if not (np.isfinite(value) and AP_RANGE[0] <= value <= AP_RANGE[1]):
                raise ValueError(
                    f"ap = {float(value):g} is outside the accepted range "
                    f"[{AP_RANGE[0]:g}, {AP_RANGE[1]:g}]"
                )
        if aps.size == 7:
            object.__setattr__(self, "ap", tuple(float(x) for x in aps))

    @property
    def storm_time(self) -> bool:
        """True when the 7 ap values (storm-time mode) are given."""
        return isinstance(self.ap, tuple)

    def ap_array(self) -> FloatArray:
        """The 7 ap values pymsis takes (a daily value repeated if only that is given)."""
        return np.asarray(np.broadcast_to(np.asarray(self.ap, dtype=float), (7,)), dtype=float)


def check_msis_epochs(dates: NDArray[np.datetime64]) -> None:
    """ValueError naming the first date outside :data:`MSIS_EPOCH_RANGE`."""
    lo, hi = MSIS_EPOCH_RANGE
    bad = (dates < lo) | (dates >= hi)
    if np.any(bad):
        raise ValueError(
            f"epoch {dates[bad][0]} is outside the NRLMSIS range {lo.astype('datetime64[D]')} "
            f"to {hi.astype('datetime64[D]')}"
        )


def _check_altitudes(altitude: FloatArray, lo: float, hi: float, what: str) -> None:
    bad = ~((altitude >= lo - 1e-6) & (altitude <= hi + 1e-6))
    if np.any(bad):
        raise ValueError(
            f"altitude {float(altitude[bad].flat[0]):.6g} m is outside {what} "
            f"{lo:.6g} m to {hi:.6g} m"
        )


def msis_density(
    epoch: object,
    time: ArrayLike,
    latitude: ArrayLike,
    longitude: ArrayLike,
    altitude: ArrayLike,
    weather: SpaceWeather | None = None,
    version: float = 2.1,
) -> FloatArray:
    """NRLMSIS total mass density [kg/m^3] at points along a path (pymsis fly-through mode).

    ``time`` [s] after ``epoch``; geodetic ``latitude``, ``longitude`` [rad] and ``altitude``
    [m] on WGS84; all broadcast to one shape.  ``weather`` defaults to
    :class:`SpaceWeather` ().  ValueError for an epoch or altitude out of range.
    """
    import pymsis

    weather = SpaceWeather() if weather is None else weather
    t, lat, lon, h = np.broadcast_arrays(
        np.asarray(time, float), np.asarray(latitude, float),
        np.asarray(longitude, float), np.asarray(altitude, float),
    )  # fmt: skip
    shape = t.shape
    dates = epoch_times(epoch, t.ravel())
    check_msis_epochs(dates)
    _check_altitudes(h, *MSIS_ALTITUDE_RANGE, "the NRLMSIS range")
    n = dates.size
    options = {"geomagnetic_activity": -1.0} if weather.storm_time else {}
    out = pymsis.calculate(
        dates,
        np.degrees(lon.ravel()),
        np.degrees(lat.ravel()),
        h.ravel() / 1000.0,
        np.full(n, weather.f107),
        np.full(n, weather.f107a),
        np.repeat(weather.ap_array()[None, :], n, axis=0),
        version=version,
        **options,  # type: ignore[arg-type]
    )
    return np.asarray(out[..., 0], dtype=float).reshape(shape)


def subsatellite_points(orbit: ReferenceOrbit) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Geodetic latitude [rad], longitude [rad] and height [m] of the reference orbit."""
    angle = gmst(orbit.epoch, orbit.time)
    return ecef_to_geodetic(eci_to_ecef(orbit.position, angle))


@dataclass(frozen=True)
class DensityTable:
    """NRLMSIS density on (time along the run, geodetic altitude), for kernel lookups.

    ``log_density`` [ln(kg/m^3)] has shape (n_time, n_altitude) on the uniform grids
    ``time`` [s after ``epoch``] and ``altitude`` [m]; ``latitude``, ``longitude`` [rad] and
    ``reference_altitude`` [m] are the reference orbit's geodetic sub-satellite track at the
    time samples.  :meth:`density` interpolates (log-bilinear) with range checks;
    :meth:`kernel_args` gives the arguments of the compiled :func:`table_density`.
    """

    epoch: np.datetime64
    time: FloatArray
    altitude: FloatArray
    log_density: FloatArray
    latitude: FloatArray
    longitude: FloatArray
    reference_altitude: FloatArray
    weather: SpaceWeather

    def kernel_args(self) -> tuple[float, float, float, float, FloatArray]:
        """(t0, dt, h0, dh, log_density) for :func:`table_density`."""
        t0, dt = check_uniform(self.time, "time")
        h0, dh = check_uniform(self.altitude, "altitude")
        return t0, dt, h0, dh, np.ascontiguousarray(self.log_density)

    def density(self, time: ArrayLike, altitude: ArrayLike) -> FloatArray:
        """Interpolated density [kg/m^3] at times [s] and geodetic altitudes [m] (broadcast).

        ValueError naming the value and the table's range for a point outside the table.
        """
        t, h = np.broadcast_arrays(np.asarray(time, float), np.asarray(altitude, float))
        _check_altitudes(h, self.altitude[0], self.altitude[-1], "the density table's altitudes")
        bad = ~((t >= self.time[0] - 1e-9) & (t <= self.time[-1] + 1e-9))
        if np.any(bad):
            raise ValueError(
                f"time {float(t[bad].flat[0]):.6g} s is outside the density table "
                f"{self.time[0]:.6g} s to {self.time[-1]:.6g} s"
            )
        t0, dt, h0, dh, table = self.kernel_args()
        out = np.empty(t.shape)
        _table_density_many(t0, dt, h0, dh, table, t.ravel(), h.ravel(), out.reshape(-1))
        return out


@njit(cache=True)
def table_density(
    t0: float, dt: float, h0: float, dh: float, log_density: np.ndarray, t: float, h: float
) -> float:
    """Compiled density [kg/m^3] at time t [s] and geodetic altitude h [m] from a table.

    Linear interpolation of ln rho in time and altitude (arguments from
    :meth:`DensityTable.kernel_args`).  ValueError outside the table.
    """
    return float(np.exp(lookup_2d_scalar(t0, dt, h0, dh, log_density, t, h)))


@njit(cache=True)
def _table_density_many(
    t0: float,
    dt: float,
    h0: float,
    dh: float,
    log_density: np.ndarray,
    t: np.ndarray,
    h: np.ndarray,
    out: np.ndarray,
) -> None:
    for k in range(t.size):
        out[k] = np.exp(lookup_2d_scalar(t0, dt, h0, dh, log_density, t[k], h[k]))


def msis_density_table(
    orbit: ReferenceOrbit,
    weather: SpaceWeather | None = None,
    altitude_min: float = 100e3,
    altitude_max: float = 400e3,
    altitude_step: float = DEFAULT_ALTITUDE_STEP,
    time_step: float | None = DEFAULT_TABLE_TIME_STEP,
    version: float = 2.1,
) -> DensityTable:
    """Tabulate NRLMSIS density along the reference orbit on (time, geodetic altitude).

    The table's times are the orbit's samples taken every ``time_step`` [s] (a whole multiple
    of the orbit's step; ``None``: every sample); altitudes from ``altitude_min`` to
    ``altitude_max`` [m] by ``altitude_step`` [m].  At each time the density is evaluated at
    the orbit's geodetic sub-satellite latitude and longitude for every altitude of the grid.
    Cost: a day at the defaults is 2881 x 601 points, 2.1 s (measured on the shared 2-core
    machine).
    """
    weather = SpaceWeather() if weather is None else weather
    check_msis_epochs(epoch_times(orbit.epoch, orbit.time[[0, -1]]))
    if not altitude_step > 0.0:
        raise ValueError(f"altitude_step {altitude_step!r} m must be positive")
    _check_altitudes(
        np.array([altitude_min, altitude_max]), *MSIS_ALTITUDE_RANGE, "the NRLMSIS range"
    )
    if altitude_max <= altitude_min:
        raise ValueError(
            f"altitude_max {altitude_max!r} m must exceed altitude_min {altitude_min!r} m"
        )
    count = round((altitude_max - altitude_min) / altitude_step) + 1
    altitude = altitude_min + altitude_step * np.arange(count)
    if altitude[-1] < altitude_max - 1e-6:
        altitude = np.append(altitude, altitude[-1] + altitude_step)
    _, orbit_step = check_uniform(orbit.time, "orbit time")
    stride = 1
    if time_step is not None:
        stride = round(time_step / orbit_step)
        if stride < 1 or abs(stride * orbit_step - time_step) > 1e-6 * time_step:
            raise ValueError(
                f"time_step {time_step!r} s must be a whole multiple of the orbit's step "
                f"{orbit_step!r} s"
            )
    idx = np.arange(0, orbit.time.size, stride)
    if idx[-1] != orbit.time.size - 1 and (orbit.time.size - 1) % stride:
        raise ValueError(
            f"the orbit's duration {orbit.time[-1]!r} s is not a whole number of "
            f"table steps {stride * orbit_step!r} s"
        )
    lat, lon, href = subsatellite_points(orbit)
    t = orbit.time[idx]
    tt, hh = np.meshgrid(t, altitude, indexing="ij")
    la = np.repeat(lat[idx][:, None], altitude.size, axis=1)
    lo = np.repeat(lon[idx][:, None], altitude.size, axis=1)
    rho = msis_density(orbit.epoch, tt, la, lo, hh, weather, version)
    return DensityTable(
        as_epoch(orbit.epoch),
        t,
        np.asarray(altitude, dtype=float),
        np.log(rho),
        lat[idx],
        lon[idx],
        href[idx],
        weather,
    )


@njit(cache=True)
def node_altitude(
    reference_altitude: float,
    reference_radius: float,
    earth_axis: np.ndarray,
    x: float,
    y: float,
    z: float,
) -> float:
    """Geodetic altitude [m] of a node at orbital-frame offset (x, y, z) [m] from the reference.

    ``reference_altitude`` [m] and ``reference_radius`` [m] of the reference point,
    ``earth_axis`` (3,) the ECI z axis in orbital components (the third column of the
    rotation C; the ``ORBIT_EARTH_RATE`` columns of the orbit's kernel table over omega_E).  With the ellipsoid's radius a (1 - f sin^2 psi) at geocentric latitude psi::

        h = h_ref + (|r_node| - r_ref) + a f (sin^2 psi_node - sin^2 psi_ref)

    The second term is the radial offset, the third the ellipsoid's shape between the two
    sub-points (up to 3.4 m per km of north-south offset at 45 deg latitude).  Measured against
    the exact geodetic conversion for offsets up to 100 km: at most 1.1 m (0-52 deg latitude;
    3e-5 of the density at a 37 km scale height), against up to 415 m without the third term.
    """
    rx = reference_radius + x
    r_node = np.sqrt(rx * rx + y * y + z * z)
    sin_ref = earth_axis[0]
    sin_node = (rx * earth_axis[0] + y * earth_axis[1] + z * earth_axis[2]) / r_node
    shape = EARTH_RADIUS * WGS84_FLATTENING * (sin_node * sin_node - sin_ref * sin_ref)
    return reference_altitude + r_node - reference_radius + shape


# ---------------------------------------------------------------------------------------------
# co-rotating atmosphere


def earth_rotation_orbital(rotation: ArrayLike, rate: float = EARTH_ROTATION_RATE) -> FloatArray:
    """The Earth's angular velocity omega_E z_ECI [rad/s] in orbital components, C omega_E."""
    c = np.asarray(rotation, dtype=float)
    return np.asarray(rate * c[..., :, 2], dtype=float)


def corotation_velocity(position_eci: ArrayLike, rate: float = EARTH_ROTATION_RATE) -> FloatArray:
    """Velocity [m/s] of the co-rotating atmosphere omega_E x r at ECI positions [m, ..., 3]."""
    r = np.asarray(position_eci, dtype=float)
    return np.asarray(np.cross(np.array([0.0, 0.0, rate]), r), dtype=float)


@njit(cache=True)
def relative_velocity(
    earth_rate_orbital: np.ndarray,
    reference_position: np.ndarray,
    reference_velocity: np.ndarray,
    frame_rate: np.ndarray,
    offset: np.ndarray,
    offset_rate: np.ndarray,
    out: np.ndarray,
) -> None:
    """Velocity of nodes relative to the co-rotating atmosphere, in orbital components [m/s].

    ``out[k] = v_ref + omega_f x rho_k + rho'_k - omega_E x (r_ref + rho_k)`` with every
    vector in orbital-frame components: ``earth_rate_orbital`` omega_E (3,) [rad/s]
    (:func:`earth_rotation_orbital`), ``reference_position`` (r, 0, 0) [m] and
    ``reference_velocity`` (r', h/r, 0) [m/s] of the reference point, ``frame_rate`` the
    frame's angular velocity (3,) [rad/s], ``offset`` rho (n, 3) [m] and ``offset_rate``
    rho' (n, 3) [m/s] the nodes' positions and velocities relative to the orbital frame.
    """
    w = frame_rate
    e = earth_rate_orbital
    for k in range(offset.shape[0]):
        px, py, pz = offset[k, 0], offset[k, 1], offset[k, 2]
        rx = reference_position[0] + px
        ry = reference_position[1] + py
        rz = reference_position[2] + pz
        out[k, 0] = (
            reference_velocity[0]
            + w[1] * pz
            - w[2] * py
            + offset_rate[k, 0]
            - (e[1] * rz - e[2] * ry)
        )
        out[k, 1] = (
            reference_velocity[1]
            + w[2] * px
            - w[0] * pz
            + offset_rate[k, 1]
            - (e[2] * rx - e[0] * rz)
        )
        out[k, 2] = (
            reference_velocity[2]
            + w[0] * py
            - w[1] * px
            + offset_rate[k, 2]
            - (e[0] * ry - e[1] * rx)
        )


def reference_state_orbital(orbit: ReferenceOrbit, index: int) -> tuple[FloatArray, FloatArray]:
    """The reference point's position and velocity in its orbital frame at sample ``index``."""
    c = orbit.rotation[index]
    return to_orbital(c, orbit.position[index]), to_orbital(c, orbit.velocity[index])


# ---------------------------------------------------------------------------------------------
# drag

DEFAULT_TETHER_DRAG_COEFFICIENT = 2.2
"""C_D of the tether in cross flow (free-molecular; module docstring)."""

DEFAULT_BODY_DRAG_COEFFICIENT = 2.2
"""C_D of the subsatellite (Cook 1965; module docstring)."""


def tether_diameter(cross_section: float) -> float:
    """Diameter d = sqrt(4 A_T / pi) [m] of a round tether of cross section A_T [m^2]."""
    if not cross_section > 0.0:
        raise ValueError(f"cross_section {cross_section!r} m^2 must be positive")
    return float(np.sqrt(4.0 * cross_section / np.pi))


def hyperthermal_drag_coefficient(shape: str, wall_speed_ratio: float) -> float:
    """Free-molecular C_D, hyperthermal incident flow, diffuse re-emission at the wall.

    ``shape`` "cylinder" (cross flow, per projected area d L): 2 + (pi^{3/2}/4)/s_w;
    "sphere" (per pi R^2): 2 + (2 sqrt(pi)/3)/s_w; "plate" (facing the flow, per its area):
    2 + sqrt(pi)/s_w.  ``wall_speed_ratio`` s_w = V / sqrt(2 k T_w / m) > 0.  The re-emitted
    flux carries the mean normal momentum (sqrt(pi)/2) sqrt(2 k T_w / m) per molecule, and
    its drag integrates cos^2 of the incidence over the windward surface.
    """
    if not wall_speed_ratio > 0.0:
        raise ValueError(f"wall_speed_ratio {wall_speed_ratio!r} must be positive")
    factors = {
        "cylinder": np.pi**1.5 / 4.0,
        "sphere": 2.0 * np.sqrt(np.pi) / 3.0,
        "plate": np.sqrt(np.pi),
    }
    if shape not in factors:
        raise ValueError(f"shape {shape!r} must be one of {sorted(factors)}")
    return float(2.0 + factors[shape] / wall_speed_ratio)


@njit(cache=True)
def cylinder_drag(
    density: np.ndarray,
    drag_coefficient: float,
    diameter: float,
    velocity: np.ndarray,
    tangent: np.ndarray,
    force: np.ndarray,
    jacobian: np.ndarray,
) -> None:
    """Cross-flow drag per unit length on tether segments, and its Jacobian in velocity.

    For each segment k: ``f = -1/2 rho C_D d |w| w`` [N/m] with w = P v, P = I - t t^T,
    ``v`` the velocity relative to the atmosphere [m/s] and ``t`` the unit tangent; the
    Jacobian ``d f / d v = -1/2 rho C_D d (|w| P + w w^T / |w|)`` [N s/m^2] (zero at w = 0).
    Shapes: ``density`` (n,) [kg/m^3], ``velocity`` and ``tangent`` (n, 3) (the tangent is
    normalised here), outputs ``force`` (n, 3) and ``jacobian`` (n, 3, 3).
    """
    for k in range(velocity.shape[0]):
        tx, ty, tz = tangent[k, 0], tangent[k, 1], tangent[k, 2]
        norm = np.sqrt(tx * tx + ty * ty + tz * tz)
        tx, ty, tz = tx / norm, ty / norm, tz / norm
        vt = velocity[k, 0] * tx + velocity[k, 1] * ty + velocity[k, 2] * tz
        w0 = velocity[k, 0] - vt * tx
        w1 = velocity[k, 1] - vt * ty
        w2 = velocity[k, 2] - vt * tz
        speed = np.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
        c = 0.5 * density[k] * drag_coefficient * diameter
        force[k, 0] = -c * speed * w0
        force[k, 1] = -c * speed * w1
        force[k, 2] = -c * speed * w2
        t = (tx, ty, tz)
        w = (w0, w1, w2)
        for i in range(3):
            for j in range(3):
                p_ij = (1.0 if i == j else 0.0) - t[i] * t[j]
                extra = w[i] * w[j] / speed if speed > 0.0 else 0.0
                jacobian[k, i, j] = -c * (speed * p_ij + extra)


@njit(cache=True)
def body_drag(
    density: float, drag_coefficient: float, area: float, velocity: np.ndarray,
    force: np.ndarray, jacobian: np.ndarray,
) -> None:  # fmt: skip
    """Drag on a compact body, ``F = -1/2 rho C_D A |v| v`` [N], and ``dF/dv`` [N s/m].

    ``density`` [kg/m^3], ``area`` A [m^2] (projected: pi R^2 for a sphere, the plate's area
    for a plate facing the flow), ``velocity`` (3,) relative to the atmosphere [m/s];
    Jacobian ``-1/2 rho C_D A (|v| I + v v^T / |v|)`` into ``jacobian`` (3, 3).
    """
    speed = np.sqrt(velocity[0] ** 2 + velocity[1] ** 2 + velocity[2] ** 2)
    c = 0.5 * density * drag_coefficient * area
    for i in range(3):
        force[i] = -c * speed * velocity[i]
        for j in range(3):
            extra = velocity[i] * velocity[j] / speed if speed > 0.0 else 0.0
            jacobian[i, j] = -c * ((speed if i == j else 0.0) + extra)
