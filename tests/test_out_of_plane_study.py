"""Out-of-plane libration under a length change: the simulation against the rigid rod.

The analytic limits of docs/validation.md, "Out-of-plane libration under length change", on
the 3-D kernels:

* the rod's equations (``examples/out_of_plane/rigid_rod.py``) are the moment balance about
  O of Hill's equations (3D.3) summed over the deployed mass, each material point moving out
  at l' (sympy, at random states);
* default (seconds): a prescribed-rate retrieval 20 km -> 12 km at 2 m/s (0.75 orbit) with a
  2 deg out-of-plane swing, started on the in-plane quasi-steady offset (3D.54) so that the
  in-plane coupling is small. The simulated phi(t) follows the nonlinear rigid rod integrated
  with solve_ivp through the simulated l(t) (``examples/out_of_plane/rigid_rod.py``), and its
  amplitude follows the adiabatic law phi_amp ~ (I omega)^(-1/2) (3D.56) with the tether's
  inertia, resolved from the dumbbell's 1/l;
* default: at its target length (10 km, the retrieval's weights) the mission-function law damps
  a 15 deg swing as dA/dt = -c A^3 / 2 with the c of the linearised closed loop of rod and law
  (``mission_function_damping``: the tension beat, the reel's answer, the in-plane angle it
  drives);
* slow: the full study ``examples/out_of_plane/study.py --full`` (dx = 250 m, 20 h): the
  mission-function retrieval damps the swing far below the adiabatic law, by its reel-rate
  beat, which the rod with the simulated l(t) reproduces; the damping is cubic in the
  amplitude and is the energy balance (3D.55) of the beat; a constant reel rate leaves the
  swing to the adiabatic law.
"""

from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import run_scenario, scenario

STUDY = Path(__file__).resolve().parents[1] / "examples" / "out_of_plane"
sys.path.insert(0, str(STUDY))
from rigid_rod import (  # noqa: E402
    Rod,
    accelerations,
    adiabatic_amplitude,
    envelope,
    integrate,
    mission_function_damping,
)

RATE = -2.0  # m/s
START, STOP = 20e3, 12e3  # m
PHI0 = math.radians(2.0)


def _offset(rod: Rod, length):
    """The quasi-steady in-plane offset of a length change at RATE, Eq. (3D.54) (rad)."""
    first, inertia = rod.first_moment(length), rod.inertia(length)
    return -2 * RATE * first / (3 * rod.orbit_rate * (inertia + rod.reel_out_x * first))


def _retrieval():
    sy = scenario().system
    rod = Rod(
        sy.subsatellite_mass,
        sy.linear_density,
        sy.drum_offset * math.cos(sy.drum_angle),
        sy.orbit_rate,
    )
    offset = _offset(rod, START)
    overrides = {
        "numerics.dx": 1000.0,
        "initial.length": START,
        "initial.length_rate": RATE,
        "initial.libration_deg": math.degrees(offset),
        "initial.v_amplitude": 0.0,
        "initial.u_factor": 1.0,
        "initial.out_of_plane_deg": math.degrees(PHI0),
        "control.law": "prescribed_rate",
        "control.rate": RATE,
        "control.target_length": STOP,
        "run.duration": (START - STOP) / -RATE,  # the reel stops at the end
        "output.interval": 5.0,
        "output.snapshot_interval": 1000.0,
    }
    return rod, run_scenario(overrides)


