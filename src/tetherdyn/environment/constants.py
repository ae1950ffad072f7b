"""Earth constants, SI units, with their sources.

``EARTH_MU`` and ``EARTH_RADIUS`` are the WGS84 defining values (NIMA TR8350.2, 3rd ed.,
2000: GM = 3.986004418e14 m^3/s^2 including the atmosphere, a = 6378137 m).
``EARTH_J2`` is the EGM2008 value, J2 = -sqrt(5) C20 with the normalized
C20 = -4.84165143790815e-4 (Pavlis et al. 2012), 1.08262668e-3 (rounded).
``EARTH_ROTATION_RATE`` is the WGS84 angular velocity 7.292115e-5 rad/s (used for the
co-rotating atmosphere); the Earth rotation *angle* comes from the GMST formula in
:mod:`tetherdyn.environment.earth` (its rate,
7.2921158553e-5 rad/s, includes the precession of the equinox and is 1.2e-7 higher).
``WGS84_FLATTENING`` = 1/298.257223563 (WGS84).
"""

from __future__ import annotations

EARTH_MU = 3.986004418e14
"""Earth's gravitational parameter GM [m^3/s^2] (WGS84, EGM2008)."""

EARTH_RADIUS = 6378137.0
"""Equatorial radius R_E [m] (WGS84 semi-major axis; EGM2008 reference radius)."""

EARTH_J2 = 1.08262668e-3
"""Second zonal harmonic J2 [-] (EGM2008: -sqrt(5) C20)."""

EARTH_ROTATION_RATE = 7.292115e-5
"""Earth's rotation rate omega_E [rad/s] (WGS84)."""

WGS84_FLATTENING = 1.0 / 298.257223563
"""Flattening f of the WGS84 ellipsoid [-]."""

WGS84_E2 = WGS84_FLATTENING * (2.0 - WGS84_FLATTENING)
"""First eccentricity squared e^2 = f (2 - f) of the WGS84 ellipsoid [-]."""

SECONDS_PER_DAY = 86400.0
"""Seconds in a (UT) day [s]."""
