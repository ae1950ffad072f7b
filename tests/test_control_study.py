"""The control-law study (examples/compare/*_3d.toml, examples/control_study/study.py): physics
of the comparison on coarse grids (seconds), the full study ``slow``.

* every torque law of the 3-D retrieval comparison keeps |Tr| within the shared
  ``control.torque_limit``, in the recorded torque and its interval means, and the limit
  binds (some run is held at it), so the check can fail; of the two damper laws there, the
  out-of-plane damper (which observes phi, phi') removes out-of-plane action while the
  paper's law keeps it, and the boundary damper, far from its band about the target, is the
  paper's law to the last bit;
* the kinematic laws of the 3-D deployment stop the reel at their target length exactly
  and stay there;
* a slow uniform retrieval keeps the adiabatic invariant of the out-of-plane libration: at
  2 Omega, whatever the length, the action I(l) (2 Omega) A^2 / 2 is constant while l
  changes slowly, so A sqrt(I(l)) stays at its start value, I(l) = m_S l^2 + rho_T l^3 / 3
  the inertia of a rigid tether with its subsatellite about the reel point; for the point
  mass alone this is A ~ 1/l, which the tether's own mass (471 kg at 100 km beside
  m_S = 500 kg) makes drift.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import argrelmax

from tetherdyn.compare import build_runs, read_compare
from tetherdyn.config import load_scenario
from tetherdyn.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
COMPARE = ROOT / "examples" / "compare"
TORQUE_LAWS = (
    "mission_function",
    "rupp_tension",
    "pd_torque",
    "boundary_damper",
    "out_of_plane_damper",
)
KINEMATIC_LAWS = ("prescribed_rate", "exponential_rate")


def _study():
    spec = importlib.util.spec_from_file_location(
        "control_study", ROOT / "examples" / "control_study" / "study.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["control_study"] = module
    spec.loader.exec_module(module)
    return module


def _coarse(name: str, extra: tuple[str, ...] = ()):
    spec = read_compare(COMPARE / f"{name}_3d.toml")
    return dataclasses.replace(spec, overrides=spec.overrides + _study().COARSE + extra)


def _limit(spec) -> float:
    return next(
        float(o.split("=", 1)[1]) for o in spec.overrides if o.startswith("control.torque_limit=")
    )


def test_comparison_files_share_the_limit_and_out_of_plane_start():
    for name in ("deploy", "retrieve"):
        spec = read_compare(COMPARE / f"{name}_3d.toml")
        laws = set()
        for run, sc in build_runs(spec):
            laws.add(sc.control.law)
            assert sc.control.torque_limit == 500.0, run.label
            assert sc.initial.out_of_plane_deg == 5.0, run.label
            assert sc.control.goal_length == (100e3 if name == "deploy" else 10e3), run.label
        # every law with a target length is in the comparison
        assert laws >= {*TORQUE_LAWS, *KINEMATIC_LAWS, "reference_profile"}, laws


def _out_of_plane_action(r, sc) -> float:
    """A sqrt(I(l)) at the end over its start: A = max |phi| over the last hour (about 1.35
    out-of-plane periods pi/Omega), l its mean there, I(l) = m_S l^2 + rho_T l^3 / 3; 1 if
    the swing keeps its adiabatic action."""
    t = np.asarray(r.time)
    phi = np.abs(np.asarray(r.series["libration_out_of_plane"]))
    length = np.asarray(r.series["length"])
    last = t >= t[-1] - 3600.0
    m_s, rho = sc.system.subsatellite_mass, sc.system.linear_density

    def inertia(x):
        return m_s * x**2 + rho * x**3 / 3.0

    a0, a1 = phi[0], phi[last].max()
    return float(
        a1 * math.sqrt(inertia(length[last].mean())) / (a0 * math.sqrt(inertia(length[0])))
    )


def test_torque_laws_stay_within_the_limit():
    """The retrieval's first 2 h on dx = 2000 m (100 km -> about 63 km).  Measured: the
    out-of-plane action A sqrt(I) ends at 1.07 of its start under the paper's law and at 0.77
    under the out-of-plane damper (eps = 1.2e-4 1/s: about 4.5e-5 1/s of averaged decay at
    100 km, exp(-0.32) = 0.72 in 2 h)."""
    spec = _coarse("retrieve")
    limit = _limit(spec)
    saturated = 0
    runs = {}
    for run, sc in build_runs(spec):
        if sc.control.law not in TORQUE_LAWS:
            continue
        r = simulate(sc)
        assert r.status == "completed", (run.label, r.message)
        for name in ("torque", "torque_mean"):
            peak = float(np.max(np.abs(r.series[name])))
            assert peak <= limit * (1 + 1e-12), (run.label, name, peak)
        saturated += int(r.attrs["torque_saturated_steps"])
        runs[sc.control.law] = (r, sc)
    assert set(runs) == set(TORQUE_LAWS)
    # measured: Rupp's law is held at 500 N m at the start of the retrieval (it asks for more)
    assert saturated > 0
    # no law but the out-of-plane damper feeds phi back: the paper's law keeps the action
    assert _out_of_plane_action(*runs["mission_function"]) > 0.95
    assert _out_of_plane_action(*runs["out_of_plane_damper"]) < 0.85
    # 50 km from its target the boundary damper's band factor underflows: the paper's law
    mf, bd = runs["mission_function"][0], runs["boundary_damper"][0]
    assert np.min(bd.series["length"]) > 10e3 + 40e3
    for name in ("length", "torque", "libration_out_of_plane"):
        np.testing.assert_array_equal(bd.series[name], mf.series[name], err_msg=name)


def test_kinematic_laws_stop_near_their_target_through_the_rate_loop():
    """The comparison files run the kinematic laws through the reel by a rate loop (control.
    rate_loop_gain = 0.1 1/s) under the shared torque limit: each reaches its target and
    stays within 1 % of it, with the torque within the limit (the uniform reel, which stops
    from 10 m/s, overshoots by a few hundred metres, braking at the limit, and stops where it
    is; the exponential one reels back in to its target)."""
    # 6 h: the uniform reel reaches 100 km at 2.5 h, the exponential one at 5.4 h
    spec = _coarse("deploy", ("run.duration=6h",))
    limit = _limit(spec)
    assert any(o.startswith("control.rate_loop_gain=") for o in spec.overrides)
    for run, sc in build_runs(spec):
        if sc.control.law not in KINEMATIC_LAWS:
            continue
        assert sc.control.rate_loop_gain == 0.1
        r = simulate(sc)
        assert r.status == "completed", (run.label, r.message)
        length = np.asarray(r.series["length"])
        target = sc.control.goal_length
        reached = np.flatnonzero(length >= target)
        assert reached.size, run.label
        assert np.all(np.abs(length[reached[0] :] / target - 1) < 0.01), run.label
        assert np.max(np.abs(r.series["torque"])) <= limit * (1 + 1e-12), run.label


def test_uniform_retrieval_keeps_the_out_of_plane_action():
    """A sqrt(I(l)) at every peak of |phi| while reeling stays within 5 % of its start.

    Uniform retrieval 100 km -> 10 km at 2.5 m/s (10 h; the adiabatic parameter
    |l'| / (2 Omega l) is 0.011 at the start and 0.11 at 10 km), from phi = 1 deg at rest
    and no in-plane libration, on dx = 2000 m.  Measured: A sqrt(I) from 0.960 to 1.023 of
    its start over the 26 peaks; A l (the point mass's invariant) from 1.002 to 1.143: the
    tether's mass counts, and the rigid-tether invariant holds better than the point mass's.
    """
    omega = 0.00118
    duration = 90e3 / 2.5 + 2 * math.pi / omega
    sc = load_scenario(
        "retrieve",
        [
            'control.law="prescribed_rate"',
            "control.rate=-2.5",
            "control.target_length=10km",
            "initial.out_of_plane_deg=1",
            "initial.libration_deg=0",
            "initial.v_amplitude=0",
            "initial.u_factor=1",
            "numerics.dx=2000",
            "numerics.courant=0.8",
            f"run.duration={duration}",
        ],
    )
    r = simulate(sc)
    assert r.status == "completed", r.message
    length = np.asarray(r.series["length"])
    assert length[-1] == pytest.approx(10e3, abs=1e-6)
    phi = np.degrees(np.abs(np.asarray(r.series["libration_out_of_plane"])))
    m_s, rho = sc.system.subsatellite_mass, sc.system.linear_density

    def inertia(x):
        return m_s * x**2 + rho * x**3 / 3.0

    peaks = argrelmax(phi)[0]
    peaks = peaks[np.abs(np.asarray(r.series["length_rate"]))[peaks] > 0.1]  # while reeling
    assert peaks.size >= 20  # 2 Omega over 10 h: 26 peaks of |phi|
    a0 = 1.0  # deg, at rest at l0 = 100 km
    action = phi[peaks] * np.sqrt(inertia(length[peaks])) / (a0 * math.sqrt(inertia(length[0])))
    assert np.all(np.abs(action - 1.0) <= 0.05), action
    point_mass = phi[peaks] * length[peaks] / (a0 * length[0])
    assert np.max(np.abs(point_mass - 1.0)) > np.max(np.abs(action - 1.0))
    # the amplitude grew by the ratio the invariant predicts (11.3; a point mass: 10)
    assert phi[peaks[-1]] / a0 == pytest.approx(
        math.sqrt(inertia(length[0]) / inertia(length[peaks[-1]])), rel=0.05
    )


@pytest.mark.slow
def test_full_study(tmp_path):
    """The study at full size (about 9 min): both comparisons, the tuning, the reruns.

    Checked on its tables: every law within the limit (the kinematic ones through their rate
    loop), the kinematic deployments within 1 % of 100 km, the reference profile's exactly,
    and the rate loop's deployment (kinematic and smooth: the invariant's
    case) ending with the out-of-plane amplitude the adiabatic invariant predicts, within
    2 % (measured 0.2 %)."""
    import csv

    study = _study()
    assert study.main(["--full", "--out", str(tmp_path)]) == 0
    tables = {}
    for name in ("deploy", "retrieve", "gains"):
        with open(tmp_path / f"study_{name}.csv") as fh:
            tables[name] = list(csv.DictReader(fh))
    for name, rows in tables.items():
        for r in rows:  # every law, the kinematic ones through their rate loop
            if r["peak_abs_torque_Nm"] != "nan":
                assert float(r["peak_abs_torque_Nm"]) <= 500.0 * (1 + 1e-12), (name, r["label"])
    for r in tables["deploy"]:
        assert r["status"] == "completed", r["label"]
        if r["law"] in KINEMATIC_LAWS:  # the uniform stop brakes at the limit: it overshoots
            assert abs(float(r["length_error_m"])) < 1000.0, r["label"]
        if r["law"] == "reference_profile":  # smooth: tracked to the end
            assert float(r["length_error_m"]) == pytest.approx(0.0, abs=1e-6), r["label"]
        if r["law"] == "reference_profile":
            assert float(r["oop_ratio"]) == pytest.approx(float(r["oop_ratio_adiabatic"]), rel=0.02)
        # only the law that observes phi leaves less swing than the length change alone
        # (measured: 0.0546 against 0.0886; the others 0.0884 to 0.0996)
        if r["law"] == "out_of_plane_damper":
            assert float(r["oop_ratio"]) < 0.8 * float(r["oop_ratio_adiabatic"]), r["label"]
        else:
            assert float(r["oop_ratio"]) > 0.99 * float(r["oop_ratio_adiabatic"]), r["label"]
    deploy = {r["law"]: r for r in tables["deploy"]}
    # 26 m short of 100 km at 20 h, the boundary damper never enters its 5-m band: the
    # paper's law (measured: the same length error to the printed digits)
    assert float(deploy["boundary_damper"]["length_error_m"]) == pytest.approx(
        float(deploy["mission_function"]["length_error_m"]), abs=0.01
    )
    retrieve = {r["law"]: r for r in tables["retrieve"]}
    # measured: 1.98 deg against the paper's law's 13.88 deg over the last two periods
    opd, mf = retrieve["out_of_plane_damper"], retrieve["mission_function"]
    assert opd["status"] == "completed"
    assert float(opd["oop_end_deg"]) < min(3.0, 0.25 * float(mf["oop_end_deg"]))
    assert float(opd["min_tension_N"]) > 5.0