def test_rod_equations_are_the_moment_balance_of_hills_equations_over_the_deployed_mass():
    import sympy as sp

    t = sp.symbols("t")
    om, m_s, rho, x_o = sp.symbols("Omega m_S rho X_O", positive=True)
    th, ph, l = (sp.Function(n)(t) for n in ("Theta", "phi", "l"))
    e_x = sp.Matrix([sp.cos(ph) * sp.cos(th), sp.cos(ph) * sp.sin(th), sp.sin(ph)])
    e_y = sp.Matrix([-sp.sin(th), sp.cos(th), 0])
    e_z = e_x.cross(e_y)
    z_hat = sp.Matrix([0, 0, 1])
    s = sp.Function("s")(t)  # a material point's distance from O, s' = l'
    r = sp.Matrix([x_o, 0, 0]) + s * e_x
    v = r.diff(t).subs(s.diff(t), l.diff(t))
    a = v.diff(t).subs(s.diff(t), l.diff(t))
    hill = (
        a + 2 * om * z_hat.cross(v) - 3 * om**2 * r[0] * sp.Matrix([1, 0, 0]) + om**2 * r[2] * z_hat
    )
    moment = (s * e_x).cross(hill)  # about O; tension and hinge have no moment about O

    def over_mass(e):  # the subsatellite at s = l plus rho ds on [0, l]
        terms = sp.Poly(sp.expand(e), s).terms()
        return sum(c * (m_s * l**k + rho * l ** (k + 1) / (k + 1)) for (k,), c in terms)

    eqs = [over_mass(moment.dot(e_z)), over_mass(moment.dot(e_y))]
    d2 = sp.symbols("thdd phdd ldd")
    d1 = sp.symbols("thd phd ld")
    q = sp.symbols("th_ ph_ l_")
    subs_order = [
        (th.diff(t, 2), d2[0]), (ph.diff(t, 2), d2[1]), (l.diff(t, 2), d2[2]),
        (th.diff(t), d1[0]), (ph.diff(t), d1[1]), (l.diff(t), d1[2]),
        (th, q[0]), (ph, q[1]), (l, q[2]),
    ]  # fmt: skip
    eqs = [e.subs(subs_order) for e in eqs]
    sy = scenario().system
    rod = Rod(
        sy.subsatellite_mass,
        sy.linear_density,
        sy.drum_offset * math.cos(sy.drum_angle),
        sy.orbit_rate,
    )
    params = {om: rod.orbit_rate, m_s: rod.subsatellite_mass, rho: rod.linear_density}
    params[x_o] = rod.reel_out_x
    rng = np.random.default_rng(7)
    for _ in range(5):
        state = {
            q[0]: rng.uniform(-1.2, 1.2),
            q[1]: rng.uniform(-1.2, 1.2),
            q[2]: rng.uniform(1e3, 1e5),
            d1[0]: rng.normal() * 1e-3,
            d1[1]: rng.normal() * 1e-3,
            d1[2]: rng.normal() * 5,
            d2[2]: rng.normal(),  # the reel's acceleration has no moment about O
        }
        lin = [sp.expand(e.subs(params).subs(state)) for e in eqs]
        sol = sp.solve(lin, [d2[0], d2[1]])
        got = accelerations(
            rod,
            float(state[q[2]]),
            float(state[d1[2]]),
            float(state[q[0]]),
            float(state[d1[0]]),
            float(state[q[1]]),
            float(state[d1[1]]),
        )
        for expected, value in zip((sol[d2[0]], sol[d2[1]]), got, strict=True):
            assert value == pytest.approx(float(expected), rel=1e-9, abs=1e-18)


def test_out_of_plane_swing_follows_the_rigid_rod_through_the_simulated_length():
    rod, r = _retrieval()
    s, t = r.series, r.time
    assert s["length"][-1] == pytest.approx(STOP, abs=1.0)
    initial = (
        s["libration"][0],
        s["libration_rate"][0],
        s["libration_out_of_plane"][0],
        s["libration_out_of_plane_rate"][0],
    )
    rigid = integrate(rod, t, s["length"], s["length_rate"], initial, rtol=1e-9)
    # the flexible tether's chord is the rod to 2.3e-4 of phi0 (measured; 1.5e-4 on 500 m)
    err = np.max(np.abs(rigid["libration_out_of_plane"] - s["libration_out_of_plane"]))
    assert err <= 1e-3 * PHI0, err / PHI0
    # the in-plane coupling is small: Theta stays within 1 deg of the offset (3D.54), which
    # grows from 3.3 to 5.5 deg as l shrinks (measured: within 0.XX deg)
    assert np.max(np.abs(s["libration"] - _offset(rod, s["length"]))) <= math.radians(1.0)


def test_out_of_plane_amplitude_follows_the_adiabatic_law_with_the_tether_inertia():
    rod, r = _retrieval()
    s = r.series
    length, phi = s["length"], s["libration_out_of_plane"]
    omega = rod.frequency(length)
    # the WKB amplitude: phi = A cos(psi) with A ~ (I omega)^(-1/2) has
    # phi' + (I'/2I) phi = -A omega sin(psi), I'/I = 2 l' S_1 / I
    growth = 2 * s["length_rate"] * rod.first_moment(length) / rod.inertia(length)
    amp = np.hypot(phi, (s["libration_out_of_plane_rate"] + 0.5 * growth * phi) / omega)
    predicted = adiabatic_amplitude(rod, PHI0, START, s["length"])
    # |I'/I| / omega reaches 0.14 at 12 km, yet the adiabatic law holds to 0.3 % of the
    # amplitude all along (measured 0.18 %; 0.03 % at the end, after a growth by 1.686)
    assert np.max(np.abs(amp / predicted - 1)) <= 3e-3
    assert amp[-1] / PHI0 == pytest.approx(predicted[-1] / PHI0, rel=1e-3)
    # the tether's mass is resolved: the dumbbell's 1/l (a growth by 1.667) is 1.2 % off
    dumbbell = PHI0 * START / STOP
    assert abs(amp[-1] / dumbbell - 1) > 5e-3
    # the action J = E_phi / omega ~ I omega phi_amp^2 is kept (3D.55), to 0.25 % (measured);
    # omega hardly changes, so the energy is kept too: the angle grows, the energy does not
    action = rod.inertia(length) * omega * amp**2
    assert action[-1] / action[0] == pytest.approx(1.0, abs=5e-3)


