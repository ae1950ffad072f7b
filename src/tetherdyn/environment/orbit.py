"""The reference orbit of the system's centre of mass, its orbital frame and gravity gradient.

Two orbit models, both giving the same :class:`ReferenceOrbit` on a time grid:

* **Kepler** (:func:`kepler_orbit`): central gravity mu/r^2, solved analytically.  The mean
  anomaly M = M0 + n t, n = sqrt(mu/a^3), gives the eccentric anomaly from Kepler's equation
  E - e sin E = M (Newton iteration, vectorized), then r = a (1 - e cos E), the true anomaly
  nu, the frame rate nu' = sqrt(mu p)/r^2 (p = a (1 - e^2)) and
  nu'' = -2 r' nu'/r with r' = sqrt(mu/p) e sin nu.  For e = 0, nu' = sqrt(mu/a^3) exactly.
* **J2** (:func:`j2_orbit`): central gravity plus the second zonal harmonic, integrated
  numerically (scipy ``solve_ivp``, DOP853, rtol 1e-12) over the run, sampled on a uniform
  time grid (for tabulation), with the osculating elements along it.  The analytic
  first-order secular rates (:func:`j2_secular_rates`; Vallado, *Fundamentals of
  Astrodynamics and Applications*, 4th ed., Eqs. 9-41, 9-42 and the mean-motion correction)::

      RAAN'  = -3/2 n J2 (R_E/p)^2 cos i
      omega' =  3/4 n J2 (R_E/p)^2 (5 cos^2 i - 1)
      M'     =  n [1 + 3/4 J2 (R_E/p)^2 sqrt(1 - e^2) (3 cos^2 i - 1)]

  are checked against the numerical propagation in the tests (within 1 %).

Neglected (by both models): the zonal harmonics beyond J2 (J3 = -2.5e-6 and the rest, about
1e-3 of the J2 perturbation), the tesseral/sectoral harmonics, third bodies (Moon and Sun,
about 1e-7 g at LEO), solar radiation pressure, relativity, and atmospheric drag on the
orbit of the centre of mass (the drag forces on the tether nodes are separate, in
:mod:`tetherdyn.environment.atmosphere`); the reference orbit is not perturbed by the
tether either.

Frames and conventions
----------------------
Positions and velocities are ECI (:mod:`tetherdyn.environment.earth`), SI.  The **orbital
frame** used for the tether has

* X radial outward, e_X = r/|r|;
* Z along the orbit normal, e_Z = h/|h|, h = r x v;
* Y = Z x X, in the orbit plane towards the motion (along-track).

``rotation`` is the matrix C with rows e_X, e_Y, e_Z: ``x_orbital = C x_eci``.  The frame's
angular velocity, in orbital-frame components, follows from de_i/dt = omega x e_i::

    omega = (r a_Z / h, 0, h / r^2)

where a_Z is the acceleration normal to the orbit plane (zero for Kepler, the J2 term's
normal component otherwise: the orbit plane precesses, so the frame also turns about X).
Its angular acceleration (``angular_acceleration``, d omega/dt, the same in both frames)::

    alpha_X = (r'/h) a_Z - (r^2 a_Y / h^2) a_Z + (r/h) (j_Z - omega_X a_Y)
    alpha_Z = a_Y / r - 2 h r' / r^3

with j = da/dt = G v the jerk (G the gravity-gradient tensor).  For Kepler this is
omega = (0, 0, nu'), alpha = (0, 0, nu'').

The **gravity-gradient tensor** G = d a / d r (the Hessian of the potential) at the reference
position, in orbital components: central part mu/r^3 (3 e_X e_X^T - I) = mu/r^3 diag(2, -1, -1),
and the J2 part (closed form in ECI, :func:`j2_gravity_gradient`, rotated into the orbital
frame).  A node at offset rho from the reference point feels the differential gravity
G rho to first order; :func:`gravity_acceleration` gives the exact field for larger offsets.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tetherdyn.environment.constants import EARTH_J2, EARTH_MU, EARTH_RADIUS
from tetherdyn.environment.earth import as_epoch

FloatArray = NDArray[np.float64]

DEFAULT_EPOCH = "2025-03-20T12:00:00"
"""Epoch used when none is given (UTC)."""


@dataclass(frozen=True)
class OrbitalElements:
    """Classical orbital elements of the reference orbit at t = 0 (the epoch), SI.

    Parameters
    ----------
    semi_major_axis
        a [m]; the perigee radius a (1 - e) must be above the Earth's equatorial radius.
    eccentricity
        e [-], 0 <= e < 1.
    inclination
        i [rad], 0..pi.
    raan
        Right ascension of the ascending node Omega [rad].
    argument_of_perigee
        omega [rad] (for e = 0 it is the reference of the true anomaly, which then is the
        argument of latitude minus omega).
    true_anomaly
        nu at t = 0 [rad].
    epoch
        UTC date-time of t = 0 (anything :func:`tetherdyn.environment.earth.as_epoch` takes).
    mu
        Gravitational parameter [m^3/s^2] (WGS84 by default).
    """

    semi_major_axis: float
    eccentricity: float = 0.0
    inclination: float = 0.0
    raan: float = 0.0
    argument_of_perigee: float = 0.0
    true_anomaly: float = 0.0
    epoch: object = DEFAULT_EPOCH
    mu: float = EARTH_MU

    def __post_init__(self) -> None:
        a, e = float(self.semi_major_axis), float(self.eccentricity)
        if not np.isfinite(a) or a <= 0.0:
            raise ValueError(f"semi_major_axis {a!r} m must be positive")
        if not (0.0 <= e < 1.0):
            raise ValueError(f"eccentricity {e!r} must be in [0, 1) (closed orbits)")
        if a * (1.0 - e) <= EARTH_RADIUS:
            raise ValueError(
                f"perigee radius a (1 - e) = {a * (1.0 - e):.0f} m is below the Earth's "
                f"equatorial radius {EARTH_RADIUS:.0f} m"
            )
        if not (0.0 <= self.inclination <= np.pi):
            raise ValueError(f"inclination {self.inclination!r} rad must be in [0, pi]")
        for name in ("raan", "argument_of_perigee", "true_anomaly", "mu"):
            if not np.isfinite(getattr(self, name)):
                raise ValueError(f"{name} {getattr(self, name)!r} must be finite")
        if self.mu <= 0.0:
            raise ValueError(f"mu {self.mu!r} m^3/s^2 must be positive")
        object.__setattr__(self, "epoch", as_epoch(self.epoch))

    @property
    def semi_latus_rectum(self) -> float:
        """p = a (1 - e^2) [m]."""
        return self.semi_major_axis * (1.0 - self.eccentricity**2)

    @property
    def mean_motion(self) -> float:
        """Keplerian mean motion n = sqrt(mu / a^3) [rad/s]."""
        return float(np.sqrt(self.mu / self.semi_major_axis**3))

    @property
    def period(self) -> float:
        """Keplerian period 2 pi / n [s]."""
        return 2.0 * np.pi / self.mean_motion

    @property
    def initial_mean_anomaly(self) -> float:
        """Mean anomaly M0 at t = 0 [rad] from the true anomaly."""
        return float(true_to_mean_anomaly(self.true_anomaly, self.eccentricity))


def circular_orbit(
    radius: float,
    inclination: float = 0.0,
    raan: float = 0.0,
    argument_of_latitude: float = 0.0,
    epoch: object = DEFAULT_EPOCH,
) -> OrbitalElements:
    """Elements of a circular orbit of ``radius`` [m] (angles in rad)."""
    return OrbitalElements(radius, 0.0, inclination, raan, 0.0, argument_of_latitude, epoch)


# ---------------------------------------------------------------------------------------------
# anomalies


def solve_kepler(mean_anomaly: ArrayLike, eccentricity: float) -> FloatArray:
    """Eccentric anomaly E [rad] with E - e sin E = M, for any real M [rad] (vectorized).

    Newton iteration on M reduced to -pi..pi (start E = M + e sin M, or pi sign(M) for
    e > 0.8), converged to |dE| < 1e-15; the whole turns of M are added back, so E is
    continuous in M.
    """
    m = np.asarray(mean_anomaly, dtype=float)
    e = float(eccentricity)
    turns = np.round(m / (2.0 * np.pi))
    m_red = m - 2.0 * np.pi * turns
    ecc = m_red + e * np.sin(m_red) if e <= 0.8 else np.pi * np.sign(m_red) + 0.0 * m_red
    for _ in range(60):
        step = (ecc - e * np.sin(ecc) - m_red) / (1.0 - e * np.cos(ecc))
        ecc = ecc - step
        if np.all(np.abs(step) < 1e-15):
            break
    return np.asarray(ecc + 2.0 * np.pi * turns, dtype=float)


def eccentric_to_true_anomaly(eccentric_anomaly: ArrayLike, eccentricity: float) -> FloatArray:
    """True anomaly nu [rad] of the eccentric anomaly E [rad], continuous (whole turns kept)."""
    ecc = np.asarray(eccentric_anomaly, dtype=float)
    e = float(eccentricity)
    turns = np.round(ecc / (2.0 * np.pi))
    half = 0.5 * (ecc - 2.0 * np.pi * turns)
    nu = 2.0 * np.arctan2(np.sqrt(1.0 + e) * np.sin(half), np.sqrt(1.0 - e) * np.cos(half))
    return np.asarray(nu + 2.0 * np.pi * turns, dtype=float)


def true_to_mean_anomaly(true_anomaly: ArrayLike, eccentricity: float) -> FloatArray:
    """Mean anomaly M [rad] of the true anomaly nu [rad] (whole turns kept)."""
    nu = np.asarray(true_anomaly, dtype=float)
    e = float(eccentricity)
    turns = np.round(nu / (2.0 * np.pi))
    half = 0.5 * (nu - 2.0 * np.pi * turns)
    ecc = 2.0 * np.arctan2(np.sqrt(1.0 - e) * np.sin(half), np.sqrt(1.0 + e) * np.cos(half))
    return np.asarray(ecc - e * np.sin(ecc) + 2.0 * np.pi * turns, dtype=float)


def perifocal_to_eci(raan: float, inclination: float, argument_of_perigee: float) -> FloatArray:
    """The 3x3 matrix R3(-Omega) R1(-i) R3(-omega) taking perifocal components to ECI."""
    co, so = np.cos(raan), np.sin(raan)
    ci, si = np.cos(inclination), np.sin(inclination)
    cw, sw = np.cos(argument_of_perigee), np.sin(argument_of_perigee)
    return np.array(
        [
            [co * cw - so * sw * ci, -co * sw - so * cw * ci, so * si],
            [so * cw + co * sw * ci, -so * sw + co * cw * ci, -co * si],
            [sw * si, cw * si, ci],
        ]
    )


def elements_to_state(elements: OrbitalElements) -> tuple[FloatArray, FloatArray]:
    """ECI position [m] and velocity [m/s] (each shape (3,)) at t = 0."""
    e, p, nu = elements.eccentricity, elements.semi_latus_rectum, elements.true_anomaly
    r = p / (1.0 + e * np.cos(nu))
    q = perifocal_to_eci(elements.raan, elements.inclination, elements.argument_of_perigee)
    speed = np.sqrt(elements.mu / p)
    pos = q @ np.array([r * np.cos(nu), r * np.sin(nu), 0.0])
    vel = q @ np.array([-speed * np.sin(nu), speed * (e + np.cos(nu)), 0.0])
    return pos, vel


# ---------------------------------------------------------------------------------------------
# gravity


def central_acceleration(position: ArrayLike, mu: float = EARTH_MU) -> FloatArray:
    """Central gravity -mu r / |r|^3 [m/s^2] at ECI positions [m, ..., 3]."""
    r_vec = np.asarray(position, dtype=float)
    r = np.linalg.norm(r_vec, axis=-1, keepdims=True)
    return np.asarray(-mu * r_vec / r**3, dtype=float)


def j2_acceleration(
    position: ArrayLike, mu: float = EARTH_MU, j2: float = EARTH_J2, radius: float = EARTH_RADIUS
) -> FloatArray:
    """The J2 part of gravity [m/s^2] at ECI positions [m, ..., 3].

    Gradient of U_J2 = -(mu/r) J2 (R_E/r)^2 P2(z/r)::

        a = -3/2 J2 mu R_E^2 / r^5 (x (1 - 5 z^2/r^2), y (1 - 5 z^2/r^2), z (3 - 5 z^2/r^2))
    """
    r_vec = np.asarray(position, dtype=float)
    r2 = np.sum(r_vec * r_vec, axis=-1, keepdims=True)
    z = r_vec[..., 2:3]
    k = -1.5 * j2 * mu * radius**2 / r2**2.5
    f = 1.0 - 5.0 * z * z / r2
    out = k * r_vec * f
    out[..., 2:3] += k * 2.0 * z
    return np.asarray(out, dtype=float)


def gravity_acceleration(position: ArrayLike, j2: bool = True, mu: float = EARTH_MU) -> FloatArray:
    """Gravity [m/s^2] at ECI positions [m, ..., 3]: central, plus J2 if ``j2``."""
    acc = central_acceleration(position, mu)
    if j2:
        acc = acc + j2_acceleration(position, mu)
    return acc


def central_gravity_gradient(position: ArrayLike, mu: float = EARTH_MU) -> FloatArray:
    """Central gravity-gradient tensor mu/r^3 (3 r_hat r_hat^T - I) [1/s^2, ..., 3, 3] in ECI."""
    r_vec = np.asarray(position, dtype=float)
    r = np.linalg.norm(r_vec, axis=-1)[..., None, None]
    u = r_vec[..., :, None] / r
    return np.asarray(mu / r**3 * (3.0 * u * np.swapaxes(u, -1, -2) - np.eye(3)), dtype=float)


def j2_gravity_gradient(
    position: ArrayLike, mu: float = EARTH_MU, j2: float = EARTH_J2, radius: float = EARTH_RADIUS
) -> FloatArray:
    """The Hessian d a_J2 / d r [1/s^2, ..., 3, 3] of the J2 potential, ECI, closed form.

    With a_i = k [r_i r^-5 - 5 z^2 r_i r^-7 + 2 z delta_iz r^-5], k = -3/2 J2 mu R_E^2::

        d a_i / d r_j = k [ delta_ij r^-5 - 5 r_i r_j r^-7
                            - 10 z (r_i delta_jz + r_j delta_iz) r^-7 - 5 z^2 delta_ij r^-7
                            + 35 z^2 r_i r_j r^-9 + 2 delta_iz delta_jz r^-5 ]

    (symmetric).  Verified against finite differences of :func:`j2_acceleration`.
    """
    r_vec = np.asarray(position, dtype=float)
    r2 = np.sum(r_vec * r_vec, axis=-1)[..., None, None]
    z = r_vec[..., 2][..., None, None]
    k = -1.5 * j2 * mu * radius**2
    ri = r_vec[..., :, None]
    rj = r_vec[..., None, :]
    ez = np.zeros(3)
    ez[2] = 1.0
    ezi = ez[:, None]
    ezj = ez[None, :]
    eye = np.eye(3)
    r5 = r2**2.5
    r7 = r5 * r2
    r9 = r7 * r2
    hess = k * (
        eye / r5
        - 5.0 * ri * rj / r7
        - 10.0 * z * (ri * ezj + rj * ezi) / r7
        - 5.0 * z * z * eye / r7
        + 35.0 * z * z * ri * rj / r9
        + 2.0 * ezi * ezj / r5
    )
    return np.asarray(hess, dtype=float)


def gravity_gradient(position: ArrayLike, j2: bool = True, mu: float = EARTH_MU) -> FloatArray:
    """Gravity-gradient tensor d a / d r [1/s^2, ..., 3, 3] in ECI: central (+ J2 if ``j2``)."""
    grad = central_gravity_gradient(position, mu)
    if j2:
        grad = grad + j2_gravity_gradient(position, mu)
    return grad


# ---------------------------------------------------------------------------------------------
# orbital frame


def orbital_frame(
    position: ArrayLike, velocity: ArrayLike, acceleration: ArrayLike, jerk: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Rotation ECI -> orbital frame, its angular velocity and acceleration, from the state.

    Parameters
    ----------
    position, velocity, acceleration, jerk
        ECI r [m], v [m/s], a [m/s^2] and da/dt [m/s^3] of the reference point, shape (..., 3).

    Returns
    -------
    rotation
        C [..., 3, 3], rows e_X, e_Y, e_Z (module docstring): x_orbital = C x_eci.
    angular_velocity
        omega [rad/s, ..., 3] in orbital components, (r a_Z / h, 0, h / r^2).
    angular_acceleration
        d omega / dt [rad/s^2, ..., 3] in orbital components (module docstring).
    """
    r_vec = np.asarray(position, dtype=float)
    v_vec = np.asarray(velocity, dtype=float)
    a_vec = np.asarray(acceleration, dtype=float)
    j_vec = np.asarray(jerk, dtype=float)
    r = np.linalg.norm(r_vec, axis=-1)
    h_vec = np.cross(r_vec, v_vec)
    h = np.linalg.norm(h_vec, axis=-1)
    e_x = r_vec / r[..., None]
    e_z = h_vec / h[..., None]
    e_y = np.cross(e_z, e_x)
    rotation = np.stack([e_x, e_y, e_z], axis=-2)
    r_dot = np.sum(v_vec * e_x, axis=-1)
    a_y = np.sum(a_vec * e_y, axis=-1)
    a_z = np.sum(a_vec * e_z, axis=-1)
    j_z = np.sum(j_vec * e_z, axis=-1)
    omega_x = r * a_z / h
    omega_z = h / r**2
    alpha_x = (r_dot / h) * a_z - (r * r * a_y / h**2) * a_z + (r / h) * (j_z - omega_x * a_y)
    alpha_z = a_y / r - 2.0 * h * r_dot / r**3
    zeros = np.zeros_like(r)
    omega = np.stack([omega_x, zeros, omega_z], axis=-1)
    alpha = np.stack([alpha_x, zeros, alpha_z], axis=-1)
    return rotation, omega, alpha


