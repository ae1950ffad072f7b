"""Closed-loop characteristic roots of the linearized stationkeeping system, per law.

The model is the rigid straight tether (line density rho_T, deployed length l, hinged at
the reel-out point O at X_O = d cos(alpha) on the local vertical) with the subsatellite
m_S at its tip (docs/model_3d.md, Sec. 3D.8.1), reeled by the drum of Eq. (2a), linearized
about a constant length l_e at rest on the local vertical.  With

    I = m_S l^2 + rho_T l^3 / 3,  S_1 = m_S l + rho_T l^2 / 2,  I_l = dI/dl = 2 S_1,
    m_t = m_S + rho_T l,          kappa = X_O S_1 / I                        (3D.48)

the in-plane libration and the deployed part's radial balance read, to first order in
Theta, Theta', dl = l - l_e and l',

    Theta'' + (I_l Omega / I) l' + 3 Omega^2 (1 + kappa) Theta = 0
    q - q_e(l) = I_l Omega Theta' - m_t l''

with q the tension at O (the reel force the kernels pass every law) and q_e(l) = 3 Omega^2
S_1 (+ the drum offset's constant part) its equilibrium value: the tension's departure is
the Coriolis force of the libration on the radial motion less the deployed mass's inertia
(in the libration equation, I_l Omega l' is the Coriolis torque of the reeling).  The law
closes the loop through the reel, m_r l'' = q - Tr/r_D - g_r (Eq. 2a):

* ``mission_function`` (Eqs. 14-15): the torque makes l'' = -(k/a1) l' - (a2/a1) l^(p-1)
  (l - l_m) [(p/2)(l - l_m) + l] - (a3/a1)(l'^2/2 - q + q_e) in the paper's dimensionless
  units (the reel mass cancels), so about l_m::

      (1 + (a3/a1) m_t) l'' + (k/a1) l' + (a2/a1) l_m^p dl - (a3/a1) I_l Omega Theta' = 0

  (dimensionless: masses in rho_T L, time in L / c);
* ``rupp_tension``: m_v l'' = q - T_c with T_c = q_e(l) + k1 dl + k2 l'::

      (m_t + m_v) l'' + k2 l' + k1 dl - I_l Omega Theta' = 0

  which for the point mass (rho_T = 0; a = k1 / (m_S Omega^2), b = k2 / (m_S Omega), mu =
  m_v / m_S) is the quartic (1 + mu) s^4 + b s^3 + (a + 7 + 3 mu) s^2 + 3 b s + 3 a = 0 of
  docs/control.md (:func:`rupp_point_mass_roots`); the stationkeeping gains (``hold_*``
  after a reference profile);
* ``prescribed_torque``: the torque that holds l_e, constant: (m_r + m_t) l'' = 3 Omega^2
  m_t dl + I_l Omega Theta' (the gravity gradient's stiffness dq_e/dl = 3 Omega^2 m_t is a
  negative one for the reel: a real root in the right half plane);
* kinematic laws: ``reference_profile`` once held at its target, l' = -k dl (a real root
  -k and the libration at +-i omega_Theta, driven by the length but not acting back);
  ``locked``, and ``prescribed_rate`` and ``exponential_rate`` once stopped: dl = 0, the
  libration alone at +-i omega_Theta, omega_Theta^2 = 3 Omega^2 (1 + kappa).

Out of the plane the length law does not enter at first order about a constant length
(3D.53: the term (I'/I) phi' is of second order): phi'' + Omega^2 (4 + 3 kappa) phi = 0,
roots +-i Omega sqrt(4 + 3 kappa) = +-2 i Omega sqrt(1 + 3 kappa / 4) (3D.50), undamped
for every law.  The tether's elasticity adds its longitudinal and transverse modes (Table
2) and is not in this model; the torque limit is taken as not reached.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import ConfigError

if TYPE_CHECKING:
    from .config import Scenario

#: The laws with a linearization here, and what it is about.
LINEARIZED_LAWS = {
    "mission_function": "torque law, Eqs. (14)-(15), about l = l_m",
    "boundary_damper": "the mission-function law with k + k_b and the spring s_b, about l = l_m (|dl| << w)",
    "out_of_plane_damper": "the mission-function law about l = l_m (its damper is of second order in phi); "
    "out of the plane the averaged decay rate A'/A of the swing",
    "rupp_tension": "tension loop through the virtual drum, about l = l_c (stationkeeping gains)",
    "prescribed_torque": "constant torque holding l_e (no feedback)",
    "reference_profile": "kinematic rate loop l' = -k (l - l_1), after the profile",
    "locked": "kinematic, drum held",
    "prescribed_rate": "kinematic, after the stop (drum held)",
    "exponential_rate": "kinematic, after the stop (drum held)",
}


@dataclass(frozen=True)
class Root:
    """One characteristic root s (1/s) of the linearized closed loop, and its mode."""

    mode: str
    s: complex
    omega: float  # orbit rate, rad/s (for s / Omega)

    @property
    def real(self) -> float:
        """Re s (1/s), round-off of an undamped root (|Re s| <= 1e-12 |s|) taken as 0."""
        return 0.0 if abs(self.s.real) <= 1e-12 * abs(self.s) else float(self.s.real)

    @property
    def frequency(self) -> float:
        """Damped frequency |Im s| (rad/s)."""
        return abs(self.s.imag)

    @property
    def natural_frequency(self) -> float:
        """|s| (rad/s)."""
        return abs(self.s)

    @property
    def damping_ratio(self) -> float:
        """-Re s / |s| (1: real root; 0: undamped; < 0: growing)."""
        return -self.real / abs(self.s) + 0.0 if abs(self.s) > 0 else math.nan

    @property
    def time_constant(self) -> float:
        """-1 / Re s (s; inf for an undamped root, negative for a growing one)."""
        return -1.0 / self.real if self.real != 0 else math.inf

    def to_dict(self) -> dict[str, Any]:
        return {
            "mode": self.mode,
            "real_per_s": self.s.real,
            "imag_per_s": self.s.imag,
            "real_over_omega": self.s.real / self.omega,
            "imag_over_omega": self.s.imag / self.omega,
            "frequency_rad_s": self.frequency,
            "damping_ratio": self.damping_ratio,
            "time_constant_s": self.time_constant,
        }


@dataclass(frozen=True)
class Stability:
    """The roots of one law at one length (in-plane and out-of-plane)."""

    law: str
    length: float  # m
    orbit_rate: float  # rad/s
    model: str
    roots: tuple[Root, ...]
    notes: tuple[str, ...] = field(default=())

    @property
    def stable(self) -> bool:
        """Every root in the closed left half plane (undamped roots count as stable)."""
        return all(r.s.real <= 1e-12 * self.orbit_rate for r in self.roots)

    def to_dict(self) -> dict[str, Any]:
        return {
            "law": self.law,
            "length_m": self.length,
            "orbit_rate_rad_s": self.orbit_rate,
            "model": self.model,
            "stable": self.stable,
            "roots": [r.to_dict() for r in self.roots],
            "notes": list(self.notes),
        }


@dataclass(frozen=True)
class Rod:
    """The rigid rod with tip mass at length ``l`` (SI; docs/model_3d.md 3D.48)."""

    l: float
    m: float  # subsatellite mass, kg
    rho: float  # line density, kg/m
    x_o: float  # d cos(alpha), m
    omega: float  # rad/s

    @property
    def inertia(self) -> float:
        return self.m * self.l**2 + self.rho * self.l**3 / 3

    @property
    def first_moment(self) -> float:
        return self.m * self.l + self.rho * self.l**2 / 2

    @property
    def mass(self) -> float:
        """m_t = m_S + rho_T l, kg."""
        return self.m + self.rho * self.l

    @property
    def kappa(self) -> float:
        return self.x_o * self.first_moment / self.inertia

    @property
    def libration_frequency(self) -> float:
        """omega_Theta = Omega sqrt(3 (1 + kappa)), rad/s (3D.50)."""
        return self.omega * math.sqrt(3 * (1 + self.kappa))

    @property
    def out_of_plane_frequency(self) -> float:
        """omega_phi = Omega sqrt(4 + 3 kappa), rad/s (3D.50)."""
        return self.omega * math.sqrt(4 + 3 * self.kappa)

    @property
    def coupling(self) -> float:
        """I_l Omega / I (1/(m s)): the Coriolis term of the libration equation."""
        return 2 * self.first_moment * self.omega / self.inertia

    @property
    def coriolis_force(self) -> float:
        """I_l Omega (kg m/s): q - q_e = I_l Omega Theta' - m_t l''."""
        return 2 * self.first_moment * self.omega


