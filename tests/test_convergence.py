"""Measured order of accuracy in time and in space, for every registered scheme.

Problem: stationkeeping at l = 10 km from the smooth perturbed start of the
``stationkeep`` scenario (libration 5 deg, v = 10 m sin(pi x / l), u = 1.05 u_e, at rest;
u_e the discrete equilibrium on each mesh, itself O(dx^2) from Eq. 6), over ~300 s.

Compared quantities: the subsatellite's u (node 0 is the subsatellite on every mesh, the
same material point), the libration angle and the transverse displacement at the 5 km
probe (a node on every mesh used), as time series at common output times.  Norms are
taken over the time series (max and RMS over t), not at one instant: the error is an
oscillation whose phase drifts, and a single-instant difference can sit near one of its
zero crossings.  Measured: single-instant "orders" of u scatter between -3 and 8.7 where
the norms over t give 1.9-2.1; even the libration at t = 300 s gives successive ratios 2.0,
2.3, -0.2 (its dx^2 error term nearly vanishes at that instant: the differences there are
50 times smaller than their maxima over t), while its norms over t give 2.00.

Time: dx = 250 m fixed, Courant 0.8, 0.4, 0.2, 0.1 (dt halved each time) against a
reference at Courant 0.025; every run takes a whole number of steps to the same end time.
The libration is left out here: its time error is ~1e-11 rad (1e-10 relative), at the
round-off floor of runs of ~1e6 steps (its last ratio moves with round-off-level changes
of the initial state); its space error (1e-7-1e-10 rad) is well above it.

Space: dx = 250, 125, 62.5, 31.25, 15.625 m at a fixed Courant number (dt halves with dx,
so this is the order of the full scheme along the refinement path), Richardson style:
the slope of log |f(dx) - f(dx/2)| against log dx is the order p when f(dx) = f + C dx^p,
with no reference solution needed.

Why ~300 s and not coarser meshes: u at the subsatellite carries the first longitudinal
tether mode (~2.2 rad/s).  Its numerical phase error grows linearly in time; while it is
not small (coarse dx, large dt, long runs) the differences saturate and the measured
ratios are pre-asymptotic.  Measured at 600 s: explicit at Courant 0.8 with dx = 1000 m
gives successive ratios 1.66, 1.85, 2.01; imex (trapezoidal: its phase lag adds to the
spatial dispersion instead of cancelling it) gives 1.38, 1.33, 1.91, 1.99 from dx = 500 m
and a first time ratio of 1.43.  Both reach 2 on refinement; see docs/validation_equilibrium_energy.md.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from conftest import exact_timing, fitted_order, scenario, wave_speed
from tetherdyn.numerics.schemes import SCHEMES

LENGTH = "10km"
DURATION = 300.0  # s (approximately: a whole number of output intervals)
TOL = 0.3  # |measured - declared order|
SCHEME_NAMES = sorted(SCHEMES)


def _sup(a: np.ndarray) -> float:
    return float(np.max(np.abs(a)))


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(a))))


def _courant_scale(name: str) -> float:
    """Courant numbers are quoted for a limit of 1; scale them into a smaller limit."""
    return min(1.0, SCHEMES[name].stability_limit)


def _series(
    run, name: str, dx: float, dt: float, steps_per_output: int, outputs: int, length=LENGTH
):
    r = run(
        {
            "initial.length": length,
            "numerics.scheme": name,
            "numerics.dx": dx,
            **exact_timing(dt, steps_per_output, outputs),
        }
    )
    assert r.attrs["steps"] == steps_per_output * outputs
    s = r.series
    return r.time, {
        "u_subsatellite": s["u_subsatellite"],
        "libration": s["libration"],
        "v_probe": s["v_probe"],
    }


@pytest.mark.parametrize("name", SCHEME_NAMES)
def test_order_in_time(run, name):
    scheme = SCHEMES[name]
    dx = 250.0
    courants = [0.8, 0.4, 0.2, 0.1]
    ref_factor = 32  # Courant 0.025
    dt0 = courants[0] * _courant_scale(name) * dx / wave_speed()
    steps0 = round(2.0 / dt0)  # output every ~2 s
    outputs = round(DURATION / (steps0 * dt0))
    runs = [
        _series(run, name, dx, dt0 / 2**k, steps0 * 2**k, outputs) for k in range(len(courants))
    ]
    t_ref, ref = _series(run, name, dx, dt0 / ref_factor, steps0 * ref_factor, outputs)
    for t, _ in runs:
        # the same output times (up to the round-off of the summed clock, ~1e-8 s)
        np.testing.assert_allclose(t, t_ref, rtol=0, atol=1e-6)
    dts = [dt0 / 2**k for k in range(len(courants))]
    orders = {}
    for key in ("u_subsatellite", "v_probe"):
        for norm in (_sup, _rms):
            errors = [norm(s[key] - ref[key]) for _, s in runs]
            orders[key, norm.__name__] = fitted_order(dts, errors)
    # measured (docs/validation_equilibrium_energy.md): explicit 2.00-2.05, imex 1.89-2.04
    for label, order in orders.items():
        assert abs(order - scheme.order_time) <= TOL, (label, orders)


# 10 km is a multiple of every dx (uniform mesh, h = dx); at 10.3 km the segment next to
# the reel-out point is longer, h / dx = 1.2, 1.4, 1.8, 1.6, 1.2 on the five meshes.
@pytest.mark.parametrize(
    ("length", "courant"), [("10km", 0.8), ("10km", 0.9973698745534), ("10.3km", 0.8)]
)
@pytest.mark.parametrize("name", SCHEME_NAMES)
def test_order_in_space(run, name, length, courant):
    scheme = SCHEMES[name]
    dxs = [250.0, 125.0, 62.5, 31.25, 15.625]
    dt0 = courant * _courant_scale(name) * dxs[0] / wave_speed()
    steps0 = max(1, round(0.5 / dt0))  # output every ~0.5 s
    outputs = round(DURATION / (steps0 * dt0))
    runs = [
        _series(run, name, dx, dt0 * dx / dxs[0], steps0 * round(dxs[0] / dx), outputs, length)
        for dx in dxs
    ]
    t0 = runs[0][0]
    for t, _ in runs:
        np.testing.assert_allclose(t, t0, rtol=0, atol=1e-6)
    orders = {}
    for key in ("u_subsatellite", "libration", "v_probe"):
        for norm in (_sup, _rms):
            diffs = [norm(a[key] - b[key]) for (_, a), (_, b) in itertools.pairwise(runs)]
            orders[key, norm.__name__] = fitted_order(dxs[:-1], diffs)
    # measured (docs/validation_equilibrium_energy.md): explicit 1.95-2.03, imex 1.90-2.03
    for label, order in orders.items():
        assert abs(order - scheme.order_space) <= TOL, (label, orders)


def test_runs_end_at_the_same_time_and_snapshot_the_end():
    """The timing helper: whole numbers of steps, common end; the last snapshot is the end."""
    c = wave_speed()
    dt0 = 0.8 * 250.0 / c
    ends = []
    for k in range(3):
        sc = scenario({"numerics.dx": 250.0, **exact_timing(dt0 / 2**k, 7 * 2**k, 11)})
        assert sc.dt == dt0 / 2**k
        ends.append(round(sc.run.duration / sc.dt) * sc.dt)
    np.testing.assert_allclose(ends, ends[0], rtol=1e-14)


def test_run_whose_duration_is_not_a_multiple_of_the_snapshot_interval(run):
    """Regression: simulate used to overflow its snapshot buffer (IndexError) here."""
    r = run({"run.duration": 605.0})  # 600 s snapshot interval, 10 s outputs
    assert r.time[-1] == pytest.approx(605.0, abs=r.scenario.dt)
    assert r.snapshot_time[0] == 0.0
    assert r.snapshot_time[-1] == pytest.approx(r.time[-1])
    assert np.all(np.isfinite(r.snapshot_time))