def to_orbital(rotation: ArrayLike, vector_eci: ArrayLike) -> FloatArray:
    """Orbital-frame components C x of ECI vectors x [..., 3] (C [..., 3, 3])."""
    return np.einsum("...ij,...j->...i", np.asarray(rotation), np.asarray(vector_eci))


def tensor_to_orbital(rotation: ArrayLike, tensor_eci: ArrayLike) -> FloatArray:
    """Orbital-frame components C T C^T of ECI tensors T [..., 3, 3]."""
    c = np.asarray(rotation)
    return np.einsum("...ij,...jk,...lk->...il", c, np.asarray(tensor_eci), c)


# ---------------------------------------------------------------------------------------------
# osculating elements


@dataclass(frozen=True)
class OsculatingElements:
    """Osculating classical elements along an orbit (arrays, SI, angles in rad).

    ``raan``, ``argument_of_perigee`` and ``true_anomaly`` are unwrapped along the time axis
    (continuous, whole turns kept) so that their drifts can be fitted.  Undefined angles
    (RAAN for i = 0, perigee for e = 0) are set as the classical conventions do: RAAN = 0
    with the perigee measured from x, perigee = 0 with the anomaly measured from the node.
    """

    semi_major_axis: FloatArray
    eccentricity: FloatArray
    inclination: FloatArray
    raan: FloatArray
    argument_of_perigee: FloatArray
    true_anomaly: FloatArray
    eccentricity_vector: FloatArray = field(repr=False)
    """Eccentricity vector [..., 3] in ECI (towards perigee, length e)."""

    @property
    def argument_of_latitude(self) -> FloatArray:
        """u = omega + nu [rad] (unwrapped)."""
        return self.argument_of_perigee + self.true_anomaly