def rupp_point_mass_roots(a: float, b: float, mu: float) -> np.ndarray:
    """Roots s / Omega of (1 + mu) s^4 + b s^3 + (a + 7 + 3 mu) s^2 + 3 b s + 3 a = 0:
    Rupp's law on the point mass at a rigid massless tether (a = k1 / (m Omega^2),
    b = k2 / (m Omega), mu = m_v / m; docs/control.md)."""
    return np.roots([1 + mu, b, a + 7 + 3 * mu, 3 * b, 3 * a])


def _coupled(rod: Rod, mass: float, damping: float, stiffness: float, gain: float) -> np.ndarray:
    """State matrix of (Theta, Theta', dl, l') for ``mass l'' + damping l' + stiffness dl
    - gain Theta' = 0`` and the libration equation (SI)."""
    w2 = rod.libration_frequency**2
    return np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-w2, 0.0, 0.0, -rod.coupling],
            [0.0, 0.0, 0.0, 1.0],
            [0.0, gain / mass, -stiffness / mass, -damping / mass],
        ]
    )


def _label(rod: Rod, vectors: np.ndarray, i: int) -> str:
    """ "in-plane libration" or "length": the larger of |Theta| and |dl| / l in the mode."""
    v = vectors[:, i]
    if v.size == 2:
        return "in-plane libration"
    return "in-plane libration" if abs(v[0]) >= abs(v[2]) / rod.l else "length"


