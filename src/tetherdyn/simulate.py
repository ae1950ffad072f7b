"""The one driver: ``simulate(scenario) -> Result``.

Converts the SI scenario to the paper's dimensionless variables (through
:class:`~tetherdyn.parameters.Scaling` only), builds the mesh and initial state,
advances the compiled kernel between output times and records the diagnostics there;
the result is converted back to SI.
"""

from __future__ import annotations

import json
import math
import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .atomic import atomic_write
from .config import Scenario
from .control.laws import ControlLaw, build_law
from .environment.orbit import (
    OrbitalElements,
    ReferenceOrbit,
    eccentric_to_true_anomaly,
    j2_orbit,
    solve_kepler,
    true_to_mean_anomaly,
)
from .errors import ConfigError
from .forces.drag import subsatellite_drag
from .forces.electrodynamic import lorentz_total
from .forces.terms import build_forces
from .numerics import record as R
from .numerics.mesh import (
    INTEGERS,
    STATUS_MESSAGES,
    STATUS_NONFINITE,
    TERM_WORK,
    State,
    initial_state,
    node_count,
)
from .numerics.schemes import Scheme, Workspace
from .parameters import DimensionlessSystem, Scaling
from .physics import tether as T
from .physics.environment import (
    FRAME_TABLE_INTERVALS,
    FRAME_TABLE_STEP,
    frame_table,
    kepler_vector,
)
from .physics.force_terms import X_OFFSET, X_SIZE, ForceSet
from .physics.layout import Parameters, parameter_vector, parameters_of
from .physics.reel import ReelControl
from .physics.strain import COMPRESSION_LAWS, STRAIN_MODELS

#: Time series recorded at every output time: name -> (unit, long name), from the one
#: definition :data:`tetherdyn.numerics.record.SERIES` (the 3-D series included).
SERIES: dict[str, tuple[str, str]] = {d.name: (d.unit, d.long_name) for d in R.SERIES}

#: Series of a run with atmospheric drag (``environment.atmosphere`` not "none"), evaluated
#: at output times from the recorded state (not per step): name -> (unit, long name, the
#: scaling quantity of the dimensionless value).  ``drag_work`` is the drag's own work (the
#: kernels integrate each non-conservative term's work in a slot of its own,
#: ``SCALARS.term_work``; ``force_work`` is the sum over the terms).
DRAG_SERIES: dict[str, tuple[str, str, str]] = {
    "drag_work": (
        "J",
        "work done by the atmospheric drag on the tether and subsatellite",
        "energy",
    ),
    "altitude_subsatellite": (
        "m",
        "altitude of the subsatellite (geodetic for nrlmsis, above the equatorial radius "
        "for exponential)",
        "length",
    ),
    "drag_force_subsatellite": (
        "N",
        "magnitude of the atmospheric drag on the subsatellite's body (tether drag excluded)",
        "force",
    ),
}
#: Series of a run with the electrodynamic force (``environment.magnetic_field`` and
#: ``current``), as :data:`DRAG_SERIES`.  ``lorentz_work`` is the Lorentz force's own work,
#: so that H(t) - H(0) = drag_work + lorentz_work (= force_work, plus frame_work and the
#: reel's terms).
LORENTZ_SERIES: dict[str, tuple[str, str, str]] = {
    "lorentz_work": (
        "J",
        "work done by the electrodynamic (Lorentz) force on the tether",
        "energy",
    ),
    "lorentz_force": (
        "N",
        "magnitude of the total Lorentz force I dl x B on the deployed tether (the "
        "segment half at the reel-out point included)",
        "force",
    ),
}
SERIES.update({name: (unit, long) for name, (unit, long, _) in DRAG_SERIES.items()})
SERIES.update({name: (unit, long) for name, (unit, long, _) in LORENTZ_SERIES.items()})
#: every series evaluated by the driver at output times: name -> (unit, long, quantity)
EXTRA_SERIES = {**DRAG_SERIES, **LORENTZ_SERIES}


def series_names(ndim: int) -> tuple[str, ...]:
    """The series a run of ``ndim`` space dimensions records (a planar run: no 3-D series)."""
    return tuple(d.name for d in R.SERIES if ndim == 3 or not d.three_d)


