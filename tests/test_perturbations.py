"""The mission-function law under orbital perturbations (docs/perturbations.md).

The study ``examples/perturbations/study.py`` (the runs of
``examples/compare/perturbations.toml``: the paper's deployment downward with drag, the
electrodynamic force, eccentric orbits and their circular twins; J2 skipped while refused) is
run once on a coarse grid (dx = 2000 m, 2 h; about half a minute), and its results files and
table are checked:

* Eq. (16) as the paper states it, M(t) - M(0) = -k int l'^2 dt, holds on a circle without
  forces to the grid's own error; with drag or the electrodynamic force M gains
  a3 W_force / (E_T A_T L), and on an eccentric orbit a3 / (E_T A_T L) times the frame's work
  and the law's equilibrium mismatch (``mission_perturbation``). The modified balance is
  checked against the perturbation term itself: the grid's error of Eq. (16) is the same in a
  run and in its unperturbed twin, so their difference leaves the term to within 1 % of it;
* the energy balance H_hat(t) - H_hat(0) + W_reel - E_in = W_force + W_frame closes in every run;
* on an eccentric orbit M is no longer monotone (the law's guarantee is lost);
* the J2 case is skipped with the scenario's refusal as its note (or runs, once J2 exists).

Slow: the full study on the paper's grid (dx = 250 m, 20 h), the numbers of
docs/perturbations.md.
"""

from __future__ import annotations

import csv
import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

STUDY = Path(__file__).resolve().parents[1] / "examples" / "perturbations" / "study.py"


def _load_study():
    """The study script as the module ``perturbations_study`` (other examples have a study.py)."""
    spec = importlib.util.spec_from_file_location("perturbations_study", STUDY)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["perturbations_study"] = module
    spec.loader.exec_module(module)
    return module


study = _load_study()

FORCED = (
    "drag, exponential",
    "drag, NRLMSIS",
    "electrodynamic, dipole, 1 A",
    "electrodynamic, IGRF, 1 A",
)
ECCENTRIC = {
    "eccentric, e = 0.01": "circular, n of e = 0.01",
    "eccentric, e = 0.05": "circular, n of e = 0.05",
}


def _rows(out: Path) -> dict[str, dict[str, str]]:
    return {r["label"]: r for r in csv.DictReader((out / "perturbations.csv").open())}


def _series(out: Path, label: str) -> dict[str, np.ndarray]:
    path = out / study.RUNS_DIR / f"{study.slugify(label)}.nc"
    return study.study_metrics(path, 1800.0)[1]


@pytest.fixture(scope="module")
def coarse(tmp_path_factory):
    out = tmp_path_factory.mktemp("perturbations")
    study.main(["--dx", "2000", "--hours", "2", "--window", "0.5", "--out", str(out)])
    return out


def test_every_run_completes_and_its_energy_balance_closes(coarse):
    rows = _rows(coarse)
    ran = [r for r in rows.values() if not r["status"].startswith("skipped")]
    assert len(ran) >= 9
    for r in ran:
        assert r["status"] == "completed", r
        # H_hat(t) - H_hat(0) + W_reel - E_in = W_force + W_frame (measured <= 1.8e-4 of the
        # swing of H_hat on this grid)
        assert float(r["energy_closure"]) < 1e-3, r["label"]
    for label in FORCED:  # the forces do work, and it enters the balance
        assert abs(float(rows[label]["perturbation_work_J"])) > 1e3, label


def test_eq16_as_stated_holds_only_without_perturbations(coarse):
    rows = _rows(coarse)
    for label in ("unperturbed", *ECCENTRIC.values()):
        # the grid's own error of Eq. (16) (2.5e-4 of int k l'^2 dt at dx = 2000 m)
        assert float(rows[label]["eq16_stated"]) < 1e-3, label
        assert float(rows[label]["perturbation_share"]) == 0.0
    for label in (*FORCED, *ECCENTRIC):
        assert float(rows[label]["eq16_modified"]) < 1e-3, label
    for label in FORCED:  # 0.2-0.3 % of the dissipation over 2 h: above the grid's error
        assert float(rows[label]["eq16_stated"]) > 5 * float(rows[label]["eq16_modified"])
    # on the eccentric orbits the stated law misses by 19 % and 64 % of int k l'^2 dt (2 h)
    for label in ECCENTRIC:
        assert float(rows[label]["eq16_stated"]) > 0.1, label


