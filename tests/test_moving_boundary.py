"""The moving reel-out boundary: energy balance and measured order of accuracy.

Problem: a kinematic reel (``control.law = prescribed_rate``, l' constant from t = 0, the
same as ``initial.length_rate``), deploying from 20 km or retrieving from 40 km for
30 min, from a smooth perturbed start (libration a few deg, a small v = A sin(pi x / l),
u = 1.05 u_e or u_e).  Nodes are deployed/wound every dx / |l'| (25 s at 250 m, 10 m/s).

(a) Energy balance.  For a kinematic reel the deployed system obeys
``H_hat(t) - H_hat(0) = -reel_work + energy_inflow`` (series ``modified_hamiltonian``,
``reel_work`` = int T_reel l' dt, ``energy_inflow`` = int l'(l'^2/2 - 3/2 Omega^2 (d cos a)^2)
dt).  The residual has two parts (measured, docs/validation_deploy_retrieve.md):

* a discretization part that converges at second order in dx (fixed Courant number);
* a dx-independent floor of relative size (l'/c)^2 ~ 2e-6 at 10 m/s: the kinetic-energy
  jump l'^3 eps_O of material leaving the drum at l' and moving at l'(1 + eps) once
  deployed (docs/model.md, correction E12), which ``energy_inflow`` leaves out.  Richardson-extrapolated to
  dx -> 0 the residual is 0.99 int l'^3 eps dt (retrieval) and 0.49 int l'^3 eps dt
  (deployment: a deployed node is given the velocity of the drum material, l' instead of
  l'(1 + eps), along the segment).  At 10 m/s and dx <= 250 m the floor is reached, so the
  residual stops decreasing there; at 5 m/s the floor is 4x lower and the residual
  decreases over the whole range 1000 -> 125 m.

(b) Order of accuracy with the boundary moving, every registered scheme.

* Space (dx = 1000 ... 125 m, dt = 0.0365 s * dx / 250 m, i.e. the paper's Courant number
  0.99737 for every mesh, output times common to all runs): libration and u at the
  subsatellite converge at order 2 (measured 2.08 and 2.13, both schemes).  v at the 5 km
  probe converges at ~5/3 (measured 1.71-1.82 RMS): the constant-rate start makes the
  Coriolis load 2 Omega l' appear at t = 0 on a straight tether pinned at O, a jump in
  v_tt that travels along the tether, and 5/3 is the L2 rate of a second-order scheme for
  such data.  With a C^3 ramp of l' from rest (checked with a kernel copy outside the
  package) v converges at 2.0; changing the deployment rule (tangent instead of chord
  direction, l'(1 + eps), quadratic interpolation as the paper's Eq. 18) leaves 1.75.
* Time (dx = 250 m fixed, dt halved): order 2 with the reel at rest.  With the boundary
  moving, two first-order mechanisms were isolated: (1) the node appears at the first step
  end after h crosses (2 + eta) dx, so the event time is quantized to the step (both
  schemes); (2) the explicit scheme used to deploy the node between the drift and the
  second half kick, so the kick pair around the event integrated the jump of node m's
  acceleration (its mass drops from (dx + h)/2 to dx) with an O(dt) local error.  Together
  they gave order ~1.2 (v at 5 km: explicit 1.21, imex 1.16).  Both schemes now apply the
  event after the whole step and give the nodes next to it the velocity they would have
  gained on the new mesh since the crossing, ``tau (a_new - a_old)``, with ``a_old`` of a
  new node the exact acceleration of its material point on the old segment
  (``numerics.boundary.node_event`` / ``correct_event``): deploying at 10 m/s, v is order
  2.13 (explicit) and 2.18 (imex), u 1.85 and 1.86.  The libration error is at round-off in
  both schemes once the imex step takes node m's mass (dx + h)/2 at the step's end (the
  trapezoidal rule for a = F/m(t); holding the start mass through the step was first order:
  1.4e-9 rad at dt = 0.025 s, converging at ~1.3 against its dt/16 reference).  Splitting
  the step at the crossing gives the explicit scheme the same errors but diverges at the
  paper's Courant number (two kick-drift-kick maps of different steps near the stability
  limit).  Not fixed: winding (retrieval 40 km at -10 m/s, explicit: v at 5 km first order,
  errors 1.3e-4 .. 3.3e-5 m for dt = 0.0125 .. 0.003125 s, not changed by the matching
  correction of the merged node, which brings u to 1.99; mechanism not isolated).  The
  first-order coefficients scale with dx, so along the paper's refinement path (dt
  proportional to dx) the error is O(dx^2) and the space-time order is 2; at dt = 0.025 s
  the time error is <= 2 % of the space error.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tetherdyn.config import PAPER_COURANT, load_scenario
from tetherdyn.numerics.mesh import ACTIVATION_HYSTERESIS
from tetherdyn.numerics.schemes import SCHEMES
from tetherdyn.simulate import Result, simulate

SCHEME_NAMES = sorted(SCHEMES)
COURANT = PAPER_COURANT  # the paper's dt = 0.0365 s at dx = 250 m
ORDER_TOL = 0.3

_CACHE: dict[str, Result] = {}


def _run(source: str, overrides: dict[str, object]) -> Result:
    key = repr((source, sorted(overrides.items())))
    if key not in _CACHE:
        result = simulate(load_scenario(source, [f"{k}={v}" for k, v in overrides.items()]))
        assert result.status == "completed", result.message
        _CACHE[key] = result
    return _CACHE[key]


def _fit(steps, values) -> float:
    """Least-squares slope of log(values) against log(steps)."""
    values = np.asarray(values, dtype=float)
    assert np.all(values > 0), values
    return float(np.polyfit(np.log(np.asarray(steps, dtype=float)), np.log(values), 1)[0])


def _sup(a) -> float:
    return float(np.max(np.abs(a)))


def _rms(a) -> float:
    return float(np.sqrt(np.mean(np.square(a))))


# --------------------------------------------------------------------------------------
# (a) energy balance
# --------------------------------------------------------------------------------------

# (scenario file, initial length m, reel rate m/s)
BALANCE_CASES = [
    ("deploy", 20e3, 10.0),
    ("retrieve", 40e3, -10.0),
    ("deploy", 20e3, 5.0),
    ("retrieve", 40e3, -5.0),
]
BALANCE_DX = [1000.0, 500.0, 250.0, 125.0]


def _balance_run(source: str, length: float, rate: float, dx: float) -> Result:
    return _run(
        source,
        {
            "control.law": '"prescribed_rate"',
            "control.rate": rate,
            "initial.length_rate": rate,
            "initial.length": length,
            "initial.libration_deg": 5.0,
            "initial.v_amplitude": 10.0,
            "initial.u_factor": 1.05,
            "run.duration": 1800.0,
            "numerics.dx": dx,
            "numerics.courant": COURANT,
        },
    )


def _residual(r: Result) -> tuple[np.ndarray, float]:
    """(H_hat - H_hat(0) + reel_work - energy_inflow at every output time, |reel_work(T)|)."""
    s = r.series
    h = s["modified_hamiltonian"]
    res = (h - h[0]) + s["reel_work"] - s["energy_inflow"]
    return res, abs(float(s["reel_work"][-1]))


def _kinetic_jump_relative(r: Result) -> float:
    """int l'^3 eps_O dt / |reel_work| = (l'/c)^2 for a constant rate (correction E12).

    reel_work = int q_l l' dt with q_l = eps_O + O(eps^2), so int l'^3 eps_O dt =
    (l'/c)^2 reel_work to relative O(eps) (2.1e-6 at 10 m/s, 5.4e-7 at 5 m/s).
    """
    sc = r.scenario
    return (sc.control.rate / sc.system.wave_speed) ** 2 * float(np.sign(r.series["reel_work"][-1]))


@pytest.mark.parametrize(("source", "length", "rate"), BALANCE_CASES)
def test_energy_balance_at_every_output_time(source, length, rate):
    """H_hat(t) - H_hat(0) = -reel_work + energy_inflow, to 1e-5 of |reel_work| (250 m).

    Measured max_t |residual| / |reel_work(T)| at 250 m: 1.05e-6 (deploy 10 m/s),
    1.05e-6 (retrieve 10 m/s), 2.4e-6 (deploy 5 m/s), 0.87e-6 (retrieve 5 m/s).
    """
    r = _balance_run(source, length, rate, 250.0)
    # the reel really moved: 30 min at |l'| m/s, nodes deployed or wound
    travel = abs(rate) * (r.time[-1] - r.time[0])
    assert abs(r.series["length"][-1] - length) == pytest.approx(travel, rel=1e-9)
    moved = r.attrs["node_activations"] if rate > 0 else r.attrs["node_deactivations"]
    assert moved >= abs(rate) * 1800.0 / 250.0 - 1
    res, work = _residual(r)
    assert np.all(np.isfinite(res))
    assert np.max(np.abs(res)) <= 1e-5 * work, np.max(np.abs(res)) / work


@pytest.mark.parametrize(("source", "length", "rate"), [c for c in BALANCE_CASES if abs(c[2]) == 5])
def test_energy_residual_decreases_with_dx_at_5_m_per_s(source, length, rate):
    """At 5 m/s the floor (~5e-7) is below the discretization part down to 125 m."""
    rel = []
    for dx in BALANCE_DX:
        res, work = _residual(_balance_run(source, length, rate, dx))
        rel.append(np.max(np.abs(res)) / work)
    assert all(a > b for a, b in itertools.pairwise(rel)), rel


@pytest.mark.parametrize(("source", "length", "rate"), BALANCE_CASES)
def test_energy_residual_is_second_order_plus_the_kinetic_jump_floor(source, length, rate):
    """residual(dx) = floor + C dx^2: successive differences shrink ~4x, floor ~ int l'^3 eps dt.

    Signed final residuals r(dx) / |reel_work|; the differences r(dx) - r(dx/2) over
    dx = 1000, 500, 250, 125 m shrink by 3.8-5.0x (measured 4.52, 4.10 / 3.78, 4.08 /
    5.01, 4.30 / 3.85, 3.78), and the Richardson limit r(125) + (r(125) - r(250)) / 3 has
    the sign of, and at most 1.2x the size of, J = int l'^3 eps_O dt / |reel_work| (the
    kinetic-energy jump of correction E12): measured limit / J = 0.45, 0.95, 0.33, 0.85.
    """
    finals = []
    for dx in BALANCE_DX:
        r = _balance_run(source, length, rate, dx)
        res, work = _residual(r)
        finals.append(res[-1] / work)
    jump = _kinetic_jump_relative(r)
    diffs = [a - b for a, b in itertools.pairwise(finals)]
    ratios = [abs(a / b) for a, b in itertools.pairwise(diffs)]
    assert all(2.8 <= q <= 6.0 for q in ratios), (finals, ratios)
    limit = finals[-1] + (finals[-1] - finals[-2]) / 3.0
    assert np.sign(limit) == np.sign(jump), (limit, jump)
    assert abs(limit) <= 1.2 * abs(jump), (limit, jump)


@pytest.mark.parametrize(("source", "length", "rate"), BALANCE_CASES[:2])
@pytest.mark.parametrize("dx", BALANCE_DX)
def test_reel_out_segment_stays_between_the_activation_thresholds(source, length, rate, dx):
    """h = l - m dx in [(1 - eta) dx, (2 + eta) dx] at every output (mesh rule; docs/model.md, pitfall P5)."""
    r = _balance_run(source, length, rate, dx)
    m = r.series["deployed_nodes"] - 1
    h = r.series["length"] - m * dx
    eta = ACTIVATION_HYSTERESIS
    assert np.all(h >= (1.0 - eta) * dx * (1 - 1e-9)), h.min() / dx
    assert np.all(h <= (2.0 + eta) * dx * (1 + 1e-9)), h.max() / dx


# --------------------------------------------------------------------------------------
# (b) order of accuracy with the boundary moving
# --------------------------------------------------------------------------------------

ORDER_DX = [1000.0, 500.0, 250.0, 125.0]
OUT_INTERVAL = 60 * 0.146  # a whole number of steps on every mesh (dt = 0.146 s at 1000 m)
OUT_COUNT = 205  # 1795.8 s


def _order_run(scheme: str, dx: float, dt: float, rate: float = 10.0) -> Result:
    return _run(
        "deploy",
        {
            "control.law": '"prescribed_rate"',
            "control.rate": rate,
            "initial.length_rate": rate,
            "initial.length": 20e3,
            "initial.libration_deg": 3.0,
            "initial.v_amplitude": 5.0,
            "initial.u_factor": 1.05,
            "numerics.scheme": f'"{scheme}"',
            "numerics.dx": dx,
            "numerics.dt": dt,
            "run.duration": OUT_COUNT * OUT_INTERVAL,
            "output.interval": OUT_INTERVAL,
            "output.snapshot_interval": OUT_COUNT * OUT_INTERVAL,
        },
    )


def _space_runs(scheme: str) -> list[Result]:
    runs = [_order_run(scheme, dx, 0.0365 * dx / 250.0) for dx in ORDER_DX]
    for r in runs:
        np.testing.assert_allclose(r.time, runs[0].time, rtol=0, atol=1e-6)
        assert r.scenario.courant == pytest.approx(COURANT, rel=1e-9)
    return runs


def _space_order(runs: list[Result], key: str, norm) -> float:
    diffs = [norm(a.series[key] - b.series[key]) for a, b in itertools.pairwise(runs)]
    return _fit(ORDER_DX[:-1], diffs)


@pytest.mark.parametrize("key", ["libration", "u_subsatellite"])
@pytest.mark.parametrize("name", SCHEME_NAMES)
def test_order_in_space_with_the_boundary_moving(name, key):
    """Fixed Courant number, dx 1000 -> 125 m: order 2 (measured 2.08 libration, 2.13 u)."""
    runs = _space_runs(name)
    declared = SCHEMES[name].order_space
    for norm in (_sup, _rms):
        order = _space_order(runs, key, norm)
        assert abs(order - declared) <= ORDER_TOL, (name, key, norm.__name__, order)


@pytest.mark.parametrize("name", SCHEME_NAMES)
def test_transverse_probe_converges_at_the_rate_of_the_impulsive_start(name):
    """v at 5 km converges, at 5/3 rather than 2 (measured RMS 1.80; see module docstring).

    Band 1.45-2.3: above the 5/3 of a jump in v_tt (the constant-rate start) minus the
    usual 0.2 scatter, and not above the scheme's order.
    """
    runs = _space_runs(name)
    order = _space_order(runs, "v_probe", _rms)
    assert 1.45 <= order <= SCHEMES[name].order_space + ORDER_TOL, order


TIME_DX = 250.0
TIME_DT = [0.025 / 2**k for k in range(4)]  # Courant 0.68 ... 0.085
TIME_REF = 0.025 / 16
TIME_INTERVAL = 18.0  # 720 steps of 0.025 s
TIME_DURATION = 1800.0


def _time_run(scheme: str, dt: float, rate: float) -> Result:
    return _run(
        "deploy",
        {
            "control.law": '"prescribed_rate"',
            "control.rate": rate,
            "initial.length_rate": rate,
            "initial.length": 20e3,
            "initial.libration_deg": 3.0,
            "initial.v_amplitude": 5.0,
            "initial.u_factor": 1.05,
            "numerics.scheme": f'"{scheme}"',
            "numerics.dx": TIME_DX,
            "numerics.dt": dt,
            "run.duration": TIME_DURATION,
            "output.interval": TIME_INTERVAL,
            "output.snapshot_interval": TIME_DURATION,
        },
    )


def _time_orders(scheme: str, rate: float, keys) -> dict[str, float]:
    ref = _time_run(scheme, TIME_REF, rate)
    orders = {}
    for key in keys:
        errors = []
        for dt in TIME_DT:
            r = _time_run(scheme, dt, rate)
            np.testing.assert_allclose(r.time, ref.time, rtol=0, atol=1e-6)
            errors.append(_rms(r.series[key] - ref.series[key]))
        orders[key] = _fit(TIME_DT, errors)
    return orders


@pytest.mark.parametrize("name", SCHEME_NAMES)
def test_order_in_time_with_the_reel_at_rest(name):
    """Kinematic reel with l' = 0 (same code path, no boundary motion): order 2.

    Measured: u 2.13, v 2.13 (both schemes).  The libration error is at round-off here
    for explicit (~1e-11 rad, fitted 1.35; imex 2.13) and is not used.
    """
    orders = _time_orders(name, 0.0, ["u_subsatellite", "v_probe"])
    for key, order in orders.items():
        assert abs(order - SCHEMES[name].order_time) <= ORDER_TOL, (name, key, orders)


@pytest.mark.parametrize("name", SCHEME_NAMES)
def test_order_in_time_with_the_boundary_moving(name):
    """l' = 10 m/s, 72 node deployments in 30 min: order 2 in time at fixed dx = 250 m.

    Measured, events corrected to their crossing time (``boundary.correct_event``):
    explicit v(5 km) 2.13, u 1.85 (errors 9.0e-5 .. 1.1e-6 m and 9.4e-6 .. 1.8e-7 m);
    imex v 2.18, u 1.86 (1.7e-4 .. 1.8e-6 m, 1.9e-5 .. 3.9e-7 m).  Events taken at the
    step's end without the correction: v 1.21 (explicit), 1.16 (imex).
    """
    orders = _time_orders(name, 10.0, ["v_probe", "u_subsatellite"])
    for key, order in orders.items():
        assert abs(order - SCHEMES[name].order_time) <= ORDER_TOL, (name, key, orders)


#: The libration's time error with the boundary moving is at round-off in both schemes, with
#: the bound (rad) it stays under: no order to fit.  Measured RMS errors against dt/16 for
#: dt = 0.025/2^k s: explicit 3.4e-11 .. 5e-12 rad; imex 5.8e-11, 1.3e-11, 7.3e-12,
#: 6.6e-12 rad (order 2 down to the floor).  Before the imex step took node m's mass at the
#: step's end (``numerics.imex``: the trapezoidal rule for a = F/m(t)), it held the start
#: mass through the step, a first-order error: 1.4e-9, 6.6e-10, 2.8e-10, 9.7e-11 rad.
LIBRATION_AT_ROUND_OFF = {"explicit": 1e-10, "imex": 1e-10}


@pytest.mark.parametrize("name", SCHEME_NAMES)
def test_libration_time_error_with_the_boundary_moving(name):
    """The libration's time error: second order, or at round-off (explicit: 3.4e-11 ..
    5e-12 rad, against 3.7e-10 .. 2.8e-11 rad with the events taken mid-step; imex: see
    ``LIBRATION_AT_ROUND_OFF``)."""
    ref = _time_run(name, TIME_REF, 10.0)
    errors = [
        _rms(_time_run(name, dt, 10.0).series["libration"] - ref.series["libration"])
        for dt in TIME_DT
    ]
    if name in LIBRATION_AT_ROUND_OFF:  # no order to measure: the error is round-off
        assert max(errors) < LIBRATION_AT_ROUND_OFF[name], errors
        return
    order = _fit(TIME_DT, errors)
    assert abs(order - SCHEMES[name].order_time) <= ORDER_TOL, (errors, order)


@pytest.mark.parametrize("name", SCHEME_NAMES)
def test_time_error_at_the_paper_step_is_small_against_the_space_error(name):
    """At dx = 250 m the first-order time error does not matter: < 5 % of the space error.

    Time error: dt = 0.025 s against dt/16; space error: the 250 m run against the 125 m
    run at the paper's Courant number (RMS over the outputs).  Measured ratios, explicit:
    libration 7e-4, u 0.010, v 0.0016; imex: 0.0029, 0.021, 0.0085.
    """
    ref = _time_run(name, TIME_REF, 10.0)
    coarse = _time_run(name, TIME_DT[0], 10.0)
    space = _space_runs(name)
    r250, r125 = space[ORDER_DX.index(250.0)], space[ORDER_DX.index(125.0)]
    for key in ("libration", "u_subsatellite", "v_probe"):
        e_time = _rms(coarse.series[key] - ref.series[key])
        e_space = _rms(r250.series[key] - r125.series[key])
        assert e_time <= 0.05 * e_space, (key, e_time, e_space)
