"""The three-dimensional kernels: out-of-plane libration and out-of-plane tether vibration.

What docs/model_3d.md, section 3D.9, says an implementation must satisfy, on coarse grids:

* planar identity: a planar state run through the 3-D specialization keeps Z = 0 exactly and
  records every series of the planar code bit for bit with the explicit scheme, to round-off
  with IMEX (locked reel and the mission-function deployment with its moving boundary);
* the kernel's 3-D forces are the closed form (3D.32)-(3D.34) (``_forces_3d`` of
  ``tests/test_derivation_3d.py``) to round-off, with zero net elastic moment;
* the 3-D Hamiltonian (3D.40) is conserved at fixed length to 1e-5 of the perturbation
  energy, the error falling as dt^2;
* the out-of-plane libration runs at Omega sqrt(4 + 3 kappa) (3D.50) and the first
  out-of-plane string mode at (omega_Y^2 + Omega^2)^(1/2) of the mesh (3D.43);
* with the reel moving: second order in dt for phi and w through the node events, and
  Eq. (16) of the mission-function law within 1 %.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from conftest import exact_timing, fitted_order, run_scenario, scenario
from test_derivation_3d import _forces_3d, _random_state
from tetherdyn.numerics import explicit
from tetherdyn.numerics.mesh import INTEGERS, initial_state
from tetherdyn.physics import strain as strain_mod
from tetherdyn.physics.layout import parameter_vector
from tetherdyn.physics.modes import linear_model
from tetherdyn.physics.tether import elastic_forces_nd
from tetherdyn.physics.vector import ZERO3
from tetherdyn.results import open_results, save
from tetherdyn.simulate import Run

COARSE = {"numerics.dx": 1000.0}
OOP = {"initial.out_of_plane_deg": 2.0, "initial.w_amplitude": 1.0}


def _crossing_frequency(t, y):
    """Mean angular frequency from the zero crossings of y(t) (linear interpolation)."""
    s = np.signbit(y)
    idx = np.nonzero(s[1:] != s[:-1])[0]
    tc = t[idx] - y[idx] * (t[idx + 1] - t[idx]) / (y[idx + 1] - y[idx])
    assert len(tc) >= 6, len(tc)
    return math.pi * (len(tc) - 1) / (tc[-1] - tc[0])


# --- planar identity ------------------------------------------------------------------------

PLANAR_CASES = [
    ("stationkeep", {**COARSE, "run.duration": 3600.0}),
    ("deploy", {**COARSE, "run.duration": 3600.0, "output.snapshot_interval": 600.0}),
]


def _assert_out_of_plane_zero(run, three):
    """Z = 0 exactly in the state, the snapshots of w and every out-of-plane series."""
    assert run.state.ndim == 3
    assert np.all(run.state.pos[:, 2] == 0.0) and np.all(run.state.vel[:, 2] == 0.0)
    assert three.snapshot_w is not None
    assert np.all(np.nan_to_num(three.snapshot_w) == 0.0)
    for name in ("libration_out_of_plane", "libration_out_of_plane_rate", "w_probe"):
        assert np.all(three.series[name] == 0.0), name


@pytest.mark.parametrize(("source", "overrides"), PLANAR_CASES)
def test_planar_state_through_the_3d_kernels_is_the_planar_run(source, overrides):
    """Explicit: the 3-D kernels on a planar state record the planar run bit for bit."""
    overrides = {**overrides, "numerics.scheme": "explicit"}
    planar = run_scenario(overrides, source)
    run = Run(scenario({**overrides, "numerics.dimensions": 3}, source))
    three = run.run()
    assert three.status == "completed", three.message
    _assert_out_of_plane_zero(run, three)
    assert set(planar.series) < set(three.series)
    for name, values in planar.series.items():
        assert np.array_equal(values, three.series[name], equal_nan=True), name
    assert np.array_equal(planar.snapshot_u, three.snapshot_u, equal_nan=True)
    assert np.array_equal(planar.snapshot_v, three.snapshot_v, equal_nan=True)
    if source == "deploy":  # the moving boundary really moved
        assert three.attrs["node_activations"] > 0


#: Series that are the state itself or sums over it (not differences of nearly equal
#: positions such as the strains, tensions, torque and u, which carry the positions'
#: round-off amplified by 1 / strain, ~1e5: docs/model_3d.md, planar identity).
STATE_SERIES = (
    "length",
    "length_rate",
    "libration",
    "libration_rate",
    "v_probe",
    "hamiltonian",
    "modified_hamiltonian",
    "equilibrium_hamiltonian",
)


@pytest.mark.slow  # the 3-D imex kernel takes ~75 s to compile cold
@pytest.mark.parametrize(("source", "overrides"), PLANAR_CASES)
def test_planar_state_through_the_3d_imex_kernels_is_the_planar_run_to_round_off(source, overrides):
    """IMEX: the 3-D kernels on a planar state keep Z = 0 exactly for the hour (the
    deployment through its node events) and, after 30 steps, give the planar state to
    round-off: positions within 1e-12 of the largest, velocities within 1e-12 of the largest
    position over the step (the trapezoidal velocity is 2 dr / dt - v), the state series
    within 1e-12 of their largest value (measured: positions 7.3e-16, velocities 4.8e-15,
    the series at most 2.2e-13, the deployment's length rate).  Not bit for bit: the 3 x 3
    blocks are inverted by their cofactors and eliminated and multiplied in another order
    than the 2 x 2 ones, and over the hour the strains and tensions, differences of nearly
    equal positions, drift apart by up to 1.1e-9 (tension) and 6.3e-9 (torque) of their
    largest value (docs/model_3d.md).  A planar scenario runs the planar kernels."""
    overrides = {**overrides, "numerics.scheme": "imex"}
    planar_run = Run(scenario(overrides, source))
    run = Run(scenario({**overrides, "numerics.dimensions": 3}, source))
    while planar_run.done < 30:
        planar_run.advance_output()
        run.advance_output()
    p, t = planar_run.state, run.state
    assert t.integers[INTEGERS.m] == p.integers[INTEGERS.m] and run.done == planar_run.done
    scale = np.max(np.abs(p.pos))
    np.testing.assert_allclose(t.pos[:, :2], p.pos, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(t.vel[:, :2], p.vel, rtol=0, atol=1e-12 * scale / planar_run.pb.dt)
    short_p, short_t = planar_run.result(), run.result()
    for name in STATE_SERIES:
        if name in short_p.series:
            values = short_p.series[name]
            bound = 1e-12 * np.max(np.abs(values))
            assert np.max(np.abs(short_t.series[name] - values)) <= bound, name
    three = run.run()
    assert three.status == "completed", three.message
    _assert_out_of_plane_zero(run, three)
    if source == "deploy":  # the moving boundary really moved
        assert three.attrs["node_activations"] > 0


def test_results_files_carry_the_3d_series_only_for_3d_runs(tmp_path):
    planar = run_scenario({**COARSE, "run.duration": 600.0})
    three = run_scenario({**COARSE, **OOP, "run.duration": 600.0})
    ds_p = open_results(save(planar, tmp_path / "p.nc"))
    ds_3 = open_results(save(three, tmp_path / "t.nc"))
    for name in ("libration_out_of_plane", "libration_out_of_plane_rate", "w_probe", "w"):
        assert name not in ds_p, name
        assert name in ds_3, name
    assert ds_3.libration_out_of_plane.units == "rad"
    assert ds_3.w.units == "m"
    assert ds_3.libration_out_of_plane.values[0] == pytest.approx(math.radians(2.0), rel=1e-12)
    assert ds_3.attrs["dimensions"] == 3 and ds_p.attrs["dimensions"] == 2


# --- forces --------------------------------------------------------------------------------


@pytest.mark.parametrize("model", [strain_mod.LARGE_DEFLECTION, strain_mod.LINEAR])
@pytest.mark.parametrize("law", [strain_mod.COMPRESSION_ALLOWED, strain_mod.COMPRESSION_NONE])
@pytest.mark.parametrize(("theta", "phi"), [(0.3, 0.4), (-1.1, -0.9), (2.0, 1.4)])
def test_kernel_forces_are_the_closed_form_3d_forces(model, law, theta, phi):
    rng = np.random.default_rng(7)
    n_nodes, dx, h = 9, 0.1, 0.137
    pos, _ = _random_state(rng, n_nodes, dx, h, theta, phi)
    m = n_nodes - 1
    ref_f, ref_e, ref_eps, ref_q, *_ = _forces_3d(pos, m, h, dx, model, law)
    force = np.zeros((n_nodes + 2, 3))
    eps = np.zeros(n_nodes + 2)
    work = np.zeros((n_nodes + 3, 6))
    big = np.zeros((n_nodes + 2, 3))
    big[:n_nodes] = pos
    energy, eps_o, slopes, q_l = elastic_forces_nd(
        ZERO3, big, m, h, dx, model, law, force, eps, work
    )
    scale = np.max(np.abs(ref_f))
    np.testing.assert_allclose(force[:n_nodes], ref_f, rtol=0, atol=1e-13 * scale)
    # the strain is a difference of positions of size |r| / dx ~ 10: round-off ~ 1e-15
    np.testing.assert_allclose(eps[:n_nodes], ref_eps, rtol=0, atol=1e-13)
    assert energy == pytest.approx(ref_e, rel=1e-13)
    assert q_l == pytest.approx(ref_q, rel=1e-13)
    assert eps_o == eps[m] and len(slopes) == 2
    # zero net elastic moment about O, in all three components (O fixed: r_{m+1} = 0)
    moment = np.sum(np.cross(pos, force[:n_nodes]), axis=0)
    size = np.sum(np.linalg.norm(pos, axis=1) * np.linalg.norm(force[:n_nodes], axis=1))
    assert np.all(np.abs(moment) <= 1e-14 * size), moment / size


# --- energy at fixed length -------------------------------------------------------------


def _energy_error(overrides):
    r = run_scenario({**COARSE, **OOP, "initial.libration_deg": 5.0, **overrides})
    h = r.series["modified_hamiltonian"]
    energy = h[0] - r.series["equilibrium_hamiltonian"][0]
    return r, np.max(np.abs(h - h[0])), energy


def test_3d_hamiltonian_is_conserved_at_fixed_length():
    r, deviation, energy = _energy_error({"run.duration": 3 * 3600.0})
    assert energy > 0 and deviation > 0
    assert deviation <= 1e-5 * energy, deviation / energy
    # the out-of-plane motion is there: phi swings through +-2 deg, w at the probe moves
    phi = r.series["libration_out_of_plane"]
    assert np.max(phi) == pytest.approx(math.radians(2.0), rel=0.05)
    assert np.min(phi) == pytest.approx(-math.radians(2.0), rel=0.05)
    assert np.ptp(r.series["w_probe"]) > 1.0


def _drift(r, deviation) -> float:
    """The least-squares trend of H_hat - H_hat(0) over the run, relative to its largest
    excursion: ~0 for a bounded oscillating error, ~1 for a steady drift."""
    h = r.series["modified_hamiltonian"]
    slope = np.polyfit(r.time, h - h[0], 1)[0]
    return abs(slope) * (r.time[-1] - r.time[0]) / deviation


@pytest.mark.parametrize("length", [10e3, 100e3])
def test_3d_hamiltonian_over_six_hours_has_no_secular_drift(length):
    """In- and out-of-plane libration (5 deg, 2 deg) and v, w excited, reel locked, 6 h
    (explicit, dx = 1000 m): |H_hat - H_hat(0)| <= 1e-5 E with no trend (measured
    3.9e-7 E at 10 km, 5.5e-8 E at 100 km; trend over the run 0.0003 and 0.012 of the
    largest excursion)."""
    r, deviation, energy = _energy_error({"run.duration": 6 * 3600.0, "initial.length": length})
    assert deviation <= 1e-5 * energy, deviation / energy
    assert _drift(r, deviation) < 0.1, _drift(r, deviation)
    phi = r.series["libration_out_of_plane"]
    assert np.max(phi) == pytest.approx(math.radians(2.0), rel=0.05)


@pytest.mark.parametrize(
    "dims",
    [pytest.param(3, marks=pytest.mark.slow), 2],  # 3-D imex: ~75 s to compile cold
)
def test_imex_energy_drift_over_six_hours_is_the_lagged_jacobian_s(dims):
    """IMEX at 10 km over 6 h (dx = 1000 m): the energy error stays within 1e-5 E at
    dt = 0.5 s but it is a drift (dissipative, the trend ~ its whole excursion), which falls
    faster than the scheme's dt^2: measured trend 9.2e-6, 6.5e-7, 4.3e-8 E for dt = 1, 0.5,
    0.25 s (order ~3.8; planar 1.0e-5, 6.9e-7, 4.2e-8 E without the out-of-plane motion).
    It comes from the simplified Newton iterations' Jacobian, rebuilt every fourth step:
    rebuilt every step the drift at dt = 0.5 s is 3.7e-8 E, at 1.65x the instructions per
    step (docs/validation.md, "IMEX against explicit").
    """
    trends = []
    planar = {} if dims == 3 else {"initial.out_of_plane_deg": 0.0, "initial.w_amplitude": 0.0}
    for dt in (1.0, 0.5):
        r, deviation, energy = _energy_error(
            {"run.duration": 6 * 3600.0, "numerics.scheme": "imex", "numerics.dt": dt, **planar}
        )
        h = r.series["modified_hamiltonian"]
        trend = np.polyfit(r.time, h - h[0], 1)[0] * (r.time[-1] - r.time[0])
        assert trend < 0  # dissipative
        trends.append(abs(trend) / energy)
        if dt == 0.5:
            assert deviation <= 1e-5 * energy, deviation / energy
            assert _drift(r, deviation) > 0.5  # a drift, not an oscillation
    assert trends[0] / trends[1] >= 2**3, trends  # faster than dt^2


@pytest.mark.slow
def test_3d_imex_hamiltonian_is_conserved_and_second_order():
    """The IMEX scheme's 3x3 blocks (3D.37) with the out-of-plane gravity gradient on the
    ZZ diagonal, at 100 km as the planar check: |H_hat - H_hat(0)| <= 1e-5 E over 3 h,
    falling as dt^2 (measured 2.2e-7 .. 1.3e-8 E, order 2.03; planar 2.03)."""
    dts = [1.0, 0.5, 0.25]
    devs = []
    for dt in dts:
        r, deviation, energy = _energy_error(
            {
                "numerics.scheme": "imex",
                "numerics.dt": dt,
                "run.duration": 3 * 3600.0,
                "initial.length": 100e3,
            }
        )
        assert deviation <= 1e-5 * energy, (dt, deviation / energy)
        devs.append(deviation)
    assert 1.8 <= fitted_order(dts, devs) <= 2.2, devs
    phi = r.series["libration_out_of_plane"]
    assert np.max(phi) == pytest.approx(math.radians(2.0), rel=0.05)
    assert np.ptp(r.series["w_probe"]) > 0.2  # 1 m sin(pi x / l) at 5 km of 100 km: 0.16 m


def test_3d_hamiltonian_error_falls_as_dt_squared():
    dt0 = 0.146  # the step that follows dx = 1000 m (Courant 0.997)
    dts = [dt0, dt0 / 2, dt0 / 4]
    errors = [_energy_error(exact_timing(dt, round(8 * dt0 / dt), 450))[1] for dt in dts]
    assert 1.8 <= fitted_order(dts, errors) <= 2.2, errors


# --- frequencies at fixed length -----------------------------------------------------------


def test_out_of_plane_libration_frequency_is_omega_sqrt_4_plus_3_kappa():
    phi0 = math.radians(0.25)
    overrides = {
        **COARSE,
        "initial.libration_deg": 0.0,
        "initial.v_amplitude": 0.0,
        "initial.u_factor": 1.0,
        "initial.out_of_plane_deg": math.degrees(phi0),
        "run.duration": 22000.0,
        "output.interval": 5.0,
        "output.snapshot_interval": 22000.0,
    }
    sc = scenario(overrides)
    r = run_scenario(overrides)
    sy = sc.system
    om = sy.orbit_rate
    l = sc.initial.length
    inertia = sy.subsatellite_mass * l**2 + sy.linear_density * l**3 / 3  # (3D.48)
    first = sy.subsatellite_mass * l + sy.linear_density * l**2 / 2
    kappa = sy.drum_offset * math.cos(sy.drum_angle) * first / inertia
    # (3D.50) with the softening (3D.58), -9/52 phi0^2 in frequency
    expected = math.sqrt(4 + 3 * kappa) * (1 - 9 / 52 * phi0**2)
    measured = _crossing_frequency(r.time, r.series["libration_out_of_plane"]) / om
    # measured 7e-8 off; the rigid-rod value is an upper bound, high by O(kappa^2) = 3.7e-7
    assert measured == pytest.approx(expected, abs=1e-6), (measured, expected)
    # the kappa term (2.3e-4 of the frequency at 10 km) is resolved
    assert abs(measured - 2.0) > 5 * abs(measured - expected)
    # the in-plane libration is driven at second order only (3D.58): the forced response
    # 2/13 phi0^2 sin(4 Omega t) plus, from Theta' = 0 at the start, a free oscillation at
    # sqrt(3) Omega of amplitude (8/13) phi0^2 / sqrt(3)
    bound = (2 / 13 + 8 / (13 * math.sqrt(3))) * phi0**2
    assert np.max(np.abs(r.series["libration"])) == pytest.approx(bound, rel=0.05)


def test_first_out_of_plane_string_mode_is_the_in_plane_stiffness_plus_omega_squared():
    """(3D.43) on the mesh: omega_oop^2 = omega_Y^2 + Omega^2, omega_Y from the planar K_YY."""
    sc = scenario({**COARSE, "initial.u_factor": 1.0})
    sys = sc.system.dimensionless()
    scaling = sc.system.scaling
    dx = scaling.to_dimensionless(1000.0, "length")
    length = scaling.to_dimensionless(10e3, "length")
    lm = linear_model(length, dx, sys)
    k_yy = lm.stiffness.toarray()[1::2, 1::2]
    mass = np.diag(lm.masses)
    lam, vec = scipy.linalg.eigh(k_yy, mass)  # the planar transverse problem without Coriolis
    om2 = sys.omega**2
    omega_oop = math.sqrt(lam[1] + om2)  # (3D.43); lam[0] is the libration
    state = initial_state(sys, dx, length, ndim=3)
    m = state.m
    shape = vec[:, 1] / np.max(np.abs(vec[:, 1]))
    state.pos[: m + 1, 2] = scaling.to_dimensionless(0.1, "length") * shape
    dt = scaling.to_dimensionless(0.146, "time")
    prm = parameter_vector(sys, dx)
    n = state.pos.shape[0]
    force, eps, acc = np.zeros((n, 3)), np.zeros(n), np.zeros((n, 3))
    probe = int(np.argmax(np.abs(shape)))
    t, z = [0.0], [state.pos[probe, 2]]
    period = 2 * math.pi / omega_oop
    chunk = 5
    for _ in range(int(8 * period / (chunk * dt))):
        ok = explicit.advance_locked(
            state.pos, state.vel, state.scalars, state.integers, prm, dt, chunk, force, eps, acc
        )
        assert ok
        t.append(state.time)
        z.append(state.pos[probe, 2])
    measured = _crossing_frequency(np.array(t), np.array(z))
    # central differences shift omega by (omega dt)^2 / 24 = 4e-7 here
    assert measured == pytest.approx(omega_oop, rel=5e-6), measured / omega_oop - 1
    assert omega_oop / sys.omega > 17.0  # it is the first string mode (about 18 Omega)


# --- the reel moving -----------------------------------------------------------------------


def _deployment_orders(scheme, dx, dt0, names):
    """RMS time errors against dt0/16 of a kinematic deployment (l' = 10 m/s from 20 km for
    30 min) at dt0, dt0/2, dt0/4, and their fitted orders."""
    base = {
        **OOP,
        "numerics.scheme": scheme,
        "numerics.dx": dx,
        "control.law": "prescribed_rate",
        "control.rate": 10.0,
        "initial.length_rate": 10.0,
        "initial.length": 20e3,
        "initial.libration_deg": 3.0,
        "initial.v_amplitude": 5.0,
        "initial.u_factor": 1.05,
        "run.duration": 1800.0,
        "output.interval": 18.0,
        "output.snapshot_interval": 1800.0,
    }
    dts = [dt0, dt0 / 2, dt0 / 4]
    ref = run_scenario({**base, "numerics.dt": dt0 / 16}, "deploy")
    assert ref.attrs["node_activations"] >= 10
    runs = [run_scenario({**base, "numerics.dt": dt}, "deploy") for dt in dts]
    orders = {}
    for name in names:
        errors = [np.sqrt(np.mean((r.series[name] - ref.series[name]) ** 2)) for r in runs]
        orders[name] = (fitted_order(dts, errors), errors)
    return orders


def test_kinematic_deployment_in_3d_is_second_order_in_dt():
    """17 node deployments on dx = 1000 m, dt from 0.1 s: phi and w at the probe converge at
    order 2 through the node events (measured 2.03-2.08 for phi, 1.97-2.00 for w)."""
    orders = _deployment_orders("explicit", 1000.0, 0.1, ["libration_out_of_plane", "w_probe"])
    for name, (order, errors) in orders.items():
        assert 1.8 <= order <= 2.3, (name, order, errors)


@pytest.mark.slow
def test_imex_kinematic_deployment_in_3d_has_the_planar_orders():
    """The planar check's set-up (dx = 250 m, dt from 0.025 s, 71 deployments) with the
    out-of-plane keys: w 2.04, v 2.05, u 1.87 (planar: v 2.14, u 1.86).  The two angles'
    errors are at round-off, as in the plane (tests/test_moving_boundary.py), and no order is
    fitted to them: phi 7.6e-12, 2.6e-12, 1.0e-12 rad, Theta 5.8e-11, 1.3e-11, 7.3e-12 rad.
    With node m's mass held at its start value through the step (before the imex step took
    the step-end mass) they were first order: phi 5.8e-11, 2.7e-11, 1.2e-11 rad (fitted
    1.16), Theta 1.4e-9, 6.6e-10, 2.8e-10 rad (1.17)."""
    orders = _deployment_orders(
        "imex",
        250.0,
        0.025,
        ["w_probe", "v_probe", "u_subsatellite", "libration_out_of_plane", "libration"],
    )
    for name in ("w_probe", "v_probe", "u_subsatellite"):
        order, errors = orders[name]
        assert 1.7 <= order <= 2.4, (name, order, errors)
    for name, bound in (("libration_out_of_plane", 2e-11), ("libration", 1e-10)):
        errors = orders[name][1]
        assert max(errors) < bound, (name, errors)


def test_eq16_holds_in_3d_for_the_mission_function_deployment():
    r = run_scenario(
        {**COARSE, **OOP, "run.duration": 4 * 3600.0, "output.snapshot_interval": 3600.0},
        "deploy",
    )
    s = r.series
    m, dis = s["mission_function"], s["mission_dissipation"]
    assert dis[-1] > 0 and r.attrs["node_activations"] > 0
    err = np.max(np.abs((m - m[0]) + dis)) / dis[-1]
    assert err <= 0.01, err
    # the out-of-plane swing is still there after the deployment has gone on for hours
    phi = s["libration_out_of_plane"]
    assert np.max(np.abs(phi[s["length"] > 30e3])) > 0.1 * math.radians(2.0)


def test_3d_run_resumed_from_a_checkpoint_is_the_uninterrupted_run(tmp_path):
    overrides = {**COARSE, **OOP, "run.duration": 1200.0, "output.snapshot_interval": 300.0}
    whole = run_scenario(overrides)
    run = Run(scenario(overrides))
    for _ in range(50):
        run.advance_output()
    path = run.save_checkpoint(tmp_path / "run.checkpoint")
    resumed = Run.from_checkpoint(path).run()
    assert resumed.status == "completed", resumed.message
    for name, values in whole.series.items():
        assert np.array_equal(values, resumed.series[name], equal_nan=True), name
    assert resumed.snapshot_w is not None and whole.snapshot_w is not None
    assert np.array_equal(whole.snapshot_w, resumed.snapshot_w, equal_nan=True)
    assert np.nanmax(np.abs(whole.snapshot_w)) > 0.5