@pytest.mark.parametrize("label", [*FORCED, *ECCENTRIC])
def test_modified_eq16_closes_to_one_percent_of_the_perturbation_term(coarse, label):
    twin = ECCENTRIC.get(label, "unperturbed")
    s, c = _series(coarse, label), _series(coarse, twin)
    term = s["perturbation"]
    scale = float(np.max(np.abs(term)))
    assert scale > 0
    # the perturbation moves M(t) - M(0) + int k l'^2 dt well beyond the grid's error...
    twin_departure = np.interp(s["time"], c["time"], c["departure"])
    assert np.max(np.abs(s["departure"] - twin_departure)) > 0.5 * scale
    # ... to the grid's error of Eq. (16), which the unperturbed twin has too: the rest is
    # within 1 % of the term (measured 0.23-0.51 % with the forces, 0.01 % eccentric, 2 h)
    residual = s["departure"] - term - twin_departure
    assert np.max(np.abs(residual)) < 0.01 * scale, np.max(np.abs(residual)) / scale


def test_the_mission_function_can_rise_on_an_eccentric_orbit(coarse):
    rows = _rows(coarse)
    for label in ("unperturbed", *FORCED, *ECCENTRIC.values()):
        assert float(rows[label]["mission_rise"]) == 0.0, label  # monotone over 2 h
    # the frame's time dependence and the law's moving equilibrium push M up (measured 6 %
    # and 41 % of M(0) for e = 0.01, 0.05 over 2 h)
    assert float(rows["eccentric, e = 0.01"]["mission_rise"]) > 0.02
    assert float(rows["eccentric, e = 0.05"]["mission_rise"]) > 0.3


def test_a_refused_case_is_skipped_with_the_refusal_as_its_note(coarse):
    rows = _rows(coarse)
    j2 = rows["J2"]
    if j2["status"].startswith("skipped"):
        assert "orbit.gravity" in j2["status"]
        assert not (coarse / study.RUNS_DIR / "j2.nc").exists()
        assert "J2: skipped" in (coarse / "perturbations.md").read_text()
    else:  # J2 in the kernels: the case ran like the others
        assert j2["status"] == "completed"
        assert float(j2["energy_closure"]) < 1e-3


def test_static_tilt_and_kepler_helpers_against_closed_forms():
    """The study's helpers: the frame rate of the Kepler orbit at perigee and apogee, and the
    static tilt of a short tether in a uniform exponential atmosphere against the leading-order
    balance tan(Theta) = -rho k^2 a^2 (c_b l + c_t l^2/2) / (3 Omega^2 S_2) (docs/model.md 4.14)."""
    from tetherdyn.config import load_scenario

    e = 0.05
    sc = load_scenario("deploy", {"orbit.eccentricity": e, "orbit.semi_major_axis": 6968421.1})
    n = sc.system.orbit_rate
    period = 2 * math.pi / n
    k = study.kepler(sc, np.array([0.0, 0.5 * period]))
    assert k["rate"][0] == pytest.approx(n * (1 + e) ** 2 / (1 - e * e) ** 1.5, rel=1e-12)
    assert k["rate"][1] == pytest.approx(n * (1 - e) ** 2 / (1 - e * e) ** 1.5, rel=1e-9)
    assert k["gradient"][0] == pytest.approx(k["rate"][0] ** 2 + 2 * n * n / (1 - e) ** 3)
    # a 10 km tether, the density nearly uniform (scale height 10^4 km), 100 m^2 plate
    length = 10e3
    overrides = {
        "environment.atmosphere": "exponential",
        "environment.scale_height": 1e10,
        "environment.reference_density": 2e-10,
        "environment.subsatellite_area": 100.0,
    }
    for direction, sign in (("up", -1.0), ("down", 1.0)):
        sc = load_scenario("probe", {**overrides, "system.deployment_direction": direction})
        sy, env = sc.system, sc.environment
        a = sc.orbit.semi_major_axis
        wind = sy.orbit_rate - study.EARTH_ROTATION_RATE
        c_b = 0.5 * env.drag_coefficient_subsatellite * env.subsatellite_area
        c_t = 0.5 * env.drag_coefficient_tether * math.sqrt(4 * sy.cross_section / math.pi)
        s2 = sy.subsatellite_mass * length**2 + sy.linear_density * length**3 / 3
        rho = env.reference_density * math.exp(-(a - study.EARTH_RADIUS - 200e3) / 1e10)
        lead = math.degrees(
            math.atan(
                rho
                * wind**2
                * a**2
                * (c_b * length + c_t * length**2 / 2)
                / (3 * sy.orbit_rate**2 * s2)
            )
        )
        got = study.static_angle(sc, length)
        # docs/model.md: -3.466 deg up, +3.446 deg down (the full balance); the leading order
        # differs from it by the tether's radial extent and the drum offset (under 2 %)
        assert got == pytest.approx(sign * lead, rel=0.02), (direction, got, lead)
        assert abs(got) == pytest.approx(3.466 if direction == "up" else 3.446, rel=5e-3)


