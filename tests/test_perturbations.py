"""The mission-function law under orbital perturbations (docs/perturbations.md).

The study ``examples/perturbations/study.py`` (the runs of
``examples/compare/perturbations.toml``: the paper's deployment downward with drag, the
electrodynamic force, eccentric orbits and their circular twins; and the J2 reference frame at
i = 0, 51.6 and 97 deg, the NRLMSIS drag on e = 0.01 and in the J2 frame, the J2 frame on
the planar kernels refused) is run once on a coarse grid (dx = 2000 m, 2 h;
about a minute, plus the 3-D J2 kernels' compilation when cold), and its results files and
table are checked:

* Eq. (16) as the paper states it, M(t) - M(0) = -k int l'^2 dt, holds on a circle without
  forces to the grid's own error; with drag or the electrodynamic force M gains
  a3 W_force / (E_T A_T L), and on an eccentric orbit and in the J2 frame a3 / (E_T A_T L)
  times the frame's work and the law's equilibrium mismatch (``mission_perturbation``). The modified balance is
  checked against the perturbation term itself: the grid's error of Eq. (16) is the same in a
  run and in its unperturbed twin, so their difference leaves the term to within 1 % of it;
* the energy balance H_hat(t) - H_hat(0) + W_reel - E_in = W_force + W_frame closes in every run;
* on an eccentric orbit M is no longer monotone (the law's guarantee is lost);
* in the J2 frame the tether stays in the plane at i = 0 and leaves it at i = 51.6 and 97 deg
  with the rigid rod's forced out-of-plane libration (5/2) J2 (R_E/a)^2 sin 2i;
* a refused case (the J2 frame on the planar kernels) is skipped with the refusal as its note;
* the drag on the eccentric and J2 orbits does work beside the frame's.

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
J2 = ("J2, i = 0", "J2, i = 51.6 deg", "J2, i = 97 deg")
#: the NRLMSIS drag on the eccentric orbit and in the J2 frame (two perturbations at once)
COMBINED = ("eccentric, e = 0.01, drag, NRLMSIS", "J2, i = 51.6 deg, drag, NRLMSIS")
J2_INCLINED = {"J2, i = 51.6 deg": 51.6, "J2, i = 97 deg": 97.0}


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
    assert len(ran) >= 12
    for r in ran:
        assert r["status"] == "completed", r
        # H_hat(t) - H_hat(0) + W_reel - E_in = W_force + W_frame (measured <= 1.8e-4 of the
        # swing of H_hat on this grid)
        assert float(r["energy_closure"]) < 1e-3, r["label"]
    for label in (*FORCED, *J2):  # the forces and the J2 frame do work; it enters the balance
        assert abs(float(rows[label]["perturbation_work_J"])) > 1e3, label


def test_eq16_as_stated_holds_only_without_perturbations(coarse):
    rows = _rows(coarse)
    for label in ("unperturbed", *ECCENTRIC.values()):
        # the grid's own error of Eq. (16) (2.5e-4 of int k l'^2 dt at dx = 2000 m)
        assert float(rows[label]["eq16_stated"]) < 1e-3, label
        assert float(rows[label]["perturbation_share"]) == 0.0
    for label in (*FORCED, *ECCENTRIC, *J2):
        assert float(rows[label]["eq16_modified"]) < 1e-3, label
    for label in FORCED:  # 0.2-0.3 % of the dissipation over 2 h: above the grid's error
        assert float(rows[label]["eq16_stated"]) > 5 * float(rows[label]["eq16_modified"])
    for label in J2:  # 1.1-2.7 % of the dissipation over 2 h (the grid's error 2.5e-4)
        assert float(rows[label]["eq16_stated"]) > 20 * float(rows[label]["eq16_modified"])
    # on the eccentric orbits the stated law misses by 19 % and 64 % of int k l'^2 dt (2 h)
    for label in ECCENTRIC:
        assert float(rows[label]["eq16_stated"]) > 0.1, label


@pytest.mark.parametrize("label", [*FORCED, *ECCENTRIC, *J2])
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
    # within 1 % of the term (measured 0.23-0.51 % with the forces, 0.01 % eccentric,
    # 0.01-0.04 % in the J2 frame, 2 h)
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


def test_the_j2_frame_enters_m_through_the_laws_equilibrium(coarse):
    """In the J2 frame the law's Q_e follows omega_Z(t) while the reel equation and the inflow
    see S_XX(t) and H_hat_e the frame at t = 0: the frame's work alone leaves 19-50 % of the
    term unexplained (measured over 2 h); with the law's equilibrium mismatch it closes."""
    c = _series(coarse, "unperturbed")
    for label in J2:
        path = coarse / study.RUNS_DIR / f"{study.slugify(label)}.nc"
        with study.open_results(path) as ds:
            work = np.asarray(ds["frame_work"].values + ds["force_work"].values, dtype=float)
            sc = study.build_scenario(study.tomllib.loads(str(ds.attrs["scenario_toml"])))
        s = _series(coarse, label)
        frame_only = sc.control.a3 * work / sc.system.scaling.unit("energy")
        twin = np.interp(s["time"], c["time"], c["departure"])
        scale = float(np.max(np.abs(s["perturbation"])))
        assert np.max(np.abs(s["departure"] - frame_only - twin)) > 0.1 * scale, label