def test_mission_function_damps_the_swing_at_the_rate_of_the_linearised_closed_loop():
    overrides = {
        "numerics.dx": 1000.0,
        "numerics.courant": 0.9,
        "initial.length": 10e3,
        "initial.libration_deg": 0.0,
        "initial.v_amplitude": 0.0,
        "initial.u_factor": 1.0,
        "initial.out_of_plane_deg": 15.0,
        "control.law": "mission_function",
        "control.a2": 0.001,
        "control.p": -1.0,
        "control.target_length": 10e3,
        "run.duration": 8 * 3600.0,
        "output.snapshot_interval": 3600.0,
    }
    sc = scenario(overrides)
    r = run_scenario(overrides)
    sy, law = sc.system, sc.control
    rod = Rod(
        sy.subsatellite_mass,
        sy.linear_density,
        sy.drum_offset * math.cos(sy.drum_angle),
        sy.orbit_rate,
    )
    predicted = mission_function_damping(
        rod,
        10e3,
        a1=law.a1,
        a2=law.a2,
        a3=law.a3,
        p=law.p,
        k=law.k,
        axial_stiffness=sy.youngs_modulus * sy.cross_section,
        tether_length=sy.tether_length,
    )
    t_env, peaks = envelope(r.time, r.series["libration_out_of_plane"])
    whole = (t_env > 0) & (t_env < r.time[-1])
    y = 1 / np.degrees(peaks[whole]) ** 2
    c, _ = np.polyfit(t_env[whole] / 3600, y, 1)
    # 1/A^2 grows linearly: cubic damping (15 deg -> 11.5 deg in 8 h); c within 3 % of the
    # closed loop's (measured 0.9 % above; 0.4 % on 500 m and from 10 deg)
    assert c == pytest.approx(predicted["c_deg2_per_h"], rel=0.03), (c, predicted)
    # the in-plane angle driven by the reel's beat gives back 31 % of what the reel takes:
    # without it the prediction would be 43 % high
    reel_only = predicted["reel_deg2_per_h"]
    assert abs(c - reel_only) > 10 * abs(c - predicted["c_deg2_per_h"])
    # the reel rate beats at A^2 x 5.6 m/s: over the last hour (11.6 deg) 0.234 m/s, 1.2 % above
    last = r.time > r.time[-1] - 3600
    amp = math.radians(float(np.mean(np.degrees(peaks[whole][-3:]))))
    beat = 0.5 * np.ptp(r.series["length_rate"][last])
    assert beat == pytest.approx(predicted["rate_beat"] * amp**2, rel=0.05), beat


@pytest.mark.slow
def test_full_study_the_mission_function_retrieval_damps_the_swing(tmp_path):
    """The study on the paper's mesh (about 2 min): the numbers of docs/out_of_plane_study.md."""
    p = subprocess.run(
        [sys.executable, str(STUDY / "study.py"), "--full", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=3600,
    )
    assert p.returncode == 0, p.stderr
    rows = {row["case"]: row for row in csv.DictReader((tmp_path / "table.csv").open())}
    deploy, retrieve = rows["deploy"], rows["retrieve"]
    assert deploy["status"] == retrieve["status"] == "completed"
    # the rod through the simulated l(t) reproduces the flexible tether's envelope
    for row in (deploy, retrieve):
        assert float(row["ratio_rod"]) == pytest.approx(1.0, abs=0.02), row
    # the deployment shrinks the swing about as the adiabatic law says
    assert float(deploy["ratio_adiabatic"]) == pytest.approx(1.0, abs=0.15)
    # the retrieval: far below the adiabatic law (damped by the law's reel-rate beat)
    assert float(retrieve["ratio_adiabatic"]) < 0.5
    assert float(retrieve["action_ratio"]) < 0.25
    # a constant reel rate leaves the swing to the adiabatic law (measured 1.014 up to 38 deg)
    for case in ("retrieve_rate", "retrieve_rate_2deg"):
        assert float(rows[case]["ratio_adiabatic"]) == pytest.approx(1.0, abs=0.03), case
    # the damping at 10 km is cubic, the same c from 5 and 2 deg (measured 3.888e-4, 3.894e-4
    # deg^-2/h); and it is the energy balance (3D.55) of the reel-rate beat less what the
    # in-plane libration driven by the same beat gives back (measured within 3 %)
    c5, c2 = (float(rows[c]["damping_c_deg2_per_h"]) for c in ("retrieve", "retrieve_2deg"))
    assert c5 > 0 and c5 == pytest.approx(c2, rel=0.02)
    # ... and the linearised closed loop's (3.846e-4; measured 1.1 % and 1.2 % above)
    for case in ("retrieve", "retrieve_2deg"):
        row = rows[case]
        predicted = float(row["damping_c_closed_loop_deg2_per_h"])
        assert float(row["damping_c_deg2_per_h"]) == pytest.approx(predicted, rel=0.03), case
    for case in ("retrieve", "retrieve_2deg"):
        row = rows[case]
        assert float(row["budget_reel_deg"]) < 0 < float(row["budget_in_plane_deg"])
        total, measured = float(row["budget_total_deg"]), float(row["budget_measured_deg"])
        assert measured == pytest.approx(total, rel=0.06), case