def osculating_elements(
    position: ArrayLike, velocity: ArrayLike, mu: float = EARTH_MU
) -> OsculatingElements:
    """Osculating elements of ECI states r [m], v [m/s] (shape (..., 3); time on axis 0)."""
    r_vec = np.atleast_2d(np.asarray(position, dtype=float))
    v_vec = np.atleast_2d(np.asarray(velocity, dtype=float))
    r = np.linalg.norm(r_vec, axis=-1)
    v2 = np.sum(v_vec * v_vec, axis=-1)
    h_vec = np.cross(r_vec, v_vec)
    h = np.linalg.norm(h_vec, axis=-1)
    node = np.cross(np.array([0.0, 0.0, 1.0]), h_vec)
    n_norm = np.linalg.norm(node, axis=-1)
    e_vec = np.cross(v_vec, h_vec) / mu - r_vec / r[..., None]
    e = np.linalg.norm(e_vec, axis=-1)
    energy = 0.5 * v2 - mu / r
    a = -mu / (2.0 * energy)
    inc = np.arccos(np.clip(h_vec[..., 2] / h, -1.0, 1.0))
    equatorial = n_norm < 1e-12 * h
    node_dir = np.where(equatorial[..., None], np.array([1.0, 0.0, 0.0]), node)
    node_dir = node_dir / np.linalg.norm(node_dir, axis=-1, keepdims=True)
    raan = np.where(equatorial, 0.0, np.arctan2(node_dir[..., 1], node_dir[..., 0]))
    # in-plane basis: p along the node, q = h_hat x p
    h_hat = h_vec / h[..., None]
    q_dir = np.cross(h_hat, node_dir)
    circular = e < 1e-12
    argp = np.where(
        circular,
        0.0,
        np.arctan2(np.sum(e_vec * q_dir, axis=-1), np.sum(e_vec * node_dir, axis=-1)),
    )
    u = np.arctan2(np.sum(r_vec * q_dir, axis=-1), np.sum(r_vec * node_dir, axis=-1))
    nu = u - argp
    unwrap = (lambda x: np.unwrap(x, axis=0)) if r_vec.shape[0] > 1 else (lambda x: x)
    raan_u, argp_u, nu_u = unwrap(raan), unwrap(argp), unwrap(np.mod(nu + np.pi, 2 * np.pi) - np.pi)
    return OsculatingElements(a, e, inc, raan_u, argp_u, nu_u, e_vec)