@dataclass
class Result:
    """Output of one run, SI units.  ``series`` arrays share ``time`` (s)."""

    scenario: Scenario
    time: np.ndarray
    series: dict[str, np.ndarray]
    snapshot_time: np.ndarray
    snapshot_u: np.ndarray  # (snapshot, node), m; NaN where not deployed
    snapshot_v: np.ndarray
    node_distance: np.ndarray  # unstretched distance of each node from the subsatellite, m
    status: str = "completed"
    message: str = ""
    attrs: dict[str, Any] = field(default_factory=dict)
    #: (snapshot, node) out-of-plane displacement w, m, of a 3-D run (None: planar)
    snapshot_w: np.ndarray | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.series[name]

    def summary(self) -> dict[str, float]:
        """Headline metrics (:func:`tetherdyn.metrics.summarize`)."""
        from .metrics import summarize

        return summarize(self.time, self.series, self.scenario.control.goal_length)


def kernel_parameters(
    sys: DimensionlessSystem, dx: float, strain_model: int = 0, compression: int = 0
) -> np.ndarray:
    """The kernels' parameters as the flat vector of their entry points, in the field order
    of :class:`tetherdyn.physics.layout.Parameters` (``Problem.parameters`` by name)."""
    return parameter_vector(sys, dx, strain_model, compression)


@dataclass
class Problem:
    """A scenario turned into dimensionless numerics (everything the kernel needs)."""

    scenario: Scenario
    scaling: Scaling
    system: DimensionlessSystem
    scheme: Scheme
    dx: float
    dt: float
    prm: np.ndarray  # kernel parameters, flat (physics.layout.parameter_vector)
    law: ControlLaw
    ctrl: ReelControl
    forces: ForceSet  # the [[forces]] terms, compiled (physics.force_terms)
    state: State
    steps_per_output: int
    n_outputs: int
    outputs_per_snapshot: int
    #: the drag term's parameter vector (a view into ``forces.data``), None without drag
    drag: np.ndarray | None = None
    #: the drag's work slot (``SCALARS.term_work`` + slot holds its work), None without it
    drag_slot: int | None = None
    #: the electrodynamic term's parameter vector (a view into ``forces.data``), or None
    lorentz: np.ndarray | None = None
    #: the Lorentz force's work slot, None without it
    lorentz_slot: int | None = None
    #: the eccentric reference orbit (``physics.environment.kepler_vector``), None: circular
    orbit: np.ndarray | None = None

    @property
    def parameters(self) -> Parameters:
        """The kernel parameters by name."""
        return parameters_of(self.prm, self.orbit)

    @classmethod
    def from_scenario(cls, sc: Scenario) -> Problem:
        scaling = sc.system.scaling
        sys = sc.dimensionless_system()
        dx = scaling.to_dimensionless(sc.numerics.dx, "length")
        dt = scaling.to_dimensionless(sc.dt, "time")
        prm = kernel_parameters(
            sys, dx, STRAIN_MODELS[sc.numerics.strain], COMPRESSION_LAWS[sc.numerics.compression]
        )
        ini = sc.initial
        forces = build_forces(sc.force_terms, scaling, sys).with_slow_steps(sc.slow_force_steps)
        state = initial_state(
            sys,
            dx,
            scaling.to_dimensionless(ini.length, "length"),
            length_rate=scaling.to_dimensionless(ini.length_rate, "velocity"),
            libration=math.radians(ini.libration_deg),
            libration_rate=scaling.to_dimensionless(ini.libration_rate, "rate"),
            u_factor=ini.u_factor,
            v_modes=tuple(scaling.to_dimensionless(a, "length") for a in ini.mode_amplitudes),
            forces=forces,
            out_of_plane=math.radians(ini.out_of_plane_deg),
            out_of_plane_rate=scaling.to_dimensionless(ini.out_of_plane_rate, "rate"),
            w_modes=tuple(scaling.to_dimensionless(a, "length") for a in ini.w_mode_amplitudes),
            ndim=sc.dimensions,
        )
        law = control_law(sc)
        ctrl = law.compiled(**sc.control.motor_vector_entries(scaling))
        steps_per_output = sc.steps_per_output
        n_outputs = max(1, math.ceil(round(sc.run.duration / sc.dt) / steps_per_output))
        per_snap = sc.outputs_per_snapshot
        terms = sc.force_terms
        kinds = [t.kind for t in terms]

        def term_vector(kind: str) -> np.ndarray | None:
            if kind not in kinds:
                return None
            k = kinds.index(kind)
            off, size = forces.rows[k, X_OFFSET], forces.rows[k, X_SIZE]
            return forces.data[off : off + size]

        def term_slot(kind: str) -> int | None:
            return forces.slot_of(kinds.index(kind)) if kind in kinds else None

        drag = term_vector("drag")
        lorentz = term_vector("electrodynamic")
        return cls(
            sc,
            scaling,
            sys,
            sc.scheme,
            dx,
            dt,
            prm,
            law,
            ctrl,
            forces,
            state,
            steps_per_output,
            n_outputs,
            per_snap,
            drag,
            term_slot("drag"),
            lorentz,
            term_slot("electrodynamic"),
            reference_orbit(sc, sys),
        )