def _rod(scenario: Scenario, length: float) -> Rod:
    s = scenario.system
    return Rod(
        l=length,
        m=s.subsatellite_mass,
        rho=s.linear_density,
        x_o=s.drum_offset * math.cos(s.drum_angle),
        omega=s.orbit_rate,
    )


def linearization_length(scenario: Scenario) -> float:
    """The length (m) a law is linearized about: its goal length, else the initial length."""
    goal = scenario.control.goal_length
    return float(goal if goal is not None else scenario.initial.length)


def closed_loop_matrix(scenario: Scenario, length: float) -> tuple[np.ndarray, str]:
    """The in-plane state matrix (SI; state Theta, Theta' [, dl [, l']]) and the model's
    description, for the scenario's law about ``length`` (m)."""
    c: Any = scenario.control  # the law's own settings model
    law = c.law
    rod = _rod(scenario, length)
    w2 = rod.libration_frequency**2
    own = c.linear_length_equation()  # a law that states its own linear length equation
    if own is not None:
        mass, damping, stiffness, gain, what = own
        return _coupled(rod, mass, damping, stiffness, gain), f"rigid rod + tip mass, {what}"
    if law in ("mission_function", "boundary_damper", "out_of_plane_damper"):
        scaling = scenario.system.scaling
        m0, t0, l0 = scaling.mass, scaling.time, scaling.length
        a1, a2, a3, p, k = (float(getattr(c, n)) for n in ("a1", "a2", "a3", "p", "k"))
        hold = 0.0  # the boundary spring s_b (dimensionless; boundary_damper)
        if law == "boundary_damper":  # the band at its full height at l = l_m
            k += a3 * c.boundary_damping * scaling.unit("velocity") / scaling.unit("force")
            hold = a3 * c.boundary_stiffness * scaling.unit("length") / scaling.unit("force")
        # (1 + (a3/a1) m_t / M0) l'' + (k/a1)/T0 l' + (a2/a1)(l_m/L)^p / T0^2 dl
        #     - (a3/a1) I_l Omega / M0 Theta' = 0       (SI, from the dimensionless law)
        mass = 1 + (a3 / a1) * rod.mass / m0
        damping = (k / a1) / t0
        stiffness = ((a2 / a1) * (length / l0) ** p + hold / a1) / t0**2
        gain = (a3 / a1) * rod.coriolis_force / m0
        A = _coupled(rod, mass, damping, stiffness, gain)
        model = "rigid rod + tip mass, the law's torque linearized about l = l_m"
    elif law == "rupp_tension":
        k1 = c.stiffness if c.hold_stiffness is None else c.hold_stiffness
        k2 = c.damping if c.hold_damping is None else c.hold_damping
        mass = rod.mass + float(c.virtual_mass)
        A = _coupled(rod, mass, float(k2), float(k1), rod.coriolis_force)
        model = "rigid rod + tip mass, m_v l'' = q - T_c about l = l_c"
    elif law == "prescribed_torque":
        s = scenario.system
        reel_mass = s.drum_mass / 2 + s.linear_density * (s.tether_length - length)
        mass = reel_mass + rod.mass
        A = _coupled(rod, mass, 0.0, -3 * rod.omega**2 * rod.mass, rod.coriolis_force)
        model = "rigid rod + tip mass, constant torque holding l_e (no feedback)"
    elif law == "reference_profile":
        g = float(c.gain)
        A = np.array([[0.0, 1.0, 0.0], [-w2, 0.0, rod.coupling * g], [0.0, 0.0, -g]])
        model = "rigid rod + tip mass, kinematic l' = -k (l - l_1)"
    elif law in LINEARIZED_LAWS:
        A = np.array([[0.0, 1.0], [-w2, 0.0]])
        model = "rigid rod + tip mass, length held"
    else:  # pragma: no cover - every registered law is listed
        raise ConfigError("--law", f"law {law!r} has no linearization")
    return A, model


