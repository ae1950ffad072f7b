"""Measured order of accuracy of the out-of-plane motion, in space and in time, with the
boundary fixed and moving, for every registered scheme.

The planar counterparts are ``tests/test_convergence.py`` (fixed boundary) and
``tests/test_moving_boundary.py`` (deploying at 10 m/s); the set-ups are theirs with the
out-of-plane keys (``initial.out_of_plane_deg = 2``, ``initial.w_amplitude = 1`` m) added,
and the compared quantities are the out-of-plane libration angle phi
(``libration_out_of_plane``) and the out-of-plane displacement w at the 5 km probe
(``w_probe``), as time series at common output times (max and RMS over t).

* Fixed boundary, stationkeeping at 10 km for ~300 s.  Time: dx = 250 m, Courant 0.8 ... 0.1
  against Courant 0.025.  Space: dx = 250 ... 31.25 m at Courant 0.8, Richardson style
  (successive differences; no reference solution).
* Moving boundary, a kinematic deployment at 10 m/s from 20 km for 30 min (72 node events on
  250 m).  Space: dx = 1000 ... 125 m at the paper's Courant number.  Time: ``tests/test_3d.py``
  (explicit on 1000 m; imex on 250 m, slow).

Measured orders are in the test docstrings and in docs/validation.md.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from conftest import exact_timing, fitted_order, run_scenario, wave_speed
from tetherdyn.config import PAPER_COURANT
from tetherdyn.numerics.schemes import SCHEMES

#: the 3-D imex kernel takes ~75 s to compile cold: its cases run with the slow tests
SCHEME_NAMES = [
    pytest.param(n, marks=pytest.mark.slow) if n == "imex" else n for n in sorted(SCHEMES)
]
OOP = {"initial.out_of_plane_deg": 2.0, "initial.w_amplitude": 1.0}
KEYS = ("libration_out_of_plane", "w_probe")
TOL = 0.3  # |measured - declared order|
DURATION = 300.0  # s (approximately: a whole number of output intervals)


def _sup(a: np.ndarray) -> float:
    return float(np.max(np.abs(a)))


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(a))))


def _courant_scale(name: str) -> float:
    return min(1.0, SCHEMES[name].stability_limit)


def _fixed(run, name: str, dx: float, dt: float, steps_per_output: int, outputs: int):
    r = run(
        {
            **OOP,
            "initial.length": "10km",
            "numerics.scheme": name,
            "numerics.dx": dx,
            **exact_timing(dt, steps_per_output, outputs),
        }
    )
    assert r.attrs["steps"] == steps_per_output * outputs
    assert "libration_out_of_plane" in r.series
    return r.time, {k: r.series[k] for k in KEYS}


def _orders(runs, ref=None, steps=None):
    """Fitted orders per (key, norm): against ``ref`` when given, else of the successive
    differences (Richardson)."""
    out = {}
    for key in KEYS:
        for norm in (_sup, _rms):
            if ref is not None:
                errors = [norm(s[key] - ref[key]) for s in runs]
            else:
                errors = [norm(a[key] - b[key]) for a, b in itertools.pairwise(runs)]
            out[key, norm.__name__] = (fitted_order(steps[: len(errors)], errors), errors)
    return out


@pytest.mark.parametrize("name", SCHEME_NAMES)
def test_out_of_plane_order_in_time_with_the_boundary_fixed(run, name):
    """phi and w: order 2 in dt.  Measured (sup, RMS): explicit phi 2.01, 2.03 (errors
    4.9e-12 .. 7.5e-14 rad), w 2.00, 2.02 (5.1e-7 .. 7.9e-9 m); imex phi 1.97, 1.95, w 1.89,
    1.99."""
    dx = 250.0
    dt0 = 0.8 * _courant_scale(name) * dx / wave_speed()
    steps0 = round(2.0 / dt0)
    outputs = round(DURATION / (steps0 * dt0))
    series = [_fixed(run, name, dx, dt0 / 2**k, steps0 * 2**k, outputs) for k in range(4)]
    t_ref, ref = _fixed(run, name, dx, dt0 / 32, steps0 * 32, outputs)
    for t, _ in series:
        np.testing.assert_allclose(t, t_ref, rtol=0, atol=1e-6)
    dts = [dt0 / 2**k for k in range(4)]
    orders = _orders([s for _, s in series], ref, dts)
    for label, (order, errors) in orders.items():
        assert abs(order - SCHEMES[name].order_time) <= TOL, (label, order, errors)


@pytest.mark.parametrize("name", SCHEME_NAMES)
def test_out_of_plane_order_in_space_with_the_boundary_fixed(run, name):
    """phi and w: order 2 in dx at a fixed Courant number.  Measured (sup, RMS): phi 2.00,
    2.00 (differences 2.8e-9 .. 1.8e-10 rad), w 2.00, 2.00 (8.7e-4 .. 5.5e-5 m), both
    schemes."""
    dxs = [250.0, 125.0, 62.5, 31.25]
    dt0 = 0.8 * _courant_scale(name) * dxs[0] / wave_speed()
    steps0 = max(1, round(0.5 / dt0))
    outputs = round(DURATION / (steps0 * dt0))
    series = [
        _fixed(run, name, dx, dt0 * dx / dxs[0], steps0 * round(dxs[0] / dx), outputs) for dx in dxs
    ]
    for t, _ in series:
        np.testing.assert_allclose(t, series[0][0], rtol=0, atol=1e-6)
    orders = _orders([s for _, s in series], None, dxs)
    for label, (order, errors) in orders.items():
        assert abs(order - SCHEMES[name].order_space) <= TOL, (label, order, errors)


MOVING_DX = [1000.0, 500.0, 250.0, 125.0]
OUT_INTERVAL = 60 * 0.146  # a whole number of steps on every mesh (dt = 0.146 s at 1000 m)
OUT_COUNT = 205  # 1795.8 s


def _moving(run_in, name: str, dx: float):
    r = run_in(
        {
            **OOP,
            "numerics.scheme": name,
            "control.law": "prescribed_rate",
            "control.rate": 10.0,
            "initial.length_rate": 10.0,
            "initial.length": 20e3,
            "initial.libration_deg": 3.0,
            "initial.v_amplitude": 5.0,
            "initial.u_factor": 1.05,
            "numerics.dx": dx,
            "numerics.dt": PAPER_COURANT * dx / wave_speed(),
            "run.duration": OUT_COUNT * OUT_INTERVAL,
            "output.interval": OUT_INTERVAL,
            "output.snapshot_interval": OUT_COUNT * OUT_INTERVAL,
        },
        "deploy",
    )
    assert r.attrs["node_activations"] >= 1795.0 * 10.0 / dx - 1
    return r.time, {k: r.series[k] for k in KEYS}


@pytest.mark.parametrize("name", SCHEME_NAMES)
def test_out_of_plane_order_in_space_with_the_boundary_moving(name):
    """Deploying at 10 m/s, dx 1000 -> 125 m at the paper's Courant number: phi and w
    order 2.  Measured (sup, RMS), both schemes: phi 2.08, 2.07 (differences 6.6e-7 ..
    3.7e-8 rad), w 1.85, 1.84 (0.068 .. 0.0052 m; w, like v, carries the constant-rate
    start's jump, tests/test_moving_boundary.py)."""
    series = [_moving(run_scenario, name, dx) for dx in MOVING_DX]
    for t, _ in series:
        np.testing.assert_allclose(t, series[0][0], rtol=0, atol=1e-6)
    orders = _orders([s for _, s in series], None, MOVING_DX)
    for label, (order, errors) in orders.items():
        assert abs(order - SCHEMES[name].order_space) <= TOL, (label, order, errors)