#: Time step of the J2 frame table, s: the cubic spline of omega and S errs by about
#: (step n)^4 / 384 of their variation (tests/test_j2.py measures it).
J2_TABLE_STEP = 30.0


def reference_elements(sc: Scenario) -> OrbitalElements:
    """The ``[orbit]`` elements at t = 0 with the kernels' gravitational parameter
    ``mu = Omega^2 a^3`` (Omega = ``system.orbit_rate``; so that the central orbit at e = 0
    turns at Omega exactly, as the circular kernels do), SI."""
    o = sc.orbit
    a = float(o.semi_major_axis)
    return OrbitalElements(
        a,
        float(o.eccentricity),
        math.radians(o.inclination_deg),
        math.radians(o.raan_deg),
        math.radians(o.argument_of_perigee_deg),
        math.radians(o.true_anomaly_deg),
        o.epoch,
        mu=float(sc.system.orbit_rate) ** 2 * a**3,
    )


def j2_reference_orbit(sc: Scenario) -> ReferenceOrbit:
    """The J2-perturbed reference orbit of the scenario over the run (and two table steps
    beyond its end), on the grid of :data:`J2_TABLE_STEP` (SI;
    :func:`tetherdyn.environment.orbit.j2_orbit`, numerical propagation with scipy)."""
    return j2_orbit(
        reference_elements(sc), float(sc.run.duration) + 2.0 * J2_TABLE_STEP, J2_TABLE_STEP
    )


def j2_frame_table(sc: Scenario, orbit: ReferenceOrbit | None = None) -> np.ndarray:
    """The kernels' table of the J2 frame (:func:`tetherdyn.physics.environment.frame_table`,
    dimensionless) from the J2 reference orbit: its angular velocity and its gravity-gradient
    tensor (central + J2) in orbital components.  With ``system.deployment_direction =
    "down"`` the kernels' axes are the orbital ones turned by pi about Z (X and Y reversed),
    so X and Y components of omega, and the XZ and YZ entries of G, change sign."""
    ref = j2_reference_orbit(sc) if orbit is None else orbit
    unit = sc.system.scaling.time
    omega = ref.angular_velocity * unit
    grad = ref.gravity_gradient * unit**2
    if sc.system.deployment_direction == "down":
        flip = np.array([-1.0, -1.0, 1.0])
        omega = omega * flip
        grad = grad * flip[:, None] * flip[None, :]
    return frame_table(ref.time / unit, omega, grad)