@pytest.mark.slow
def test_full_study_on_the_paper_grid(tmp_path):
    """The study on the paper's mesh (about 9 min): the numbers of docs/perturbations.md."""
    study.main(["--full", "--out", str(tmp_path)])
    rows = {k: r for k, r in _rows(tmp_path).items() if not r["status"].startswith("skipped")}
    num = {
        k: {c: float(v) for c, v in r.items() if c not in ("label", "status")}
        for k, r in rows.items()
    }
    base = num["unperturbed"]
    for label, r in num.items():
        assert rows[label]["status"] == "completed", label
        # measured at most 4.5e-6 and 3.2e-5 (the unperturbed run's own Eq. 16: 3.19e-5)
        assert r["energy_closure"] < 2e-5, label
        assert r["eq16_modified"] < 1e-4, label
        # the law still settles, to its own final length (measured 13.9-15.7 h) ...
        assert r["settle_own_h"] < 17.0, label
        # ... where its window-averaged length equation puts it (measured within 12 m)
        assert r["final_length_km"] == pytest.approx(r["balance_length_km"], abs=0.02), label
    for label in FORCED:
        r = num[label]
        # the transient is the unperturbed one (peak libration within 2.2 %, torque 0.2 %) ...
        assert r["peak_libration_deg"] == pytest.approx(base["peak_libration_deg"], rel=0.03)
        assert r["torque_max_Nm"] == pytest.approx(base["torque_max_Nm"], rel=0.02)
        # ... the end state is tilted backward and short of the target
        assert r["final_angle_deg"] > 0.2, label
        assert r["rest_length_km"] < base["rest_length_km"] - 0.02, label
        assert r["mission_end"] > 100 * base["mission_end"], label
    # the rigid static balance gives the tilt (measured 3.4 % and 6.3 % above the run's)
    for label in ("drag, exponential", "electrodynamic, dipole, 1 A"):
        r = num[label]
        assert r["final_angle_deg"] == pytest.approx(r["static_angle_deg"], rel=0.1), label
    # drag shortens the rest by its tilt's tension deficit times a3/a2 (125 m, 334 m)
    assert base["rest_length_km"] - num["drag, exponential"]["rest_length_km"] > 0.1
    assert base["rest_length_km"] - num["drag, NRLMSIS"]["rest_length_km"] > 0.3
    for label, twin in ECCENTRIC.items():
        r, c = num[label], num[twin]
        # the length as on the circle at the same mean motion (0.03 h and 0.28 h later) ...
        assert r["time_to_target_h"] == pytest.approx(c["time_to_target_h"], abs=0.5), label
        assert r["final_length_km"] == pytest.approx(c["final_length_km"], abs=0.01), label
        # ... the libration at the orbit frequency the rigid rod's e sin M (within 0.4 %)
        assert r["forced_libration_deg"] == pytest.approx(r["rigid_forced_deg"], rel=0.02)
        assert r["mission_rise"] > 0.3, label  # M far from monotone (0.64, 2.8 M(0))