def test_j2_out_of_plane_libration_is_the_rigid_rods_forced_one(coarse):
    """At i = 0 the J2 frame has omega_X = S_XZ = S_YZ = 0: the tether stays in the plane
    exactly. Inclined, the frame drives the out-of-plane libration at the orbit frequency,
    phi'' + 4 n^2 phi = S_XZ = (15/2) J2 (R_E/a)^2 n^2 sin(2i) sin u, forced amplitude
    (5/2) J2 (R_E/a)^2 sin 2i (0.140 deg at 51.6 deg, 0.035 deg at 97 deg); started in the
    plane the free libration at 2 n joins it, up to 1.30 times that for the rigid rod."""
    rows = _rows(coarse)
    s = study.study_metrics(coarse / study.RUNS_DIR / "j2_i_0.nc", 1800.0)[1]
    assert np.all(s["out_of_plane"] == 0.0)
    assert float(rows["J2, i = 0"]["peak_out_of_plane_deg"]) == 0.0
    for label, inclination in J2_INCLINED.items():
        r = {k: float(v) for k, v in rows[label].items() if k not in ("label", "status")}
        rigid = r["rigid_out_of_plane_deg"]
        assert rigid == pytest.approx(
            math.degrees(
                2.5
                * study.EARTH_J2
                * (study.EARTH_RADIUS / 6620e3) ** 2
                * abs(math.sin(2 * math.radians(inclination)))
            )
        )
        # measured 1.2 % and 1.6 % above the rigid rod over the last 0.5 h of 2 h
        assert r["out_of_plane_orbit_deg"] == pytest.approx(rigid, rel=0.05), label
        # measured 1.11 times it: above the forced amplitude, within the rigid start's 1.30
        assert rigid < r["peak_out_of_plane_deg"] < 1.3 * rigid, label


def test_a_refused_case_is_skipped_with_the_refusal_as_its_note(coarse):
    """The J2 frame on the planar kernels is refused (the frame turns the tether out of the
    plane): the study skips it, with the scenario's refusal as its note, and writes no
    results file."""
    rows = _rows(coarse)
    refused = rows["J2, planar"]
    assert refused["status"].startswith("skipped")
    assert "numerics.dimensions" in refused["status"] and "j2" in refused["status"]
    assert not (coarse / study.RUNS_DIR / "j2_planar.nc").exists()
    assert "J2, planar: skipped" in (coarse / "perturbations.md").read_text()