# ---------------------------------------------------------------------------------------------
# the reference orbit on a time grid


@dataclass(frozen=True)
class ReferenceOrbit:
    """The reference orbit on a time grid, with its orbital frame (all arrays SI).

    ``time`` [s] after ``epoch``, shape (N,); ECI ``position`` [m], ``velocity`` [m/s],
    ``acceleration`` [m/s^2] (N, 3); ``radius`` [m] and ``radius_rate`` [m/s] (N,);
    ``rotation`` C (N, 3, 3), ECI -> orbital; ``angular_velocity`` [rad/s] and
    ``angular_acceleration`` [rad/s^2] (N, 3) of the orbital frame in its own components
    (for Kepler (0, 0, nu') and (0, 0, nu'')); ``true_anomaly`` [rad] (N,), exact for Kepler,
    osculating for J2 (unwrapped); ``gravity_gradient`` [1/s^2] (N, 3, 3) at the reference
    position in orbital components (central, plus J2 for the J2 orbit).
    """

    model: str
    elements: OrbitalElements
    time: FloatArray
    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    radius: FloatArray
    radius_rate: FloatArray
    true_anomaly: FloatArray
    rotation: FloatArray
    angular_velocity: FloatArray
    angular_acceleration: FloatArray
    gravity_gradient: FloatArray = field(repr=False)

    @property
    def epoch(self) -> np.datetime64:
        """UTC date-time of t = 0."""
        return self.elements.epoch  # type: ignore[return-value]

    @property
    def frame_rate(self) -> FloatArray:
        """The in-plane frame rate omega_Z = h / r^2 [rad/s] (nu' for Kepler)."""
        return self.angular_velocity[:, 2]

    def osculating(self) -> OsculatingElements:
        """Osculating elements along the grid."""
        return osculating_elements(self.position, self.velocity, self.elements.mu)

    def kernel_table(self) -> tuple[float, float, FloatArray]:
        """(t0, dt, values): the frame quantities per sample for the compiled lookup.

        ``values`` (N, :data:`ORBIT_TABLE_SIZE`) holds, in the columns named by the
        ``ORBIT_*`` indices: radius [m], radius rate [m/s], the frame's angular velocity (3)
        [rad/s] and angular acceleration (3) [rad/s^2], the gravity-gradient tensor's
        xx, yy, zz, xy, xz, yz [1/s^2], and the Earth's rotation vector in orbital components
        (3) [rad/s] (for the co-rotating wind), all in the orbital frame.  Read with
        :func:`tetherdyn.environment.tables.lookup_1d` (linear in time: with a 10 s step the
        frame rates of an e = 0.02 orbit err by 3e-7 of themselves, the radius by 1.3e-7).
        """
        from tetherdyn.environment.constants import EARTH_ROTATION_RATE
        from tetherdyn.environment.tables import check_uniform

        t0, dt = check_uniform(self.time, "orbit time")
        g = self.gravity_gradient
        values = np.empty((self.time.size, ORBIT_TABLE_SIZE))
        values[:, ORBIT_RADIUS] = self.radius
        values[:, ORBIT_RADIUS_RATE] = self.radius_rate
        values[:, ORBIT_OMEGA : ORBIT_OMEGA + 3] = self.angular_velocity
        values[:, ORBIT_ALPHA : ORBIT_ALPHA + 3] = self.angular_acceleration
        for col, (i, j) in enumerate(((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))):
            values[:, ORBIT_GRADIENT + col] = g[:, i, j]
        values[:, ORBIT_EARTH_RATE : ORBIT_EARTH_RATE + 3] = (
            EARTH_ROTATION_RATE * self.rotation[:, :, 2]
        )
        return t0, dt, values