def out_of_plane_decay_rate(scenario: Scenario, length: float, amplitude: float) -> float:
    """A'/A (1/s) of the out-of-plane swing of amplitude ``amplitude`` (rad) under the
    ``out_of_plane_damper`` law about ``length`` (m), averaged over a swing (docs/control.md).

    The law commands the reel rate r = -eps~ l cos(nu t), nu = 2 omega_phi, eps~ = eps A^2 /
    (A^2 + A_0^2), for phi = A cos(omega_phi t); its feed-forward drives the mission-function
    closed loop (:func:`closed_loop_matrix`) with l'' += (i nu + damping / mass) r, whose
    forced response gives the reel rate l' = H_l r and the libration rate Theta' = H_Theta r.
    With E = (phi'^2 + omega_phi^2 phi^2)/2 and the rod's out-of-plane equation phi'' + (2 S_1
    l'/I) phi' + [(Theta' + Omega)^2 + 3 Omega^2 cos^2 Theta] phi = 0 (3D.52, 3D.59), the
    cycle averages are the reeling's <-(2 S_1 l'/I) phi'^2> and the in-plane libration's
    parametric share <-2 Omega Theta' phi phi'>; A'/A = <dE/dt> / (omega_phi^2 A^2).
    """
    c: Any = scenario.control
    rod = _rod(scenario, length)
    A, _ = closed_loop_matrix(scenario, length)
    scaling = scenario.system.scaling
    w = float(c.out_of_plane_frequency)
    nu = 2.0 * w
    a1, a3, k = float(c.a1), float(c.a3), float(c.k)
    mass = 1 + (a3 / a1) * rod.mass / scaling.mass
    damping = (k / a1) / scaling.time
    floor = math.radians(float(c.amplitude_floor_deg))
    eps = float(c.out_of_plane_gain) * amplitude**2 / (amplitude**2 + floor**2)
    r = -eps * length  # r = Re(R e^{i nu t}), R real
    # the law's feed-forward: l'' += u / M_e with u = M_e r' + (k/a1) r (SI)
    m_ff = 1 + (a3 / a1) * (float(c.subsatellite_mass) + rod.rho * length) / scaling.mass
    b = np.zeros(4, dtype=complex)
    b[3] = (m_ff * 1j * nu + damping) * r / mass
    x = np.linalg.solve(1j * nu * np.eye(4) - A, b)
    rate, lib_rate = x[3], x[1]  # complex amplitudes of l' and Theta'
    a2w2 = amplitude**2 * w**2
    # phi'^2 = (A^2 w^2 / 2)(1 - Re e^{i nu t}); phi phi' = -(A^2 w / 2) Re(-i e^{i nu t})
    reeling = -(2 * rod.first_moment / rod.inertia) * (-(a2w2 / 4) * rate.real)
    parametric = rod.omega * amplitude**2 * w / 2 * (1j * lib_rate).real
    return float((reeling + parametric) / a2w2)


