"""Closed-loop roots of the linearized stationkeeping system (tetherdyn.stability).

* the rod model in the point-mass limit is the quartic of Rupp's law in docs/control.md;
* the mission-function law and Rupp's law at 10 km (Table 1, the elastic tether on a
  coarse grid): the roots identified from a small-perturbation run (a linear map fitted
  to the recorded l, l', Theta, Theta') agree with the model's within 2 % in frequency
  and damping ratio (and the mission-function law's slow real root within 2 %);
* the kinematic laws: the libration at +-i Omega sqrt(3 (1 + kappa)), out of the plane
  +-i Omega sqrt(4 + 3 kappa) (docs/model_3d.md, 3D.50), the rate loop's root -k;
* the constant torque is unstable (the gravity gradient's negative stiffness);
* the CLI prints the table and JSON, and refuses an unknown law with exit 2, one line.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tetherdyn.config import load_scenario
from tetherdyn.simulate import simulate
from tetherdyn.stability import Rod, _coupled, rupp_point_mass_roots, stability

CLI = str(Path(sys.executable).with_name("tetherdyn"))
OMEGA, M_S = 0.00118, 500.0
QUIET = ["numerics.dx=1000", "initial.v_amplitude=0", "initial.u_factor=1"]


def _identified_roots(r, lc: float, t0: float = 500.0) -> np.ndarray:
    """Continuous-time eigenvalues (1/s) of the linear map x[n+1] = A x[n] fitted to the
    run's (dl/l, l'/(Omega l), Theta, Theta'/Omega) after ``t0``."""
    t = r.time
    keep = t > t0
    x = np.vstack(
        [
            r.series["length"] / lc - 1,
            r.series["length_rate"] / (OMEGA * lc),
            r.series["libration"],
            r.series["libration_rate"] / OMEGA,
        ]
    )[:, keep]
    A = x[:, 1:] @ np.linalg.pinv(x[:, :-1])
    dt = float(np.median(np.diff(t)))
    return np.log(np.linalg.eigvals(A).astype(complex)) / dt


def _zeta(s: complex) -> float:
    return -s.real / abs(s)


def _in_plane(st) -> list[complex]:
    return [r.s for r in st.roots if r.mode != "out-of-plane libration"]


def test_point_mass_limit_is_rupps_quartic():
    """rho_T = 0, X_O = 0: the rod model's roots are those of (1 + mu) s^4 + b s^3 +
    (a + 7 + 3 mu) s^2 + 3 b s + 3 a (a = 1, b = 2, mu = 0.1: -0.398 +- 0.524 i,
    -0.511 +- 2.457 i in units of Omega, docs/control.md)."""
    a, b, mu, l = 1.0, 2.0, 0.1, 10e3
    rod = Rod(l=l, m=M_S, rho=0.0, x_o=0.0, omega=OMEGA)
    A = _coupled(rod, M_S * (1 + mu), b * M_S * OMEGA, a * M_S * OMEGA**2, rod.coriolis_force)
    model = np.sort_complex(np.linalg.eigvals(A) / OMEGA)
    quartic = np.sort_complex(rupp_point_mass_roots(a, b, mu))
    np.testing.assert_allclose(model, quartic, rtol=1e-9)
    upper = sorted((s for s in quartic if s.imag > 0), key=lambda s: s.imag)
    assert upper[0] == pytest.approx(-0.398 + 0.524j, abs=1e-3)
    assert upper[1] == pytest.approx(-0.511 + 2.457j, abs=1e-3)


@pytest.mark.parametrize(
    ("law", "extra"),
    [
        ("mission_function", ["initial.length=10100", "initial.libration_deg=1"]),
        (
            "rupp_tension",
            ["initial.length=10050", "initial.libration_deg=0.5", "numerics.courant=0.9"],
        ),
    ],
)
def test_roots_match_a_small_perturbation_run(law, extra):
    """Table 1 (47 kg of elastic tether at 10 km), the paper's mission-function gains or
    Rupp's a = 1, b = 2, m_v = 50 kg, dx = 1000 m, 20000 s from a small offset of length
    and libration.  Measured: mission function, libration pair -0.3993 +- 1.8503 i Omega
    (model -0.4046 +- 1.8509 i: frequency 0.03 %, damping ratio 1.2 %), slow length root
    -0.0930 (model -0.0933); Rupp, -0.4652 +- 2.4694 i and -0.3702 +- 0.5130 i (model
    -0.4686 +- 2.4679 i and -0.3688 +- 0.5122 i: within 0.8 %).  The elasticity adds
    the longitudinal modes, fast and not in the model, and does not move these roots."""
    sc = load_scenario(
        "stationkeep",
        [
            *QUIET,
            f'control.law="{law}"',
            "control.target_length=10km",
            "output.interval=20",
            "run.duration=20000",
            *extra,
        ],
    )
    model = _in_plane(stability(sc))
    r = simulate(sc)
    assert r.status == "completed", r.message
    fit = _identified_roots(r, 10e3)
    pairs_model = sorted((s for s in model if s.imag > 1e-12), key=lambda s: s.imag)
    pairs_fit = sorted((s for s in fit if s.imag > 1e-12), key=lambda s: s.imag)
    assert len(pairs_fit) == len(pairs_model) >= 1, (fit, model)
    for f, m in zip(pairs_fit, pairs_model, strict=True):
        assert f.imag == pytest.approx(m.imag, rel=0.02), (fit, model)
        assert _zeta(f) == pytest.approx(_zeta(m), rel=0.02), (fit, model)
    # the discretized elastic model, linearized with the law in the loop, agrees as well
    mesh = _in_plane(stability(sc, model="mesh"))
    pairs_mesh = sorted((s for s in mesh if s.imag > 1e-12), key=lambda s: s.imag)
    for f, m in zip(pairs_fit, pairs_mesh, strict=True):
        assert f.imag == pytest.approx(m.imag, rel=0.02), (fit, mesh)
        assert _zeta(f) == pytest.approx(_zeta(m), rel=0.02), (fit, mesh)
    if law == "mission_function":  # two real length roots; the slow one is well resolved
        slow_model = max(s.real for s in model if abs(s.imag) < 1e-12)
        slow_fit = max(s.real for s in fit if abs(s.imag) < 1e-12)
        assert slow_fit == pytest.approx(slow_model, rel=0.02)
    assert all(s.real < 0 for s in model)