def true_anomaly_function(sc: Scenario, orbit: np.ndarray | None) -> Callable[[float], float]:
    """nu(t) [rad] of the reference orbit at the time t [s], unwrapped: on a circular orbit
    ``orbit.true_anomaly_deg + Omega t`` (the argument of latitude from that value); on an
    eccentric one Kepler's solution from the mean anomaly (continuous in t); on the J2
    orbit nu(0) plus the integral of the frame rate omega_Z of the kernels' table ``orbit``
    (the in-plane turn of the local vertical: within the precessing plane; it differs from
    the osculating true anomaly by the perigee's motion)."""
    o = sc.orbit
    nu0 = math.radians(o.true_anomaly_deg)
    rate = float(sc.system.orbit_rate)
    if o.gravity == "j2" and orbit is not None:
        unit = sc.system.scaling.time
        step = float(orbit[0, FRAME_TABLE_STEP])
        count = int(orbit[0, FRAME_TABLE_INTERVALS])
        c = orbit[1:, 8:12]  # omega_Z: tau^3, tau^2, tau, 1 per interval

        def primitive(k: np.ndarray | int, tau: np.ndarray | float) -> np.ndarray:
            return np.asarray(
                (((c[k, 0] / 4.0 * tau + c[k, 1] / 3.0) * tau + c[k, 2] / 2.0) * tau + c[k, 3])
                * tau
            )

        knots = np.concatenate([[0.0], np.cumsum(primitive(np.arange(count), step))])

        def j2(t: float) -> float:
            x = t / unit
            k = min(max(int(x // step), 0), count - 1)
            return float(nu0 + knots[k] + primitive(k, x - k * step))

        return j2
    if o.eccentricity == 0.0:
        return lambda t: nu0 + rate * t
    e = float(o.eccentricity)
    m0 = float(true_to_mean_anomaly(nu0, e))

    def kepler(t: float) -> float:
        return float(eccentric_to_true_anomaly(solve_kepler(m0 + rate * t, e), e))

    return kepler


def reference_orbit(sc: Scenario, sys: DimensionlessSystem) -> np.ndarray | None:
    """The kernels' reference orbit of the scenario: with ``orbit.gravity = "j2"`` the J2
    frame's table (:func:`j2_frame_table`, a 2-D array); otherwise the eccentric orbit's
    vector (mean motion ``system.orbit_rate``, ``orbit.eccentricity``,
    ``orbit.true_anomaly_deg`` at t = 0, ``orbit.semi_major_axis``; dimensionless), or None
    for a circular orbit."""
    orbit = sc.orbit
    if orbit.gravity == "j2":
        return j2_frame_table(sc)
    if orbit.eccentricity == 0.0:
        return None
    return kepler_vector(
        sys.omega,
        orbit.eccentricity,
        float(true_to_mean_anomaly(math.radians(orbit.true_anomaly_deg), orbit.eccentricity)),
        sc.system.scaling.to_dimensionless(orbit.semi_major_axis, "length"),
    )


def control_law(sc: Scenario) -> ControlLaw:
    """The scenario's control law with dimensionless parameters (:mod:`tetherdyn.control`)."""
    return build_law(sc.control, sc.system.scaling)


class _Recorder:
    """Evaluates and stores the diagnostics at output times (one compiled call per output,
    :func:`tetherdyn.numerics.record.record_output`; no per-step work)."""

    def __init__(self, pb: Problem) -> None:
        self.pb = pb
        # c dt / dx, for the scheme's check at every output (the scenario derives dt from the
        # equilibrium tension each time it is asked: 25 us, once per output otherwise)
        self.courant = pb.scenario.courant
        n_out = pb.n_outputs + 1
        # row 0 the output times, then one row per series (views into one table)
        self.table = np.full((len(R.ROW), n_out), np.nan)
        self.time = self.table[R.ROW.time]
        self.ndim = pb.state.ndim
        self.series = {name: self.table[R.ROWS.index(name)] for name in series_names(self.ndim)}
        n_snap = pb.n_outputs // pb.outputs_per_snapshot + 2  # t = 0, every interval, the end
        n = node_count(pb.dx)
        self.snap_t = np.full(n_snap, np.nan)
        self.snap_u = np.full((n_snap, n), np.nan)
        self.snap_v = np.full((n_snap, n), np.nan)
        self.snap_w = np.full((n_snap, n), np.nan)
        self.k = 0
        self.ks = 0
        # the compiled recorder's own state: equilibrium cache, previous output, maxima
        self.memo = np.zeros(len(R.MEMO))
        self.memo[R.MEMO.eq_m] = -1.0
        self.diag = np.zeros(len(T.DIAGNOSTICS))
        self.uv = np.zeros((3, n))  # u, v, w
        self.u = self.uv[0]
        self.v = self.uv[1]
        self.w = self.uv[2]
        self.eq_buf = np.zeros((4, n, 2))  # the equilibrium is planar (docs/model_3d.md)
        self._record = R.record_output_3d if self.ndim == 3 else R.record_output
        self.work = Workspace.for_state(pb.state)
        self.first_slack: tuple[float, float] | None = None
        sc = pb.scaling
        probe = sc.to_dimensionless(pb.scenario.output.probe_distance, "length")
        self.probe = probe / pb.dx  # fractional node index
        # the one conversion to SI: the SI size of one dimensionless unit, per row
        self.si_factors = np.array(
            [1.0 if q is None else sc.unit(q) for q in R.ROW_QUANTITIES]  # type: ignore[arg-type]
        )
        law = pb.law
        self._mission = law.mission_function if law.has_mission_function else None
        self._anomaly = true_anomaly_function(pb.scenario, pb.orbit)
        # the drag series (dimensionless until result()), evaluated at output times
        self.extra: dict[str, np.ndarray] = {}
        self._drag_out = np.zeros(4)
        if pb.drag is not None:
            names = [n for n in DRAG_SERIES if n != "drag_work" or pb.drag_slot is not None]
            self.extra.update({name: np.full(n_out, np.nan) for name in names})
        if pb.lorentz is not None:
            names = [
                n for n in LORENTZ_SERIES if n != "lorentz_work" or pb.lorentz_slot is not None
            ]
            self.extra.update({name: np.full(n_out, np.nan) for name in names})

    @property
    def last_time(self) -> float:
        return float(self.memo[R.MEMO.last_time])

    @last_time.setter
    def last_time(self, value: float) -> None:
        self.memo[R.MEMO.last_time] = value

    @property
    def last_torque_integral(self) -> float:
        return float(self.memo[R.MEMO.last_torque_integral])

    @last_torque_integral.setter
    def last_torque_integral(self, value: float) -> None:
        self.memo[R.MEMO.last_torque_integral] = value

    def si_table(self) -> np.ndarray:
        """The recorded rows so far, in SI (the one conversion; :data:`SERIES` units)."""
        return self.table[:, : self.k] * self.si_factors[:, None]

    def check_bounds(self) -> str:
        """The physical-bounds check of the last recorded state: '' or what broke."""
        tab, k = self.table, self.k - 1
        num = self.pb.scenario.numerics
        L = self.pb.scenario.system.tether_length
        for row in (
            R.ROW.libration,
            R.ROW.modified_hamiltonian,
            R.ROW.strain_max,
            R.ROW.u_subsatellite,
        ):
            if not math.isfinite(tab[row, k]):
                return f"{R.ROWS[row]} is not finite"
        eps_max, eps_min = float(tab[R.ROW.strain_max, k]), float(tab[R.ROW.strain_min, k])
        if abs(eps_max) > num.strain_limit or abs(eps_min) > num.strain_limit:
            worst = max(abs(eps_max), abs(eps_min))
            return (
                f"strain {worst:.4g} beyond the limit numerics.strain_limit = {num.strain_limit:g}"
            )
        libration = float(tab[R.ROW.libration, k])
        if abs(libration) > 0.5 * math.pi:
            return f"libration {math.degrees(libration):.1f} deg beyond 90 deg"
        memo = self.memo
        if not num.unsafe:  # the scheme's own check (explicit: the effective Courant number)
            fault = self.pb.scheme.check_state(
                self.courant,
                eps_max,
                float(memo[R.MEMO.slope_max]),  # interior segments only
                num.strain == "large_deflection",
            )
            if fault:
                return fault
        u_max = float(memo[R.MEMO.u_max]) * self.pb.scaling.length
        v_max = float(memo[R.MEMO.v_max]) * self.pb.scaling.length
        if max(u_max, v_max) > L:
            return (
                f"elastic displacement {max(u_max, v_max):.4g} m beyond the tether length {L:g} m"
            )
        return ""

    def record(self, state: State, snapshot: bool) -> None:
        k = self.k
        d = self.diag
        h_e, _ = self._record(
            state.pos,
            state.vel,
            state.scalars,
            state.integers,
            self.pb.prm,
            self.probe,
            self.work.force,
            self.work.eps,
            self.uv,
            self.eq_buf,
            d,
            self.memo,
            self.table,
            k,
            self.pb.forces.data,
            self.pb.forces.rows,
            self.pb.orbit,
        )
        self.table[R.ROW.true_anomaly, k] = self._anomaly(
            float(self.time[k] * self.si_factors[R.ROW.time])
        )
        if self._mission is not None:
            self.table[R.ROW.mission_function, k] = self._mission(
                state.length, state.length_rate, d[T.DIAGNOSTICS.hat_h] - h_e
            )
        if self.pb.drag is not None:
            self._record_drag(state, k)
        if self.pb.lorentz is not None:
            self._record_lorentz(state, k)
        if self.first_slack is None and d[T.DIAGNOSTICS.eps_min] <= 0.0:
            self.first_slack = (
                float(self.time[k] * self.si_factors[R.ROW.time]),
                (int(d[T.DIAGNOSTICS.eps_min_node]) + 0.5) * self.pb.dx * self.pb.scaling.length,
            )
        self.k += 1
        if snapshot:
            L = self.pb.scaling.length
            self.snap_t[self.ks] = self.time[k] * self.si_factors[R.ROW.time]
            self.snap_u[self.ks] = self.u * L
            self.snap_v[self.ks] = self.v * L
            self.snap_w[self.ks] = self.w * L
            self.ks += 1

    def _record_drag(self, state: State, k: int) -> None:
        """The drag series at output k (one compiled call: the subsatellite's body drag and
        altitude; the drag work is its work slot's integral)."""
        out = self._drag_out
        subsatellite_drag(state.time, self.pb.drag, state.pos, state.vel, out)
        self.extra["altitude_subsatellite"][k] = out[3]
        self.extra["drag_force_subsatellite"][k] = math.sqrt(
            out[0] * out[0] + out[1] * out[1] + out[2] * out[2]
        )
        if self.pb.drag_slot is not None:
            self.extra["drag_work"][k] = state.scalars[TERM_WORK[self.pb.drag_slot]]

    def _record_lorentz(self, state: State, k: int) -> None:
        """The electrodynamic series at output k (the total Lorentz force on the tether by
        one compiled call; the work is its work slot's integral)."""
        out = self._drag_out
        assert self.pb.lorentz is not None
        lorentz_total(state.time, self.pb.lorentz, state.pos, state.m, out)
        self.extra["lorentz_force"][k] = math.sqrt(
            out[0] * out[0] + out[1] * out[1] + out[2] * out[2]
        )
        if self.pb.lorentz_slot is not None:
            self.extra["lorentz_work"][k] = state.scalars[TERM_WORK[self.pb.lorentz_slot]]

    def si_extra(self) -> dict[str, np.ndarray]:
        """The drag and electrodynamic series recorded so far, in SI."""
        sc = self.pb.scaling
        return {
            name: arr[: self.k] * sc.unit(EXTRA_SERIES[name][2])  # type: ignore[arg-type]
            for name, arr in self.extra.items()
        }


ProgressCallback = Callable[[float, float], None]

CHECKPOINT_FORMAT = "tetherdyn-checkpoint"
# 2: the IMEX factorization (jac) holds six arrays; 3: series dimensionless; 4: the force
# terms' work in the state's scalars; 5: the eccentric frame's work in the scalars; 6: the
# motor's energy in the scalars, the motor_power and motor_energy series; 7: the
# true_anomaly series; 8: the non-conservative terms' work per term in the scalars; 9: the
# 3-D IMEX factorization stored column-major with three-node products (a version-8 3-D
# factorization would be misread for up to REFACTOR_EVERY - 1 steps)
CHECKPOINT_VERSION = 9


class Run:
    """A run in progress: advance it output interval by output interval, checkpoint it,
    resume it.  :func:`simulate` and :func:`resume` drive it to the end.

    A checkpoint holds the scenario, the full kernel state and everything recorded so
    far, so a resumed run produces the same floats as an uninterrupted one.
    """

    def __init__(self, scenario: Scenario, *, _initialize: bool = True) -> None:
        self.scenario = scenario
        self.pb = Problem.from_scenario(scenario)
        self.rec = _Recorder(self.pb)
        self.total_steps = round(scenario.run.duration / scenario.dt)
        self.done = 0
        self.k_out = 0
        self.status = "running"
        self.message = ""
        self.wall_before = 0.0
        self.first_output_wall: float | None = None
        self._wall0 = _time.perf_counter()
        if _initialize:
            # evaluates the torque at t = 0, then records the initial state
            self.pb.scheme.advance(
                self.pb.state,
                self.pb.prm,
                self.pb.ctrl,
                self.pb.dt,
                0,
                self.rec.work,
                self.pb.forces,
                self.pb.orbit,
            )
            self.rec.record(self.pb.state, snapshot=True)

    @property
    def state(self) -> State:
        return self.pb.state

    @property
    def finished(self) -> bool:
        return self.status != "running" or self.k_out >= self.pb.n_outputs

    def advance_output(self) -> None:
        """Advance one output interval and record; sets ``status`` on a fault."""
        pb, state = self.pb, self.pb.state
        n = min(pb.steps_per_output, self.total_steps - self.done)
        ok = pb.scheme.advance(state, pb.prm, pb.ctrl, pb.dt, n, self.rec.work, pb.forces, pb.orbit)
        if self.first_output_wall is None:
            self.first_output_wall = _time.perf_counter() - self._wall0
        self.done += n
        k = self.k_out
        self.k_out += 1
        t = state.time * pb.scaling.time
        if not ok:
            code = int(state.integers[INTEGERS.status])
            self.status = "diverged" if code == STATUS_NONFINITE else "stopped"
            self.message = f"{STATUS_MESSAGES[code]} at t = {t:.1f} s"
            if code == STATUS_NONFINITE:
                return  # the last finite state stays the last record: no NaN in the file
        snap = (k + 1) % pb.outputs_per_snapshot == 0 or k == pb.n_outputs - 1 or not ok
        self.rec.record(state, snapshot=snap)
        if not ok:
            return
        fault = self.rec.check_bounds()
        if fault:
            self.status = "diverged"
            self.message = f"{fault} at t = {t:.1f} s"
            return
        if self.k_out >= pb.n_outputs:
            self.status = "completed"

    def run(
        self,
        progress: ProgressCallback | None = None,
        should_stop: Callable[[], bool] | None = None,
        checkpoint: str | None = None,
    ) -> Result:
        """Advance to the end (or until ``should_stop()``; then status "interrupted").

        With ``checkpoint`` (a path) and ``numerics.checkpoint_interval`` set, a
        checkpoint is written there (atomically) every that many simulated seconds.
        """
        interval = self.scenario.numerics.checkpoint_interval
        next_ckpt = None
        if checkpoint and interval:
            next_ckpt = (
                math.floor(self.state.time * self.pb.scaling.time / interval) + 1
            ) * interval
        while not self.finished:
            if should_stop is not None and should_stop():
                self.status = "interrupted"
                self.message = f"interrupted at t = {self.state.time * self.pb.scaling.time:.1f} s"
                break
            self.advance_output()
            t = self.state.time * self.pb.scaling.time
            if progress is not None:
                progress(t, self.scenario.run.duration)
            if next_ckpt is not None and checkpoint and t >= next_ckpt and not self.finished:
                self.save_checkpoint(checkpoint)
                next_ckpt += interval  # type: ignore[operator]
        return self.result()

    def wall_time(self) -> float:
        return self.wall_before + (_time.perf_counter() - self._wall0)

    def result(self) -> Result:
        pb, rec, state = self.pb, self.rec, self.pb.state
        attrs: dict[str, Any] = {
            "tetherdyn_version": __version__,
            "scheme": pb.scheme.name,
            "dimensions": int(rec.ndim),
            "dx_m": self.scenario.numerics.dx,
            "dt_s": self.scenario.dt,
            "courant": self.scenario.courant,
            "dt_origin": self.scenario.dt_origin,
            "output_interval_s": self.scenario.output_interval,
            "snapshot_interval_s": self.scenario.output_interval * pb.outputs_per_snapshot,
            "steps": int(self.done),
            "wall_time_s": self.wall_time(),
            "time_to_first_output_s": self.first_output_wall or 0.0,
            "control_law": pb.law.name,
            "node_updates": int(state.integers[INTEGERS.node_steps]),
            "node_activations": int(state.integers[INTEGERS.activations]),
            "node_deactivations": int(state.integers[INTEGERS.deactivations]),
            "torque_saturated_steps": int(state.integers[INTEGERS.saturated]),
        }
        if rec.first_slack is not None:
            attrs["first_slack_time_s"], attrs["first_slack_distance_m"] = rec.first_slack
        si = rec.si_table()
        return Result(
            scenario=self.scenario,
            time=si[R.ROW.time],
            series={name: si[R.ROWS.index(name)] for name in rec.series} | rec.si_extra(),
            snapshot_time=rec.snap_t[: rec.ks].copy(),
            snapshot_u=rec.snap_u[: rec.ks].copy(),
            snapshot_v=rec.snap_v[: rec.ks].copy(),
            node_distance=np.arange(node_count(pb.dx)) * pb.dx * pb.scaling.length,
            status=self.status if self.status != "running" else "interrupted",
            message=self.message,
            attrs=attrs,
            snapshot_w=rec.snap_w[: rec.ks].copy() if rec.ndim == 3 else None,
        )

    # --- checkpoints -------------------------------------------------------------------
    def checkpoint_arrays(self) -> dict[str, np.ndarray]:
        rec, st = self.rec, self.pb.state
        k, ks = rec.k, rec.ks
        arrays: dict[str, np.ndarray] = {
            "format": np.array(CHECKPOINT_FORMAT),
            "version": np.array(CHECKPOINT_VERSION),
            "tetherdyn_version": np.array(__version__),
            "scenario_json": np.array(json.dumps(self.scenario.to_dict())),
            "pos": st.pos,
            "vel": st.vel,
            "scalars": st.scalars,
            "integers": st.integers,
            "time": rec.time[:k],
            "snap_t": rec.snap_t[:ks],
            "snap_u": rec.snap_u[:ks],
            "snap_v": rec.snap_v[:ks],
            "snap_w": rec.snap_w[:ks],
            "driver": np.array([self.done, self.k_out, rec.k, rec.ks], dtype=np.int64),
            "recorder": np.array([rec.last_time, rec.last_torque_integral, self.wall_time()]),
            "jac": rec.work.jac,
            "jstate": rec.work.jstate,
            "first_slack": np.array(
                rec.first_slack if rec.first_slack is not None else [np.nan, np.nan]
            ),
        }
        for name, arr in rec.series.items():
            arrays[f"series.{name}"] = arr[:k]
        for name, arr in rec.extra.items():
            arrays[f"extra.{name}"] = arr[:k]
        return arrays

    def save_checkpoint(self, path: str | Path) -> Path:
        """Write the checkpoint atomically (temporary file in the same folder, then rename)."""
        arrays = self.checkpoint_arrays()

        def write(tmp: str) -> None:
            with open(tmp, "wb") as fh:
                np.savez(fh, **arrays)  # type: ignore[arg-type]

        return atomic_write(path, write)

    @classmethod
    def from_checkpoint(cls, path: str | Path) -> Run:
        """Rebuild a run from a checkpoint; refuses anything that is not one."""
        from .config import build_scenario, only_the_laws_keys

        path = Path(path)
        if not path.exists():
            raise ConfigError("checkpoint", f"no such file: {path}")
        try:
            with np.load(path, allow_pickle=False) as z:
                data = {key: z[key] for key in z.files}
        except Exception as exc:  # any reader failure: not a readable checkpoint
            raise ConfigError(
                "checkpoint", f"{path} is not a readable checkpoint ({type(exc).__name__})"
            ) from None
        if str(data.get("format", "")) != CHECKPOINT_FORMAT:
            raise ConfigError("checkpoint", f"{path} is not a tetherdyn checkpoint")
        if int(data["version"]) != CHECKPOINT_VERSION:
            raise ConfigError(
                "checkpoint",
                f"{path} has checkpoint version {int(data['version'])}, this tetherdyn reads {CHECKPOINT_VERSION}",
            )
        scenario = build_scenario(only_the_laws_keys(json.loads(str(data["scenario_json"]))))
        run = cls(scenario, _initialize=False)
        st, rec = run.pb.state, run.rec
        if data["pos"].shape != st.pos.shape:
            raise ConfigError("checkpoint", f"{path} does not match its scenario's mesh")
        st.pos[...] = data["pos"]
        st.vel[...] = data["vel"]
        st.scalars[...] = data["scalars"]
        st.integers[...] = data["integers"]
        rec.work.jac[...] = data["jac"]
        rec.work.jstate[...] = data["jstate"]
        run.done, run.k_out, rec.k, rec.ks = (int(x) for x in data["driver"])
        rec.last_time, rec.last_torque_integral, run.wall_before = (
            float(x) for x in data["recorder"]
        )
        k, ks = rec.k, rec.ks
        rec.time[:k] = data["time"]
        for name in rec.series:
            rec.series[name][:k] = data[f"series.{name}"]
        for name in rec.extra:
            rec.extra[name][:k] = data[f"extra.{name}"]
        rec.snap_t[:ks] = data["snap_t"]
        rec.snap_u[:ks] = data["snap_u"]
        rec.snap_v[:ks] = data["snap_v"]
        if "snap_w" in data:
            rec.snap_w[:ks] = data["snap_w"]
        fs = data["first_slack"]
        rec.first_slack = None if np.isnan(fs[0]) else (float(fs[0]), float(fs[1]))
        run.status = "running"
        return run


def simulate(
    scenario: Scenario,
    progress: ProgressCallback | None = None,
    *,
    should_stop: Callable[[], bool] | None = None,
    checkpoint: str | None = None,
) -> Result:
    """Run a scenario and return its :class:`Result` (SI units).

    ``progress(simulated_seconds, total_seconds)`` is called at output times;
    ``should_stop()`` is polled there too (status "interrupted" when it returns True);
    ``checkpoint`` is the path of the periodic checkpoint (``numerics.checkpoint_interval``).
    """
    return Run(scenario).run(progress, should_stop, checkpoint)


def resume(
    checkpoint_path: str | Path,
    progress: ProgressCallback | None = None,
    *,
    should_stop: Callable[[], bool] | None = None,
    checkpoint: str | None = None,
) -> Result:
    """Continue a run from a checkpoint to its end; same floats as an uninterrupted run."""
    return Run.from_checkpoint(checkpoint_path).run(progress, should_stop, checkpoint)
