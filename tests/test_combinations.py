"""Combinations of the orbit, environment, dimension and scheme options, end to end.

Every option of ``[orbit]`` (circular, eccentric, the J2 frame), ``[environment]`` (no air,
the exponential and NRLMSIS atmospheres; no field, the aligned dipole and IGRF with a
current), ``system.deployment_direction``, ``numerics.dimensions`` and ``numerics.scheme``
on a pairwise-covering subset (every pair of options in at least one case), on a coarse
grid for a few hundred steps (docs/environment.md, section "Which combinations run"):

* each case completes, every series is finite, and the energy balance of docs/model.md
  sections 4.14-4.17,
  H_hat(t) - H_hat(0) + reel_work - energy_inflow = force_work + frame_work,
  closes within 1e-5 of the energy scale of the motion (max |H_hat - H_hat_e| and the
  largest work term).  Why 1e-5: the residual is the time integration's own bounded
  energy error, O(dt^2); on this grid (dx = 1000 m, dt = 0.146 s) it is 4e-7 of the scale
  for the unperturbed circle and at most 7e-7 with drag, the Lorentz force and the frame's
  work (docs/model.md 4.14-4.16; measured here: at most 3e-8 over these short runs); a
  work term left out of the balance or counted twice is at least 10x that tolerance
  (checked: each case's own work terms are >= 10 tolerances);
* while the reel moves (deployment, retrieval), the moving boundary's own residual (first
  order in dx, 6.4e-4 of the reel work at dx = 1000 m) is subtracted: the residual with
  the environment minus that of the same run without it halves with dx;
* the combinations the kernels cannot integrate are refused by ``tetherdyn run`` before
  any work: exit code 2, one line naming the key.

The IMEX cases with a force term or a moving frame are ``slow``: each is a kernel
variant of its own, about 2 min to compile cold.
"""

from __future__ import annotations

import contextlib

import numpy as np
import pytest
from typer.testing import CliRunner

from tetherdyn.cli import app
from tetherdyn.config import load_scenario
from tetherdyn.control.laws import law_for
from tetherdyn.errors import ConfigError
from tetherdyn.simulate import simulate

ORBIT = {
    "circular": [],
    "eccentric": ["orbit.eccentricity=0.02", "orbit.true_anomaly_deg=90"],
    "j2": ['orbit.gravity="j2"', "orbit.inclination_deg=51.6"],
}
ATMOSPHERE = {
    "none": [],
    "exponential": ['environment.atmosphere="exponential"', "environment.subsatellite_area=100"],
    "nrlmsis": ['environment.atmosphere="nrlmsis"', "environment.subsatellite_area=100"],
}
FIELD = {
    "none": [],
    "dipole": ['environment.magnetic_field="dipole"', "environment.current=3"],
    "igrf": ['environment.magnetic_field="igrf"', "environment.current=3"],
}
#: 200 explicit steps of 0.146 s on dx = 1000 m (10 nodes on the 10 km tether), a record
#: every 20 steps; IMEX: 40 steps of 0.5 s
COARSE = ["numerics.dx=1000", "numerics.dt=0.146", "output.interval=2.92", "run.duration=29.2"]
COARSE_IMEX = ["numerics.dx=1000", "numerics.dt=0.5", "output.interval=2", "run.duration=20"]
TOLERANCE = 1e-5

#: (orbit, atmosphere, field, direction, dimensions, scheme): every pair of the options
#: of the first five in at least one explicit case; each option on the IMEX scheme too
CASES = [
    ("circular", "none", "none", "up", "auto", "explicit"),
    ("circular", "exponential", "dipole", "down", "3", "explicit"),
    ("circular", "nrlmsis", "igrf", "up", "auto", "explicit"),
    ("eccentric", "none", "dipole", "up", "3", "explicit"),
    ("eccentric", "exponential", "igrf", "down", "auto", "explicit"),
    ("eccentric", "nrlmsis", "none", "down", "auto", "explicit"),
    ("j2", "none", "igrf", "down", "3", "explicit"),
    ("j2", "exponential", "none", "up", "auto", "explicit"),
    ("j2", "nrlmsis", "dipole", "up", "auto", "explicit"),
    ("circular", "exponential", "none", "up", "3", "explicit"),
    ("eccentric", "nrlmsis", "igrf", "up", "3", "explicit"),
    ("circular", "none", "none", "up", "auto", "imex"),
    ("circular", "none", "none", "down", "3", "imex"),
    pytest.param("circular", "nrlmsis", "dipole", "up", "auto", "imex", marks=pytest.mark.slow),
    pytest.param("eccentric", "exponential", "igrf", "down", "3", "imex", marks=pytest.mark.slow),
    pytest.param("j2", "nrlmsis", "none", "up", "auto", "imex", marks=pytest.mark.slow),
]