# columns of ReferenceOrbit.kernel_table
ORBIT_RADIUS = 0
ORBIT_RADIUS_RATE = 1
ORBIT_OMEGA = 2  # 3 columns
ORBIT_ALPHA = 5  # 3 columns
ORBIT_GRADIENT = 8  # 6 columns: xx, yy, zz, xy, xz, yz
ORBIT_EARTH_RATE = 14  # 3 columns
ORBIT_TABLE_SIZE = 17


def time_grid(duration: float, step: float) -> FloatArray:
    """Uniform grid 0, step, ... covering [0, duration] [s] (last point >= duration)."""
    if not (np.isfinite(duration) and duration >= 0.0):
        raise ValueError(f"duration {duration!r} s must be >= 0")
    if not (np.isfinite(step) and step > 0.0):
        raise ValueError(f"time step {step!r} s must be positive")
    count = int(np.ceil(duration / step - 1e-9)) + 1
    return np.asarray(np.arange(count) * float(step), dtype=float)


def kepler_orbit(elements: OrbitalElements, time: ArrayLike) -> ReferenceOrbit:
    """The Kepler (central gravity) reference orbit at ``time`` [s] after the epoch, analytic."""
    t = np.atleast_1d(np.asarray(time, dtype=float))
    mu, e, p = elements.mu, elements.eccentricity, elements.semi_latus_rectum
    mean = elements.initial_mean_anomaly + elements.mean_motion * t
    ecc = solve_kepler(mean, e)
    nu = eccentric_to_true_anomaly(ecc, e)
    r = elements.semi_major_axis * (1.0 - e * np.cos(ecc))
    nu_dot = np.sqrt(mu * p) / r**2
    r_dot = np.sqrt(mu / p) * e * np.sin(nu)
    nu_ddot = -2.0 * r_dot * nu_dot / r
    q = perifocal_to_eci(elements.raan, elements.inclination, elements.argument_of_perigee)
    cos_nu, sin_nu = np.cos(nu), np.sin(nu)
    speed = np.sqrt(mu / p)
    pos = np.stack([r * cos_nu, r * sin_nu, 0.0 * r], axis=-1) @ q.T
    vel = np.stack([-speed * sin_nu, speed * (e + cos_nu), 0.0 * r], axis=-1) @ q.T
    acc = central_acceleration(pos, mu)
    # frame: rows e_X = (cos nu, sin nu, 0), e_Y = (-sin nu, cos nu, 0), e_Z = (0, 0, 1) (perifocal)
    frame_pf = np.zeros((t.size, 3, 3))
    frame_pf[:, 0, 0], frame_pf[:, 0, 1] = cos_nu, sin_nu
    frame_pf[:, 1, 0], frame_pf[:, 1, 1] = -sin_nu, cos_nu
    frame_pf[:, 2, 2] = 1.0
    rotation = frame_pf @ q.T
    zeros = np.zeros_like(t)
    omega = np.stack([zeros, zeros, nu_dot], axis=-1)
    alpha = np.stack([zeros, zeros, nu_ddot], axis=-1)
    grad = np.zeros((t.size, 3, 3))
    g0 = mu / r**3
    grad[:, 0, 0], grad[:, 1, 1], grad[:, 2, 2] = 2.0 * g0, -g0, -g0
    return ReferenceOrbit(
        "kepler", elements, t, pos, vel, acc, r, r_dot, nu, rotation, omega, alpha, grad
    )