def discrete_roots(scenario: Scenario, length: float | None = None) -> np.ndarray:
    """The characteristic roots s (1/s) of the discretized elastic model with the law in the
    loop, linearized numerically about the stationkeeping equilibrium at ``length`` (m;
    default as :func:`stability`).

    The state is every active node's position and velocity and the reel's length and rate
    (the scenario's mesh ``numerics.dx``, its dimensions and scheme); the equilibrium is the
    discrete static one (``initial.u_factor = 1``, no libration, no vibration) at rest, so a
    torque law holds it (the laws feed back q - q_e of the same mesh).  The Jacobian of one
    time step of the scheme, by central differences, has the eigenvalues mu = exp(s dt): every
    mode of the mesh (the libration and the reel, the longitudinal and transverse modes of the
    tether, the subsatellite on the tether's axial spring), its elasticity and its moving mass
    included.  Returned sorted by |s|.  A kinematic law holds the reel, as in the run.
    """
    from .control.laws import build_law
    from .numerics.mesh import INTEGERS, SCALARS, initial_state
    from .numerics.schemes import Workspace
    from .physics.layout import parameter_vector
    from .physics.strain import COMPRESSION_LAWS, STRAIN_MODELS

    sc = scenario
    scaling = sc.system.scaling
    sys = sc.dimensionless_system()
    l_e = linearization_length(sc) if length is None else float(length)
    dx = scaling.to_dimensionless(sc.numerics.dx, "length")
    dt = scaling.to_dimensionless(sc.dt, "time")
    prm = parameter_vector(
        sys, dx, STRAIN_MODELS[sc.numerics.strain], COMPRESSION_LAWS[sc.numerics.compression]
    )
    base = initial_state(
        sys, dx, scaling.to_dimensionless(l_e, "length"), u_factor=1.0, ndim=sc.dimensions
    )
    ctrl = build_law(sc.control, scaling).compiled(**sc.control.motor_vector_entries(scaling))
    m = int(base.integers[INTEGERS.m])
    nd = base.pos.shape[1]
    n_nodes = (m + 1) * nd
    work = Workspace.for_state(base)
    scheme = sc.scheme

    def pack(st: Any) -> np.ndarray:
        return np.concatenate(
            [
                st.pos[: m + 1].ravel(),
                st.vel[: m + 1].ravel(),
                [st.scalars[SCALARS.length], st.scalars[SCALARS.rate]],
            ]
        )

    def step(z: np.ndarray) -> np.ndarray:
        st = base.copy()
        st.pos[: m + 1] = z[:n_nodes].reshape(m + 1, nd)
        st.vel[: m + 1] = z[n_nodes : 2 * n_nodes].reshape(m + 1, nd)
        st.scalars[SCALARS.length], st.scalars[SCALARS.rate] = z[-2], z[-1]
        w = Workspace.for_state(st) if scheme.name != "explicit" else work
        scheme.advance(st, prm, ctrl, dt, 1, w)
        if int(st.integers[INTEGERS.m]) != m:
            raise ConfigError("--length", "a node event within the linearization step")
        return pack(st)

    z0 = pack(base)
    n = z0.size
    # perturbations: positions and lengths against dx, velocities and rates against dx/dt
    scale = np.concatenate([np.full(n_nodes, dx), np.full(n_nodes, dx / dt), [dx, dx / dt]])
    jac = np.empty((n, n))
    for i in range(n):
        h = 1e-7 * scale[i]
        zp, zm = z0.copy(), z0.copy()
        zp[i] += h
        zm[i] -= h
        jac[:, i] = (step(zp) - step(zm)) / (2 * h)
    mu = np.linalg.eigvals(jac).astype(complex)
    s = np.log(mu) / sc.dt
    return s[np.argsort(np.abs(s))]


#: the linearization models of :func:`stability`
MODELS = ("auto", "rigid", "mesh")
#: the laws whose rigid model misses the run by more than 2 % (``model = "auto"`` takes the
#: mesh for them): the boundary spring's length mode, in series with the tether's axial spring
MESH_BY_DEFAULT = ("boundary_damper",)