def _overrides(orbit, atmosphere, field, direction, dimensions, scheme):
    over = [*ORBIT[orbit], *ATMOSPHERE[atmosphere], *FIELD[field]]
    over += [f'system.deployment_direction="{direction}"', f'numerics.dimensions="{dimensions}"']
    over += [f'numerics.scheme="{scheme}"']
    return over + (COARSE if scheme == "explicit" else COARSE_IMEX)


def _balance(r):
    """(residual series, energy scale) of the balance of docs/model.md 4.14-4.17, J."""
    s = r.series
    h = s["modified_hamiltonian"]
    residual = (h - h[0]) + s["reel_work"] - s["energy_inflow"] - s["force_work"] - s["frame_work"]
    scale = max(
        float(np.max(np.abs(h - s["equilibrium_hamiltonian"]))),
        *(float(np.max(np.abs(s[k]))) for k in ("reel_work", "force_work", "frame_work")),
    )
    return residual, scale


def _finite(r):
    """Every series is finite (M is NaN, and not saved, for a law without one)."""
    skip = set() if law_for(r.scenario.control).has_mission_function else {"mission_function"}
    bad = [k for k, v in r.series.items() if k not in skip and not np.all(np.isfinite(v))]
    assert not bad, bad


@pytest.mark.parametrize(
    ("orbit", "atmosphere", "field", "direction", "dimensions", "scheme"), CASES
)
def test_stationkeeping_combination_runs_and_balances(orbit, atmosphere, field, direction, dimensions, scheme):  # fmt: skip
    """Each combination completes with finite series, the 3-D kernels when asked or needed,
    and H_hat - H_hat(0) = force_work + frame_work within 1e-5 of the energy scale, with
    every work term it has >= 10 tolerances (so that leaving one out fails)."""
    sc = load_scenario(
        "stationkeep", _overrides(orbit, atmosphere, field, direction, dimensions, scheme)
    )
    expected_3d = dimensions == "3" or orbit == "j2" or field == "igrf"
    assert sc.dimensions == (3 if expected_3d else 2)
    r = simulate(sc)
    assert r.status == "completed", r.message
    _finite(r)
    residual, scale = _balance(r)
    tol = TOLERANCE * scale
    assert np.max(np.abs(residual)) <= tol, (np.max(np.abs(residual)) / scale, scale)
    if atmosphere != "none" or field != "none":
        assert abs(r["force_work"][-1]) >= 10 * tol, (r["force_work"][-1], tol)
    else:
        assert np.all(r["force_work"] == 0.0)
    if orbit != "circular":
        assert np.max(np.abs(r["frame_work"])) >= 10 * tol, (r["frame_work"], tol)
    else:
        assert np.all(r["frame_work"] == 0.0)


