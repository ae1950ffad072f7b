"""The J2-perturbed reference frame (``orbit.gravity = "j2"``): the frame table the kernels
read, its consistency with the eccentric (Kepler) kernels, the general frame's terms, the
node regression and perigee rotation of the tabulated frame, the energy balance of J2 runs,
the equatorial limit, and the ``true_anomaly`` series.

The kernels fly the orbital frame of the J2-propagated reference orbit (docs/model.md,
J2 frame): frame rate omega = (omega_X, 0, omega_Z), angular acceleration omega', the
gravity-gradient tensor G (central + J2) in orbital components, tabulated as cubic splines
of omega and S = G + |omega|^2 I - omega omega^T (``physics.environment.frame_table``).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from tetherdyn.config import load_scenario
from tetherdyn.environment.orbit import (
    eccentric_to_true_anomaly,
    j2_secular_rates,
    kepler_orbit,
    solve_kepler,
    true_to_mean_anomaly,
)
from tetherdyn.errors import ConfigError
from tetherdyn.physics import environment
from tetherdyn.physics.layout import parameters
from tetherdyn.simulate import (
    J2_TABLE_STEP,
    Problem,
    j2_frame_table,
    j2_reference_orbit,
    reference_elements,
    simulate,
)

INCLINATION = 51.6  # deg


def _scenario(extra=(), hours=1.0, dx=2000.0):
    return load_scenario(
        "stationkeep",
        [
            "initial.length=10km",
            f"run.duration={hours * 3600.0}",
            "output.interval=60",
            'orbit.gravity="j2"',
            f"orbit.inclination_deg={INCLINATION}",
            f"numerics.dx={dx}",
            "initial.v_amplitude=1.0",
            *extra,
        ],
    )


def _env_fields(env):
    return np.array(
        [
            env.omega,
            env.gradient,
            env.along,
            env.normal,
            env.euler,
            env.gradient_rate,
            env.along_rate,
            env.normal_rate,
        ]
    )


# ---------------------------------------------------------------------------------------
# the table and the general frame's terms


def test_kepler_table_reproduces_the_eccentric_kernels_environment():
    """The general frame's table built from a Kepler orbit (e = 0.05) gives the eccentric
    kernels' environment (frame rate, gravity-gradient coefficients, Euler term and their
    rates) to the spline's interpolation error (measured 4.6e-6 of each group's largest value,
    in the first interval, where the not-a-knot end condition acts, below 4e-7 inside), and no
    out-of-plane terms."""
    sc = load_scenario(
        "stationkeep", ["orbit.eccentricity=0.05", "orbit.semi_major_axis=7e6", "run.duration=7200"]
    )
    sys = sc.dimensionless_system()
    unit = sc.system.scaling.time
    el = reference_elements(sc)
    t = np.arange(0.0, 7200.0 + 3 * J2_TABLE_STEP, J2_TABLE_STEP)
    ref = kepler_orbit(el, t)
    table = environment.frame_table(
        t / unit, ref.angular_velocity * unit, ref.gravity_gradient * unit**2
    )
    general = parameters(sys, 0.01, orbit=table)
    m0 = float(true_to_mean_anomaly(el.true_anomaly, el.eccentricity))
    a = sc.system.scaling.to_dimensionless(el.semi_major_axis, "length")
    kepler = parameters(sys, 0.01, orbit=environment.kepler_vector(sys.omega, 0.05, m0, a))
    times = np.linspace(0.0, 7200.0, 37) + 7.3
    ref_fields = np.array([_env_fields(environment.at(ts / unit, kepler)) for ts in times])
    # the scale of each group: the gradient coefficients, and their rates with the Euler term
    scale = np.max(np.abs(ref_fields), axis=0)
    scale = np.array([np.max(scale[:4])] * 4 + [np.max(scale[4:])] * 4)
    worst = 0.0
    for n, ts in enumerate(times):
        g = environment.at(ts / unit, general)
        k = environment.at(ts / unit, kepler)
        worst = max(worst, float(np.max(np.abs(_env_fields(g) - ref_fields[n]) / scale)))
        assert g.omega_x == 0.0 and g.omega_y == 0.0 and g.s_xz == 0.0 and g.s_yz == 0.0
        r, v = (1e-2, -2e-2, 3e-3), (1e-3, 2e-3, -1e-3)
        ag = np.array(environment.add_acceleration(g, r, v, 1, (0.0, 0.0, 0.0)))
        ak = np.array(environment.add_acceleration(k, r, v, 1, (0.0, 0.0, 0.0)))
        assert np.max(np.abs(ag - ak)) < 1e-6 * np.linalg.norm(ak)
    assert worst < 1e-5, worst


def _j2_parameters(inclination=INCLINATION, hours=2.0):
    sc = _scenario([f"orbit.inclination_deg={inclination}"], hours=hours)
    pb = Problem.from_scenario(sc)
    return sc, pb.parameters


def test_general_frame_terms_jacobian_coriolis_solve_potential_and_power():
    """On the inclined J2 frame: the Jacobian of the environment's acceleration (Coriolis
    included) against finite differences; the implicit Coriolis half kick solves
    v - (dt/2) C v = b; the potential is -(1/2) rho^T S rho with S rho the conservative part
    of the acceleration; the frame power is -v.(omega' x rho) - (1/2) rho^T S' rho with omega'
    and S' the time derivatives of the tabulated omega and S (finite differences in t)."""
    sc, prm = _j2_parameters()
    unit = sc.system.scaling.time
    t = 1234.5 / unit
    env = environment.at(t, prm)
    assert abs(env.omega_x) > 1e-4 * env.omega  # the J2 frame turns about the local vertical
    r = np.array([0.05, -0.02, 0.01])
    v = np.array([1e-3, -2e-3, 5e-4])
    zero = (0.0, 0.0, 0.0)

    def acc(rr, vv):
        a = environment.add_acceleration(env, tuple(rr), tuple(vv), 1, zero)
        return np.array(a) + np.array(environment.coriolis(env, tuple(vv)))

    jr, jv = environment.jacobian(env, tuple(r), tuple(v), 1)
    h = 1e-6
    fd_r = np.column_stack([(acc(r + h * e, v) - acc(r - h * e, v)) / (2 * h) for e in np.eye(3)])
    fd_v = np.column_stack([(acc(r, v + h * e) - acc(r, v - h * e)) / (2 * h) for e in np.eye(3)])
    assert np.allclose(np.array(jr).reshape(3, 3), fd_r, rtol=1e-7, atol=1e-12)
    assert np.allclose(np.array(jv).reshape(3, 3), fd_v, rtol=1e-7, atol=1e-12)
    # the implicit Coriolis half kick
    half = 0.3
    b = (0.3, -0.7, 0.2)
    sol = np.array(environment.coriolis_solve(env, half, b))
    resid = sol - half * np.array(environment.coriolis(env, tuple(sol))) - np.array(b)
    assert np.max(np.abs(resid)) < 1e-15
    # potential and its gradient
    x = env.offset + r[0]
    rho = np.array([x, r[1], r[2]])
    s_mat = np.array(
        [
            [env.gradient, env.s_xy, env.s_xz],
            [env.s_xy, env.along, env.s_yz],
            [env.s_xz, env.s_yz, -env.normal],
        ]
    )
    acc_pot = environment.potential_accumulate(env, tuple(r), 1, 2.0, environment.POTENTIAL_ZERO)
    assert environment.potential_energy(env, acc_pot) == pytest.approx(
        -0.5 * 2.0 * rho @ s_mat @ rho, rel=1e-13
    )
    euler = np.array([env.euler_x, env.euler_y, env.euler])
    conservative = np.array(environment.add_acceleration(env, tuple(r), tuple(v), 1, zero))
    assert np.allclose(conservative + np.cross(euler, rho), s_mat @ rho, rtol=1e-12, atol=0)
    # omega' and S' are the time derivatives of the tabulated omega and S
    dt = 1e-3
    e1, e0 = environment.at(t + dt, prm), environment.at(t - dt, prm)
    d_omega = np.array([e1.omega_x - e0.omega_x, e1.omega_y - e0.omega_y, e1.omega - e0.omega])
    assert np.allclose(euler, d_omega / (2 * dt), rtol=1e-5, atol=1e-9 * np.max(np.abs(euler)))
    d_s = (
        np.array([e1.gradient, e1.s_xy, e1.s_xz]) - np.array([e0.gradient, e0.s_xy, e0.s_xz])
    ) / (2 * dt)
    assert np.allclose(
        [env.gradient_rate, env.s_xy_rate, env.s_xz_rate], d_s, rtol=1e-5, atol=1e-6 * abs(d_s[0])
    )
    s_rate = np.array(
        [
            [env.gradient_rate, env.s_xy_rate, env.s_xz_rate],
            [env.s_xy_rate, env.along_rate, env.s_yz_rate],
            [env.s_xz_rate, env.s_yz_rate, -env.normal_rate],
        ]
    )
    power = environment.frame_power(env, tuple(r), tuple(v), 2.0)
    expected = 2.0 * (-(v @ np.cross(euler, rho)) - 0.5 * rho @ s_rate @ rho)
    assert power == pytest.approx(expected, rel=1e-12)


def test_frame_table_interpolation_error():
    """The 30 s cubic spline of the frame against the J2 orbit propagated on a 15 s grid, at
    the midpoints of the table's intervals: omega within 1e-7 of |omega|, S within 1e-7 of
    its largest entry, omega' within 1e-4 of |omega'| (measured: 2.2e-10, 1.2e-9 and 4.4e-6)."""
    sc = _scenario(hours=2.0)
    unit = sc.system.scaling.time
    table = j2_frame_table(sc)
    prm = parameters(sc.dimensionless_system(), 0.01, orbit=table)
    el = reference_elements(sc)
    from tetherdyn.environment.orbit import j2_orbit

    fine = j2_orbit(el, 7200.0, J2_TABLE_STEP / 2.0)
    mid = slice(1, None, 2)
    w_ref = fine.angular_velocity[mid] * unit
    a_ref = fine.angular_acceleration[mid] * unit**2
    g_ref = fine.gravity_gradient[mid] * unit**2
    spin = np.einsum("ni,ni->n", w_ref, w_ref)
    s_ref = g_ref + spin[:, None, None] * np.eye(3) - np.einsum("ni,nj->nij", w_ref, w_ref)
    err_w = err_s = err_a = 0.0
    for n, t in enumerate(fine.time[mid]):
        env = environment.at(t / unit, prm)
        w = np.array([env.omega_x, env.omega_y, env.omega])
        a = np.array([env.euler_x, env.euler_y, env.euler])
        s = np.array(
            [
                [env.gradient, env.s_xy, env.s_xz],
                [env.s_xy, env.along, env.s_yz],
                [env.s_xz, env.s_yz, -env.normal],
            ]
        )
        err_w = max(err_w, np.max(np.abs(w - w_ref[n])) / np.linalg.norm(w_ref[n]))
        err_a = max(err_a, np.max(np.abs(a - a_ref[n])) / np.max(np.abs(a_ref[:, 2])))
        err_s = max(err_s, np.max(np.abs(s - s_ref[n])) / np.max(np.abs(s_ref[n])))
    assert err_w < 1e-7 and err_s < 1e-7 and err_a < 1e-4, (err_w, err_s, err_a)


def _frame_turn(table, times):
    """Integrate the orientation C (rows e_X, e_Y, e_Z in inertial axes) of the tabulated
    frame, dC/dt = -[omega]_x C (omega in the frame's components), by RK4 from C = I."""

    def omega(t):
        step = table[0, environment.FRAME_TABLE_STEP]
        n = int(table[0, environment.FRAME_TABLE_INTERVALS])
        k = min(max(int(t // step), 0), n - 1)
        tau = t - k * step
        c = table[k + 1, :12].reshape(3, 4)
        return ((c[:, 0] * tau + c[:, 1]) * tau + c[:, 2]) * tau + c[:, 3]

    def rhs(t, c):
        w = omega(t)
        skew = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
        return -skew @ c

    out = [np.eye(3)]
    c = np.eye(3)
    for t0, t1 in itertools.pairwise(times):
        h = t1 - t0
        k1 = rhs(t0, c)
        k2 = rhs(t0 + h / 2, c + h / 2 * k1)
        k3 = rhs(t0 + h / 2, c + h / 2 * k2)
        k4 = rhs(t1, c + h * k3)
        c = c + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(c)
    return np.array(out), np.array([omega(t)[2] for t in times])


def test_tabulated_frame_regresses_the_node_and_turns_the_perigee_at_the_secular_rates():
    """Over 3 days of the kernels' table (e = 0.05, i = 51.6 deg, a = 7000 km), the frame
    obtained by integrating its tabulated rate omega = (omega_X, 0, omega_Z): the orbit
    normal e_Z precesses about the Earth's axis at the nodal regression rate, and the
    perigee (the maxima of omega_Z = h/R^2) advances along the orbit at the perigee rate of
    j2_secular_rates, each within 1 % (measured 0.08 % both).  The table's frame starts at
    the orbital axes of t = 0, so the node's right ascension is measured from the initial
    node line.  The perigee starts at 45 deg, where the short-period J2 shift of the radius
    minimum (about 2 delta_r sin(2 omega) / (a e), delta_r ~ J2 R_E^2 / a) is stationary in
    omega: at 30 deg it biases the fitted drift by several per cent."""
    sc = load_scenario(
        "stationkeep",
        [
            'orbit.gravity="j2"',
            f"orbit.inclination_deg={INCLINATION}",
            "orbit.eccentricity=0.05",
            "orbit.semi_major_axis=7e6",
            "orbit.argument_of_perigee_deg=45",
            f"run.duration={3 * 86400.0}",
        ],
    )
    unit = sc.system.scaling.time
    ref = j2_reference_orbit(sc)
    table = j2_frame_table(sc, ref)
    times = np.arange(0.0, 3 * 86400.0, 20.0) / unit
    frames, w_z = _frame_turn(table, times)
    # inertial axes of the run: the initial orbital frame; the Earth's axis in it
    axis = ref.rotation[0] @ np.array([0.0, 0.0, 1.0])
    normal = frames[:, 2, :]  # e_Z(t) in the initial orbital axes
    # the node line is axis x normal; its angle about the axis from the initial node line
    node = np.cross(axis, normal)
    ref_x = node[0] / np.linalg.norm(node[0])
    ref_y = np.cross(axis, ref_x)
    raan = np.unwrap(np.arctan2(node @ ref_y, node @ ref_x))
    t_si = times * unit
    raan_rate, perigee_rate, _ = j2_secular_rates(reference_elements(sc))
    fit_raan = np.polyfit(t_si, raan, 1)[0]
    assert fit_raan == pytest.approx(raan_rate, rel=0.01)
    # perigee passages: maxima of omega_Z; the argument of latitude there from e_X and the node
    peaks = np.nonzero((w_z[1:-1] > w_z[:-2]) & (w_z[1:-1] >= w_z[2:]))[0] + 1
    e_x = frames[peaks, 0, :]
    n_hat = node[peaks] / np.linalg.norm(node[peaks], axis=1)[:, None]
    in_plane = np.cross(normal[peaks], n_hat)
    u = np.arctan2(np.sum(e_x * in_plane, axis=1), np.sum(e_x * n_hat, axis=1))
    argp = np.unwrap(u)
    fit_perigee = np.polyfit(t_si[peaks], argp, 1)[0]
    assert fit_perigee == pytest.approx(perigee_rate, rel=0.01)
    assert raan_rate < 0.0 < perigee_rate


# ---------------------------------------------------------------------------------------
# runs


def _balance(result):
    h = result.series["modified_hamiltonian"]
    w = result.series["frame_work"]
    return float(np.max(np.abs(h - h[0] - w))), float(np.ptp(h))


@pytest.mark.parametrize(
    ("scheme", "dts"),
    [("explicit", (0.29, 0.145)), pytest.param("imex", (1.0, 0.5), marks=pytest.mark.slow)],
)
def test_j2_stationkeeping_energy_balance_closes_at_second_order(scheme, dts):
    """H_hat - H_hat(0) = frame_work on the inclined J2 orbit (1 h at 10 km, dx = 2 km, v
    excited), within 1e-5 of the swing of H_hat (790 J), the residual falling as dt^2.

    Measured: explicit 9.6e-5, 2.4e-5, 5.9e-6 J at dt = 0.29, 0.145, 0.0725 s (order 2.01,
    2.00); IMEX 7.1e-3, 6.1e-4, 6.3e-5 J at dt = 2, 1, 0.5 s (orders 3.5, 3.3)."""
    errors = []
    for dt in dts:
        r = simulate(_scenario([f'numerics.scheme="{scheme}"', f"numerics.dt={dt}"]))
        assert r.status == "completed", r.message
        assert r.scenario.dimensions == 3
        err, swing = _balance(r)
        assert swing > 100.0  # the frame does change H_hat
        assert np.max(np.abs(r.series["libration_out_of_plane"])) > 1e-5  # J2 lifts it
        assert err < 1e-5 * swing, (dt, err, swing)
        errors.append(err)
    order = math.log(errors[0] / errors[1]) / math.log(dts[0] / dts[1])
    if scheme == "explicit":
        assert abs(order - 2.0) < 0.3, (errors, order)
    else:  # the IMEX residual falls faster than dt^2 here (as with drag, tests/test_drag.py)
        assert order >= 1.8, (errors, order)


def test_equatorial_j2_run_stays_in_the_orbit_plane():
    """At i = 0 the J2 acceleration has no component across the orbit plane: omega_X = 0,
    the gradient's XZ and YZ entries vanish, and the 3-D J2 run stays planar exactly; the J2
    terms do act in the plane (the libration differs from the central circular orbit's)."""
    sc = _scenario(["orbit.inclination_deg=0"])
    pb = Problem.from_scenario(sc)
    for t in np.linspace(0.0, 3600.0, 7) / sc.system.scaling.time:
        env = environment.at(t, pb.parameters)
        assert env.omega_x == 0.0 and env.s_xz == 0.0 and env.s_yz == 0.0
    r = simulate(sc)
    assert r.status == "completed"
    assert np.all(r.series["libration_out_of_plane"] == 0.0)
    assert np.all(r.series["w_probe"] == 0.0)
    central = simulate(
        load_scenario(
            "stationkeep",
            [
                "initial.length=10km",
                "run.duration=3600",
                "output.interval=60",
                "numerics.dx=2000",
                "initial.v_amplitude=1.0",
            ],
        )
    )
    diff = np.max(np.abs(r.series["libration"] - central.series["libration"]))
    assert diff > 1e-3 * np.max(np.abs(central.series["libration"]))


def test_j2_refusals():
    """A planar J2 run is refused with one ConfigError naming the key (drag and the
    electrodynamic force on the J2 frame: tests/test_orbit_forces.py)."""
    with pytest.raises(ConfigError, match=r"numerics\.dimensions"):
        _scenario(['numerics.dimensions="2"'])


# ---------------------------------------------------------------------------------------
# the true_anomaly series


def test_true_anomaly_series():
    """Circular: orbit.true_anomaly_deg + Omega t; eccentric: Kepler's solution, unwrapped
    past 2 pi; J2: nu(0) plus the frame's turn about its normal, which is the advance of the
    propagated orbit's argument of latitude u plus cos(i) times the node's regression
    (u' = omega_Z - RAAN' cos i): within 1e-4 rad over 2 h (the node term is 1e-2 rad)."""
    common = ["initial.length=10km", "run.duration=7200", "output.interval=300", "numerics.dx=2000"]
    circ = simulate(load_scenario("stationkeep", [*common, "orbit.true_anomaly_deg=300"]))
    t = circ.time
    nu = circ.series["true_anomaly"]
    assert np.allclose(nu, math.radians(300) + 1.18e-3 * t, rtol=1e-14)
    assert nu[-1] > 2 * math.pi  # unwrapped
    ecc = simulate(
        load_scenario(
            "stationkeep",
            [*common, "orbit.eccentricity=0.05", "orbit.semi_major_axis=7e6"],
        )
    )
    expected = eccentric_to_true_anomaly(solve_kepler(1.18e-3 * ecc.time, 0.05), 0.05)
    assert np.allclose(ecc.series["true_anomaly"], expected, rtol=0, atol=1e-12)
    sc = load_scenario("stationkeep", [*common, 'orbit.gravity="j2"', "orbit.inclination_deg=30"])
    j2 = simulate(sc)
    ref = j2_reference_orbit(sc)
    osc = ref.osculating()
    u_at = np.interp(j2.time, ref.time, np.unwrap(osc.argument_of_latitude))
    node = np.interp(j2.time, ref.time, osc.raan)
    inc = np.interp(j2.time, ref.time, osc.inclination)
    turn = (u_at - u_at[0]) + np.cos(inc) * (node - node[0])
    assert j2.series["true_anomaly"][0] == 0.0
    assert np.max(np.abs(j2.series["true_anomaly"] - turn)) < 1e-4
    assert np.max(np.abs(node - node[0])) > 5e-3  # the node term is resolved


def test_general_kernels_fly_a_kepler_table_as_the_eccentric_kernels(monkeypatch):
    """The whole 3-D run on the general frame's path (a Kepler orbit, e = 0.05, tabulated as
    for J2) against the eccentric kernels' run of the same orbit: libration, out-of-plane
    angle (started at 1 deg) and frame_work agree to the table's interpolation error
    (measured 1.9e-9, 7.7e-10 and 1.7e-9 of their largest values)."""
    import tetherdyn.simulate as sim

    extra = [
        "initial.length=10km",
        "run.duration=3600",
        "output.interval=60",
        "numerics.dx=2000",
        "orbit.eccentricity=0.05",
        "orbit.semi_major_axis=7e6",
        "orbit.true_anomaly_deg=40",
        "initial.out_of_plane_deg=1",
        "initial.v_amplitude=1.0",
    ]
    sc = load_scenario("stationkeep", extra)
    ecc = simulate(sc)
    unit = sc.system.scaling.time
    t = np.arange(0.0, 3600.0 + 3 * J2_TABLE_STEP, J2_TABLE_STEP)
    ref = kepler_orbit(reference_elements(sc), t)
    table = environment.frame_table(
        t / unit, ref.angular_velocity * unit, ref.gravity_gradient * unit**2
    )
    monkeypatch.setattr(sim, "reference_orbit", lambda _sc, _sys: table)
    gen = simulate(sc)
    assert gen.status == ecc.status == "completed"
    for name in ("libration", "libration_out_of_plane"):
        a, b = gen.series[name], ecc.series[name]
        assert np.max(np.abs(a - b)) < 1e-7 * np.max(np.abs(b)), name
        assert np.max(np.abs(a - b)) > 0.0  # two different code paths ran
    w_gen, w_ecc = gen.series["frame_work"], ecc.series["frame_work"]
    assert np.max(np.abs(w_gen - w_ecc)) < 1e-7 * np.max(np.abs(w_ecc))


def test_downward_j2_run_mirrors_the_upward_one_across_the_orbit_plane():
    """``system.deployment_direction = "down"`` turns the kernels' axes by pi about Z, so
    omega_X, omega_Y, S_XZ, S_YZ change sign.  The linear relative equations are invariant
    under rho -> -rho, so the downward run in its axes is the upward run reflected in the
    orbit plane: the same libration, phi and w of opposite sign (measured: equal to the bit,
    the sign changes being exact in floating point)."""
    up = simulate(_scenario())
    down = simulate(_scenario(['system.deployment_direction="down"']))
    assert np.max(np.abs(up.series["libration_out_of_plane"])) > 1e-5
    scale = np.max(np.abs(up.series["libration"]))
    assert np.max(np.abs(down.series["libration"] - up.series["libration"])) < 1e-12 * scale
    phi_up, phi_down = up.series["libration_out_of_plane"], down.series["libration_out_of_plane"]
    assert np.max(np.abs(phi_down + phi_up)) < 1e-12 * np.max(np.abs(phi_up))
    assert np.max(np.abs(down.series["w_probe"] + up.series["w_probe"])) < 1e-12 * np.max(
        np.abs(up.series["w_probe"])
    )


def test_j2_energy_balance_while_deploying():
    """With the reel paying out at 10 m/s for 600 s from 10 km (dx = 250 m, 3-D), on the J2
    orbit at 51.6 deg: H_hat(t) - H_hat(0) + reel_work - energy_inflow = frame_work within
    1e-5 of |reel_work| (1.35e5 J; the frame's work is 162 J of it), and within 1e-6 of it
    of the same run's residual on the circular orbit (the moving boundary's own).

    Measured: 0.6946 J on J2, 0.6934 J circular; difference 1.3e-3 J (1e-8 of the scale)."""

    def residual(extra):
        sc = load_scenario(
            "deploy",
            [
                "numerics.dx=250",
                "run.duration=600",
                'control.law="prescribed_rate"',
                "control.rate=10",
                "initial.length_rate=10",
                "initial.libration_deg=5",
                'numerics.dimensions="3"',
                *extra,
            ],
        )
        r = simulate(sc)
        assert r.status == "completed", r.message
        s = r.series
        h = s["modified_hamiltonian"]
        return (h - h[0]) + s["reel_work"] - s["energy_inflow"] - s["frame_work"], s

    j2, s = residual(['orbit.gravity="j2"', f"orbit.inclination_deg={INCLINATION}"])
    circ, _ = residual([])
    scale = abs(s["reel_work"][-1])
    assert abs(s["frame_work"][-1]) > 1e-4 * scale  # work the balance has to account for
    assert np.max(np.abs(j2)) <= 1e-5 * scale, np.max(np.abs(j2)) / scale
    assert np.max(np.abs(j2 - circ)) <= 1e-6 * scale, np.max(np.abs(j2 - circ)) / scale