def _j2_rhs(mu: float):  # type: ignore[no-untyped-def]
    def rhs(_t: float, y: FloatArray) -> FloatArray:
        r = y[:3]
        acc = central_acceleration(r, mu) + j2_acceleration(r, mu)
        return np.concatenate([y[3:], acc])

    return rhs


def propagate_state(
    position: ArrayLike,
    velocity: ArrayLike,
    time: ArrayLike,
    j2: bool = True,
    mu: float = EARTH_MU,
    rtol: float = 1e-12,
) -> tuple[FloatArray, FloatArray]:
    """Numerically propagate an ECI state from t = 0 to the sorted ``time`` [s] (DOP853).

    Central gravity, plus J2 if ``j2``.  ``rtol`` relative tolerance; absolute tolerances
    1e-5 m and 1e-8 m/s.  Returns positions [m] and velocities [m/s], each (N, 3).
    """
    from scipy.integrate import solve_ivp

    t = np.atleast_1d(np.asarray(time, dtype=float))
    if np.any(np.diff(t) < 0.0) or t[0] < 0.0:
        raise ValueError("times must be sorted and >= 0")
    y0 = np.concatenate([np.asarray(position, dtype=float), np.asarray(velocity, dtype=float)])
    if j2:
        rhs = _j2_rhs(mu)
    else:

        def rhs(_t: float, y: FloatArray) -> FloatArray:
            return np.concatenate([y[3:], central_acceleration(y[:3], mu)])

    atol = np.array([1e-5, 1e-5, 1e-5, 1e-8, 1e-8, 1e-8])
    if t[-1] == 0.0:
        return np.repeat(y0[None, :3], t.size, 0), np.repeat(y0[None, 3:], t.size, 0)
    sol = solve_ivp(rhs, (0.0, float(t[-1])), y0, method="DOP853", t_eval=t, rtol=rtol, atol=atol)
    if not sol.success:  # pragma: no cover - scipy failure
        raise RuntimeError(f"orbit propagation failed: {sol.message}")
    return sol.y[:3].T.copy(), sol.y[3:].T.copy()