@pytest.mark.parametrize(
    ("source", "over", "dx"),
    [
        (
            "deploy",
            [
                *ORBIT["eccentric"],
                *ATMOSPHERE["exponential"],
                *FIELD["dipole"],
                'numerics.dimensions="3"',
            ],
            1000.0,
        ),
        (
            "deploy",
            [
                *ORBIT["j2"],
                *ATMOSPHERE["nrlmsis"],
                *FIELD["igrf"],
                'system.deployment_direction="down"',
            ],
            1000.0,
        ),
        ("retrieve", [*ORBIT["eccentric"], *ATMOSPHERE["nrlmsis"], *FIELD["igrf"]], 2000.0),
        (
            "retrieve",
            [*ATMOSPHERE["exponential"], *FIELD["dipole"], 'system.deployment_direction="down"'],
            2000.0,
        ),
    ],
)
def test_moving_reel_combination_balances_to_the_boundary_error(source, over, dx):
    """Deployment and retrieval under drag and the Lorentz force, on the eccentric and J2
    orbits: completes with finite series, and the balance's residual minus that of the same
    run without the environment's forces is the moving boundary's discretization error: it
    halves with dx (first order, as the boundary's own residual, 6.4e-4 of the reel work at
    dx = 1000 m; measured 0.195, 0.105, 0.051 J at dx = 1000, 500, 250 m for 3 A in the
    dipole, of 13 J of Lorentz work; at most 1.04e-4 of the reel work here), while the
    environment's work is at least 5 times it: work left out would not halve."""

    def difference(spacing):
        dt = 0.146 * spacing / 1000.0
        grid = [f"numerics.dx={spacing}", f"numerics.dt={dt}", "output.interval=2.92", "run.duration=29.2"]  # fmt: skip
        off = ['environment.atmosphere="none"', 'environment.magnetic_field="none"', "environment.current=0"]  # fmt: skip
        runs = []
        for extra in ([], off):
            r = simulate(load_scenario(source, [*over, *grid, *extra]))
            assert r.status == "completed", r.message
            _finite(r)
            runs.append(r)
        (res_f, _), (res_0, _) = _balance(runs[0]), _balance(runs[1])
        return float(np.max(np.abs(res_f - res_0))), runs[0]

    coarse, r = difference(dx)
    fine, _ = difference(dx / 2)
    scale = float(np.max(np.abs(r["reel_work"])))
    assert fine <= 0.7 * coarse, (coarse, fine)
    assert abs(r["force_work"][-1]) >= 5 * coarse, (r["force_work"][-1], coarse)
    assert coarse <= 2e-4 * scale, coarse / scale


# --------------------------------------------------------------------------------------
# refused combinations: one line, exit code 2, naming the key
# --------------------------------------------------------------------------------------

REFUSED = [
    (['orbit.gravity="j2"', 'numerics.dimensions="2"'], "numerics.dimensions"),
    (
        [
            'environment.atmosphere="exponential"',
            "orbit.inclination_deg=51.6",
            'numerics.dimensions="2"',
        ],
        "numerics.dimensions",
    ),
    (
        ['environment.magnetic_field="igrf"', "environment.current=1", 'numerics.dimensions="2"'],
        "numerics.dimensions",
    ),
    (["environment.current=1"], "environment.current"),
    (['environment.atmosphere="nrlmsis"', 'orbit.epoch="1950-01-01T00:00:00"'], "orbit.epoch"),
    (
        [
            'environment.magnetic_field="igrf"',
            "environment.current=1",
            'orbit.epoch="2031-01-01T00:00:00"',
        ],
        "orbit.epoch",
    ),
    (
        ['environment.atmosphere="nrlmsis"', "orbit.semi_major_axis=7500000"],
        "orbit.semi_major_axis",
    ),
]


@pytest.mark.parametrize(("over", "key"), REFUSED)
def test_refused_combination_is_one_line_exit_two(tmp_path, over, key):
    """``tetherdyn run`` refuses before any work: exit code 2, one line
    ``tetherdyn: error: KEY: ...``, and no results file."""
    args = ["run", "stationkeep", "-q", "--out", str(tmp_path / "r.nc")]
    for item in [*COARSE, *over]:
        args += ["--set", item]
    with contextlib.chdir(tmp_path):
        result = CliRunner().invoke(app, args)
    assert result.exit_code == 2, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"tetherdyn: error: {key}: "), lines[0]
    assert not (tmp_path / "r.nc").exists()


def test_a_held_tether_below_the_orbit_is_checked_at_its_own_length():
    """A locked reel holds the initial length: a 10 km tether hanging from a 109 km perigee
    (e = 0.02) runs with drag, where the check once took the whole 130 km tether as its
    reach and refused it; one that would reach the ground is still refused."""
    over = ["orbit.eccentricity=0.02", 'environment.atmosphere="exponential"', 'system.deployment_direction="down"']  # fmt: skip
    sc = load_scenario("stationkeep", over)
    assert sc.longest_length == sc.initial.length
    with pytest.raises(ConfigError, match="reach the ground"):
        load_scenario("stationkeep", [*over, "initial.length=112km", "numerics.dx=2000"])


def test_a_current_without_a_field_is_refused():
    """environment.current acts only in a field: with magnetic_field = "none" it once ran
    silently without any electrodynamic force; now it is refused naming the key."""
    with pytest.raises(ConfigError, match=r"environment\.current"):
        load_scenario("stationkeep", ["environment.current=5"])
    sc = load_scenario("stationkeep", ['environment.magnetic_field="dipole"', "environment.current=5"])  # fmt: skip
    assert [f.kind for f in sc.environment_terms] == ["electrodynamic"]