def test_drag_on_the_eccentric_and_j2_orbits_does_work_in_the_balance(coarse):
    """The NRLMSIS drag on the e = 0.01 orbit and in the J2 frame: both runs complete (their
    balance, with the drag's and the frame's work, closes in the test above) and the drag
    does work of its own (``drag_work``, against the motion in the frame) beside the
    frame's."""
    rows = _rows(coarse)
    for label in COMBINED:
        assert rows[label]["status"] == "completed", rows[label]
        with study.open_results(coarse / study.RUNS_DIR / f"{study.slugify(label)}.nc") as ds:
            drag = float(ds["drag_work"].values[-1])
            frame = float(ds["frame_work"].values[-1])
        assert abs(drag) > 10.0, (label, drag)
        assert abs(frame) > 1e3, (label, frame)


def test_j2_frame_helper_against_first_order_j2():
    """The study's J2 frame (the kernels' table) against the first-order J2 closed forms of
    ``rigid_out_of_plane``: omega_X = -(3/2) c n sin(2i) sin u, S_XZ = (15/2) c n^2 sin(2i)
    sin u and the mean of S_XX - 3 omega_Z^2 (the reel's radial coefficient less the law's)
    3 c n^2 (1 - (3/2) sin^2 i), c = J2 (R_E/a)^2, over one orbit (no kernel run)."""
    from tetherdyn.config import load_scenario

    for inclination in (0.0, 51.6, 97.0):
        sc = load_scenario(
            "probe",
            {
                "environment.atmosphere": "none",
                "orbit.gravity": "j2",
                "orbit.inclination_deg": inclination,
                "run.duration": 5400.0,
            },
        )
        n = sc.system.orbit_rate
        c = study.EARTH_J2 * (study.EARTH_RADIUS / sc.orbit.semi_major_axis) ** 2
        t = np.arange(0.0, 2 * math.pi / n, 10.0)
        f = study.j2_frame(sc, t)
        s2i = math.sin(2 * math.radians(inclination))
        if inclination == 0.0:
            assert np.all(f["omega_x"] == 0.0) and np.all(f["s_xz"] == 0.0)
        else:  # the deployment is downward: the kernels' X is -X of the orbital frame
            su = np.sin(f["mean_anomaly"])
            assert np.max(np.abs(f["omega_x"] - 1.5 * c * n * s2i * su)) < 0.02 * 1.5 * c * n
            assert np.max(np.abs(f["s_xz"] + 7.5 * c * n * n * s2i * su)) < 0.02 * 7.5 * c * n * n
        mean = np.mean(f["gradient"] - 3 * f["rate"] ** 2) / (3 * n * n)
        assert mean == pytest.approx(
            c * (1 - 1.5 * math.sin(math.radians(inclination)) ** 2), abs=0.02 * c
        )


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
    """The study on the paper's mesh (about 10 min): the numbers of docs/perturbations.md."""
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
        # the law still settles, to its own final length (measured 13.9-15.7 h), but for the
        # drag on the eccentric and J2 orbits (measured 19.97 h and not within 20 h) ...
        if label in COMBINED:
            assert not r["settle_own_h"] < 17.0, label
            assert r["vibration_v_m"] > 3 * num["drag, NRLMSIS"]["vibration_v_m"], label
        else:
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
    # the J2 frame: in the plane exactly at i = 0; inclined, the rigid rod's forced
    # out-of-plane libration (measured within 0.3 % and 0.6 %)
    assert num["J2, i = 0"]["peak_out_of_plane_deg"] == 0.0
    for label in J2_INCLINED:
        r = num[label]
        assert r["out_of_plane_orbit_deg"] == pytest.approx(r["rigid_out_of_plane_deg"], rel=0.02)
    for label in J2:
        r = num[label]
        # the rest moves by the first-order (a3/a2) c (1 - 3/2 sin^2 i) Q_e L / (E_T A_T)
        # (+915, +72, -437 m; measured +926, +76, -433 m from the unperturbed final length)
        shift = 1e3 * (r["final_length_km"] - base["final_length_km"])
        assert shift == pytest.approx(r["j2_rest_shift_m"], abs=20.0), label
        # M is not positive definite in the J2 frame (measured -0.10 to -0.03 M(0) at the end)
        assert r["mission_end"] < 0.0, label