def stability(scenario: Scenario, length: float | None = None, model: str = "auto") -> Stability:
    """The closed-loop roots of the scenario's law about ``length`` (m; default the law's
    goal length, else the initial length), in-plane and out-of-plane.

    ``model``: ``"rigid"``, the rigid rod with tip mass (:func:`closed_loop_matrix`);
    ``"mesh"``, the roots of the discretized elastic model (:func:`discrete_roots`) nearest
    to each rigid root (the same modes, with the tether's elasticity and moving mass);
    ``"auto"``, the mesh for the laws of :data:`MESH_BY_DEFAULT`, else the rigid rod.
    """
    law = scenario.control.law
    if law not in LINEARIZED_LAWS and scenario.control.linear_length_equation() is None:
        raise ConfigError(
            "--law",
            f"law {law!r} has no linearization (laws: {', '.join(LINEARIZED_LAWS)}, and the "
            "laws whose settings give linear_length_equation)",
        )
    if model not in MODELS:
        raise ConfigError("--model", f"unknown model {model!r}; models: {', '.join(MODELS)}")
    if model == "auto":
        model = "mesh" if law in MESH_BY_DEFAULT else "rigid"
    l_e = linearization_length(scenario) if length is None else float(length)
    if not l_e > 0:
        raise ConfigError("--length", f"must be > 0 (got {l_e:g} m)")
    rod = _rod(scenario, l_e)
    A, description = closed_loop_matrix(scenario, l_e)
    values, vectors = np.linalg.eig(A)
    order = np.lexsort((-values.imag, np.abs(values)))
    roots = [Root(_label(rod, vectors, int(i)), complex(values[i]), rod.omega) for i in order]
    w = rod.out_of_plane_frequency
    roots += [
        Root("out-of-plane libration", complex(0.0, w), rod.omega),
        Root("out-of-plane libration", complex(0.0, -w), rod.omega),
    ]
    if model == "mesh":
        mesh = discrete_roots(scenario, l_e)
        planar = scenario.dimensions == 2
        matched = []
        for r in roots:
            if planar and r.mode == "out-of-plane libration":
                matched.append(r)  # decoupled at linear order (3D.41): the rod's
                continue
            i = int(np.argmin(np.abs(mesh - r.s)))
            matched.append(Root(r.mode, complex(mesh[i]), rod.omega))
        roots = matched
        description = (
            f"discretized elastic tether (dx = {scenario.numerics.dx:g} m, "
            f"{scenario.numerics.scheme}), the law in the loop, one time step linearized "
            "about the static equilibrium; the modes of the rigid rod + tip mass"
        )
    notes = [
        f"kappa = X_O S_1 / I = {rod.kappa:.4g} (3D.48); omega_Theta = {rod.libration_frequency / rod.omega:.6f} Omega "
        f"without the length coupling, omega_phi = {w / rod.omega:.6f} Omega (3D.50)",
        "rigid tether: the elastic longitudinal and transverse modes are not in this model",
    ]
    if law == "out_of_plane_damper":
        rates = ", ".join(
            f"{a:g} deg: {out_of_plane_decay_rate(scenario, l_e, math.radians(a)):.4g} 1/s"
            for a in (0.5, 1.0, 2.0, 5.0)
        )
        notes.append(
            "out of the plane the damper is of second order in phi (undamped roots); averaged "
            f"over a swing of amplitude A, A'/A = {rates}"
        )
    if scenario.control.torque_limit is not None:
        notes.append("the torque limit is taken as not reached")
    if model == "mesh":
        notes[1] = "elastic mesh: the roots nearest to the rigid model's (discrete_roots has all)"
    return Stability(law, l_e, rod.omega, description, tuple(roots), tuple(notes))


def format_table(st: Stability) -> str:
    """The roots as a text table (SI and in units of Omega)."""
    lines = [
        f"law {st.law} at l = {st.length:g} m: {st.model}; {'stable' if st.stable else 'UNSTABLE'}",
        f"{'mode':<24s} {'s / Omega':>22s} {'s [1/s]':>26s} {'freq [rad/s]':>13s} "
        f"{'damping ratio':>13s} {'time const [s]':>14s}",
    ]
    for r in st.roots:
        so = r.s / r.omega
        lines.append(
            f"{r.mode:<24s} {so.real:>10.4f} {so.imag:+10.4f}i "
            f"{r.s.real:>12.4e} {r.s.imag:+12.4e}i {r.frequency:>13.4e} "
            f"{r.damping_ratio:>13.4f} {r.time_constant:>14.4g}"
        )
    lines += [f"note: {n}" for n in st.notes]
    return "\n".join(lines)
