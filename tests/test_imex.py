"""The IMEX scheme: agreement with the explicit scheme on the paper's scenarios,
second-order energy behaviour, its step limit, and that results do not hinge on the
numba cache or on where the run is cut into output intervals.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from tetherdyn import ConfigError
from tetherdyn.config import load_scenario
from tetherdyn.simulate import simulate

#: (metric, kind, tolerance): the project's bands, "2 % (or 0.2 deg, 0.05 m, 0.5 N m)"
HEADLINE = [
    ("settle_time_0.2pct_s", "rel", 0.02),
    ("peak_libration_deg", "abs", 0.2),
    ("peak_abs_u_subsatellite_m", "abs", 0.05),
    ("late_abs_u_subsatellite_m", "abs", 0.05),
    ("peak_abs_v_probe_m", "rel", 0.02),
    ("late_abs_v_probe_m", "rel", 0.02),
    ("torque_steady_Nm", "abs", 0.5),
    ("torque_min_60s_mean_Nm", "abs", 0.5),
]

_RUNS: dict[tuple[str, str, float], dict] = {}


def _summary(name: str, scheme: str, dt: float) -> dict:
    key = (name, scheme, dt)
    if key not in _RUNS:
        r = simulate(load_scenario(name, [f'numerics.scheme="{scheme}"', f"numerics.dt={dt}"]))
        assert r.status == "completed", r.message
        s = r.summary()
        s["torque_min"] = float(np.min(r["torque"]))
        s["torque_mean_min"] = float(np.min(r["torque_mean"]))
        _RUNS[key] = s
    return _RUNS[key]


@pytest.mark.parametrize("name", ["deploy", "retrieve"])
def test_imex_at_half_second_matches_explicit(name):
    """dt = 0.5 s (13.7x the explicit step) on the full paper scenarios, moving boundary."""
    ref = _summary(name, "explicit", 0.0365)
    imx = _summary(name, "imex", 0.5)
    for metric, kind, tol in HEADLINE:
        a, b = imx[metric], ref[metric]
        bound = max(tol if kind == "abs" else 0.0, 0.02 * abs(b))
        assert abs(a - b) <= bound, f"{name} {metric}: imex {a:.6g} vs explicit {b:.6g}"
    # the torque stays non-negative wherever the explicit run's does (its interval means;
    # the raw minimum is acoustic noise a large step need not resolve)
    if ref["torque_mean_min"] >= 0.0:
        assert imx["torque_mean_min"] >= 0.0


def test_imex_energy_conserved_and_second_order():
    """Stationkeeping at 100 km from the perturbed start: |H_hat - H_hat(0)| <= 1e-5 E, ~dt^2."""
    devs = []
    dts = [1.0, 0.5, 0.25]
    for dt in dts:
        r = simulate(
            load_scenario(
                "stationkeep",
                [
                    "initial.length=100km",
                    'numerics.scheme="imex"',
                    f"numerics.dt={dt}",
                    "run.duration=6h",
                ],
            )
        )
        h = r["modified_hamiltonian"]
        energy = h[0] - r["equilibrium_hamiltonian"][0]
        dev = np.max(np.abs(h - h[0])) / energy
        assert dev <= 1e-5, (dt, dev)
        devs.append(dev)
    order = np.polyfit(np.log(dts), np.log(devs), 1)[0]
    assert 1.7 <= order <= 2.3, (devs, order)


@pytest.mark.parametrize("name", ["deploy", "retrieve"])
@pytest.mark.parametrize("dt", [1.25, 2.9])
def test_imex_is_stable_up_to_its_step_limit(name, dt):
    """Every step the scheme accepts (c_t dt/dx <= 3: 2.9 s here) runs the full 20-h paper
    scenario to the end, node events included.  (An explicit kick of the stiff forces at
    node events made the retrieval diverge from 1.25 s; imex.py gates it off there.)"""
    s = _summary(name, "imex", dt)
    target = 100e3 if name == "deploy" else 10e3
    assert s["final_length_m"] == pytest.approx(target, rel=0.002)
    assert s["slack"] == 0


def test_imex_step_beyond_its_limit_is_refused():
    with pytest.raises(ConfigError, match="transverse Courant number") as info:
        load_scenario("deploy", ['numerics.scheme="imex"', "numerics.dt=4", "output.interval=60"])
    assert info.value.key == "numerics.dt"
    sc = load_scenario("deploy", ['numerics.scheme="imex"', "numerics.dt=2"])
    assert sc.step_warnings() and "accuracy" in sc.step_warnings()[0]
    assert not load_scenario(
        "deploy", ['numerics.scheme="imex"', "numerics.dt=0.5"]
    ).step_warnings()


def test_imex_unsafe_step_diverges_and_is_caught():
    sc = load_scenario(
        "retrieve",
        ['numerics.scheme="imex"', "numerics.dt=16", "numerics.unsafe=true", "output.interval=64"],
    )
    r = simulate(sc)
    assert r.status == "diverged"
    assert all(np.isfinite(v).all() for v in r.series.values() if v.dtype.kind == "f")


def test_output_interval_does_not_change_the_explicit_solution():
    """The explicit kernel's state at a time depends only on the steps taken."""
    base = ["run.duration=1h", "numerics.dx=500", "numerics.courant=0.9"]
    a = simulate(load_scenario("deploy", [*base, "output.interval=10"]))
    b = simulate(load_scenario("deploy", [*base, "output.interval=20"]))
    # common output times (every 20 s worth of steps)
    ta, tb = a.time, b.time
    common = np.intersect1d(ta, tb)
    assert common.size > 100
    ia, ib = np.searchsorted(ta, common), np.searchsorted(tb, common)
    for name in ("libration", "length", "elastic_u_subsatellite", "v_probe"):
        np.testing.assert_array_equal(a[name][ia], b[name][ib], err_msg=name)