def j2_orbit(
    elements: OrbitalElements, duration: float, step: float = 10.0, rtol: float = 1e-12
) -> ReferenceOrbit:
    """The J2-perturbed reference orbit on the grid 0, step, ... covering ``duration`` [s].

    The elements are the osculating elements at t = 0.  Numerical propagation
    (:func:`propagate_state`, DOP853, ``rtol``), the frame from the state
    (:func:`orbital_frame`, with the jerk from the gravity gradient), the gravity gradient
    central + J2 in orbital components.
    """
    t = time_grid(duration, step)
    pos0, vel0 = elements_to_state(elements)
    pos, vel = propagate_state(pos0, vel0, t, j2=True, mu=elements.mu, rtol=rtol)
    acc = gravity_acceleration(pos, True, elements.mu)
    grad_eci = gravity_gradient(pos, True, elements.mu)
    jerk = np.einsum("nij,nj->ni", grad_eci, vel)
    rotation, omega, alpha = orbital_frame(pos, vel, acc, jerk)
    r = np.linalg.norm(pos, axis=-1)
    r_dot = np.sum(pos * vel, axis=-1) / r
    osc = osculating_elements(pos, vel, elements.mu)
    nu = osc.true_anomaly + (elements.true_anomaly - osc.true_anomaly[0])
    grad = tensor_to_orbital(rotation, grad_eci)
    return ReferenceOrbit(
        "j2", elements, t, pos, vel, acc, r, r_dot, nu, rotation, omega, alpha, grad
    )


def j2_secular_rates(
    elements: OrbitalElements, j2: float = EARTH_J2, radius: float = EARTH_RADIUS
) -> tuple[float, float, float]:
    """First-order J2 secular rates (RAAN', perigee', mean anomaly') [rad/s].

    ``RAAN' = -3/2 n J2 (R_E/p)^2 cos i``, ``omega' = 3/4 n J2 (R_E/p)^2 (5 cos^2 i - 1)``,
    ``M' = n [1 + 3/4 J2 (R_E/p)^2 sqrt(1 - e^2) (3 cos^2 i - 1)]`` with n = sqrt(mu/a^3)
    (Vallado, 4th ed., Sec. 9.6; mean elements to first order in J2).
    """
    n = elements.mean_motion
    e = elements.eccentricity
    k = j2 * (radius / elements.semi_latus_rectum) ** 2
    ci = np.cos(elements.inclination)
    raan_rate = -1.5 * n * k * ci
    perigee_rate = 0.75 * n * k * (5.0 * ci * ci - 1.0)
    mean_rate = n * (1.0 + 0.75 * k * np.sqrt(1.0 - e * e) * (3.0 * ci * ci - 1.0))
    return float(raan_rate), float(perigee_rate), float(mean_rate)