def test_kinematic_laws_and_out_of_plane_roots():
    """Locked: +-i Omega sqrt(3 (1 + kappa)); the rate loop adds -k; out of the plane
    +-i Omega sqrt(4 + 3 kappa) for every law, kappa = X_O S_1 / I = 6.09e-4 at 10 km."""
    sc = load_scenario("stationkeep", QUIET)
    st = stability(sc)
    rod = Rod(10e3, M_S, 0.00471, 12 * math.cos(math.pi / 3), OMEGA)
    assert rod.kappa == pytest.approx(6.09e-4, rel=1e-3)
    lib = [r for r in st.roots if r.mode == "in-plane libration"]
    out = [r for r in st.roots if r.mode == "out-of-plane libration"]
    assert [r.s.imag / OMEGA for r in lib] == pytest.approx([1.732578, -1.732578], abs=1e-6)
    assert [r.s.imag / OMEGA for r in out] == pytest.approx([2.000457, -2.000457], abs=1e-6)
    ref = load_scenario(
        "stationkeep",
        [
            *QUIET,
            'control.law="reference_profile"',
            "control.start_length=10km",
            "control.target_length=10km",
            "control.duration=1",
            "control.gain=0.02",
        ],
    )
    roots = [r.s for r in stability(ref).roots]
    assert any(abs(s + 0.02) < 1e-12 for s in roots)
    for law in ("mission_function", "rupp_tension"):
        s2 = stability(
            load_scenario("stationkeep", [f'control.law="{law}"', "control.target_length=10km"])
        )
        assert [r.s for r in s2.roots if r.mode == "out-of-plane libration"] == [r.s for r in out]


def test_constant_torque_is_unstable():
    """Without feedback the gravity gradient's 3 Omega^2 m_t is a negative stiffness:
    a real root s = +Omega sqrt(3 m_t / (m_r + m_t)) approximately (coupled: 0.82 Omega)."""
    st = stability(load_scenario("stationkeep", [*QUIET, 'control.law="prescribed_torque"']))
    assert not st.stable
    grow = max(r.s.real for r in st.roots) / OMEGA
    assert grow == pytest.approx(0.82, abs=0.01)


def test_cli_stability_table_json_and_refusal():
    out = subprocess.run(
        [CLI, "stability", "--law", "mission_function", "--length", "10km", "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    d = json.loads(out.stdout)
    assert d["law"] == "mission_function" and d["stable"] and d["length_m"] == 10e3
    assert {r["mode"] for r in d["roots"]} == {
        "length",
        "in-plane libration",
        "out-of-plane libration",
    }
    bad = subprocess.run([CLI, "stability", "--law", "nope"], capture_output=True, text=True)
    assert bad.returncode == 2
    assert bad.stderr.count("\n") == 1 and "unknown law 'nope'" in bad.stderr
    bad = subprocess.run(
        [CLI, "stability", "--law", "boundary_damper", "--model", "elastic"],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 2
    assert bad.stderr.count("\n") == 1 and "--model: unknown model 'elastic'" in bad.stderr
    mesh = subprocess.run(
        [
            CLI,
            "stability",
            "--law",
            "boundary_damper",
            "--length",
            "10km",
            "--set",
            "numerics.dx=1000",
            "--model",
            "mesh",
            "--json",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    assert json.loads(mesh.stdout)["model"].startswith("discretized elastic tether")


def test_out_of_plane_damper_average_reduces_to_the_rod_formula_without_tension_feedback():
    """With the tension feedback a3 and the length stiffness a2 made negligible the reel follows
    the commanded rate (l' = r) and the in-plane libration answers the rod's Coriolis term
    alone: A'/A = -sigma eps~ [1/2 - 2 Omega^2 / (4 omega^2 - omega_Theta^2)], sigma = S_1 l / I,
    eps~ = eps A^2 / (A^2 + A_0^2) (docs/control.md, "Out-of-plane damper")."""
    from tetherdyn.stability import out_of_plane_decay_rate

    eps, amp = 3e-4, math.radians(3.0)
    sc = load_scenario(
        "stationkeep",
        [
            'control.law="out_of_plane_damper"',
            "control.target_length=10km",
            f"control.out_of_plane_gain={eps}",
            "control.a3=1e-9",
            "control.a2=1e-12",
        ],
    )
    s = sc.system
    rod = Rod(
        10000.0,
        s.subsatellite_mass,
        s.linear_density,
        s.drum_offset * math.cos(s.drum_angle),
        s.orbit_rate,
    )
    sigma = rod.first_moment * rod.l / rod.inertia
    w = sc.control.out_of_plane_frequency
    floor = math.radians(sc.control.amplitude_floor_deg)
    eps_t = eps * amp**2 / (amp**2 + floor**2)
    expected = -sigma * eps_t * (0.5 - 2 * rod.omega**2 / (4 * w**2 - rod.libration_frequency**2))
    assert out_of_plane_decay_rate(sc, 10000.0, amp) == pytest.approx(expected, rel=2e-3)