_CASE = """
import json, sys
from tetherdyn.config import load_scenario
from tetherdyn.simulate import simulate
out = {}
for scheme, dt in (("explicit", 0.0365), ("imex", 0.5)):
    r = simulate(load_scenario("deploy", ["run.duration=30min", f'numerics.scheme="{scheme}"',
                                          f"numerics.dt={dt}"]))
    out[scheme] = [float(x).hex() for x in r.series["v_probe"]]
print(json.dumps(out))
"""


@pytest.mark.slow  # compiles every kernel anew in a subprocess (about a minute)
def test_results_do_not_depend_on_the_numba_cache(tmp_path):
    """A fresh cache directory (compiling anew) gives the same floats as the shared cache."""
    runs = []
    for cache in (None, tmp_path / "fresh-cache"):
        env = dict(os.environ)
        if cache is not None:
            env["NUMBA_CACHE_DIR"] = str(cache)
        proc = subprocess.run(
            [sys.executable, "-c", _CASE], capture_output=True, text=True, env=env, check=True
        )
        runs.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    assert runs[0] == runs[1]
    assert any((tmp_path / "fresh-cache").rglob("*.nbi"))  # the fresh cache was really used


def _summary_3d(name: str, scheme: str, dt: float, extra: tuple[str, ...]) -> dict:
    key = (name + "-3d" + repr(extra), scheme, dt)
    if key not in _RUNS:
        r = simulate(
            load_scenario(
                name,
                [
                    f'numerics.scheme="{scheme}"',
                    f"numerics.dt={dt}",
                    "initial.out_of_plane_deg=5",
                    *extra,
                ],
            )
        )
        assert r.status == "completed", r.message
        s = r.summary()
        s["torque_mean_min"] = float(np.min(r["torque"]))
        phi = np.degrees(r["libration_out_of_plane"])
        late = r.time >= r.time[-1] - 2 * 3600.0
        s["peak_out_of_plane_deg"] = float(np.max(np.abs(phi)))
        s["late_out_of_plane_deg"] = float(np.max(np.abs(phi[late])))
        _RUNS[key] = s
    return _RUNS[key]


#: the out-of-plane headline numbers: peak |phi| and max |phi| over the last 2 h
HEADLINE_3D = [
    ("peak_out_of_plane_deg", "abs", 0.2),
    ("late_out_of_plane_deg", "abs", 0.2),
]


#: resolved on the coarse grid; the late residuals (|u| ~2 cm and |v| ~3.6 m deploying on
#: dx = 1000 m) are not: they move by 1 % between explicit runs at Courant 1 and 0.9 and by
#: 4-6 % between the schemes there, and agree within 0.7 % on the paper's grid (slow test)
COARSE_HEADLINE = {
    "settle_time_0.2pct_s",
    "peak_libration_deg",
    "peak_abs_u_subsatellite_m",
    "peak_abs_v_probe_m",
    "torque_steady_Nm",
    "peak_out_of_plane_deg",
    "late_out_of_plane_deg",
}


def _compare_3d(
    name: str, extra: tuple[str, ...], dt_explicit: float, dt_imex: float, metrics=None
) -> None:
    ref = _summary_3d(name, "explicit", dt_explicit, extra)
    imx = _summary_3d(name, "imex", dt_imex, extra)
    checked = 0
    for metric, kind, tol in HEADLINE + HEADLINE_3D:
        if metrics is not None and metric not in metrics:
            continue
        a, b = imx[metric], ref[metric]
        if np.isnan(a) and np.isnan(b):  # neither settles (the 3-D retrieval within 20 h)
            continue
        bound = max(tol if kind == "abs" else 0.0, 0.02 * abs(b))
        assert abs(a - b) <= bound, f"{name} {metric}: imex {a:.6g} vs explicit {b:.6g}"
        checked += 1
    assert checked >= 6


@pytest.mark.slow  # the 3-D imex kernel takes ~75 s to compile cold
@pytest.mark.parametrize("name", ["deploy", "retrieve"])
def test_imex_in_3d_matches_explicit_on_a_coarse_grid(name):
    """The paper's scenarios with 5 deg of out-of-plane libration, dx = 1000 m: imex at
    dt = 1 s (6.8x the explicit step) against explicit at Courant 0.9 (at Courant 1 the
    3-D retrieval stops on the explicit limit near 7.1 h, its transverse slope raising the
    wave speed); the headline numbers this grid resolves within 2 % (or 0.2 deg, 0.05 m,
    0.5 N m).  Measured: all within 0.1 % (0.001 deg out of plane)."""
    _compare_3d(name, ("numerics.dx=1000",), 0.9 * 0.146, 1.0, COARSE_HEADLINE)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["deploy", "retrieve"])
def test_imex_in_3d_at_half_second_matches_explicit(name):
    """The paper's grid (dx = 250 m), 5 deg out of plane: imex at 0.5 s against explicit
    (Courant 0.9), every headline number.  Measured: within 0.7 % (late |v| 0.68 % deploying,
    0.41 % retrieving), the out-of-plane peak (5 deg, 37.26 deg) and the largest swing over
    the last 2 h (0.481 deg, 14.29 deg) within 0.002 deg; neither run of the retrieval
    settles to 0.2 % within 20 h."""
    _compare_3d(name, (), 0.9 * 0.0365, 0.5)
