"""Scenario configuration: refused inputs name their key, overrides, immutability, dt/courant."""

from __future__ import annotations

import math

import numpy as np
import pydantic
import pytest

import tetherdyn
from conftest import scenario
from tetherdyn import ConfigError
from tetherdyn.config import PAPER_DT, build_scenario, load_scenario, valid_keys
from tetherdyn.simulate import simulate

# (overrides, offending key): bad inputs that must be refused
BAD_OVERRIDES = [
    (["initial.length=-5"], "initial.length"),  # negative length
    (["initial.length=200km"], "initial.length"),  # longer than the 130 km tether
    (["initial.length=130km"], "initial.length"),  # the whole tether: nothing left on the drum
    (["numerics.courant=1.5"], "numerics.courant"),  # above the stability limit
    (["numerics.dt=0.04"], "numerics.dt"),  # the same, given as a time step (Courant 1.09)
    (["numerics.dxx=100"], "numerics.dxx"),  # unknown key
    (["run.duration=abc"], "run.duration"),  # wrong type
    (["run.duration=-1"], "run.duration"),
    (["initial.libration_deg=90"], "initial.libration_deg"),
    (["numerics.dx=abc"], "numerics.dx"),
]


@pytest.mark.parametrize(("overrides", "key"), BAD_OVERRIDES)
def test_bad_override_raises_config_error_naming_the_key(overrides, key):
    with pytest.raises(ConfigError) as info:
        load_scenario("stationkeep", overrides)
    assert info.value.key == key
    assert str(info.value).startswith(f"{key}: ")
    assert info.value.reason


@pytest.mark.parametrize(("overrides", "key"), BAD_OVERRIDES)
def test_bad_dict_override_raises_the_same(overrides, key):
    k, _, text = overrides[0].partition("=")
    value: object = text
    try:
        value = float(text)
    except ValueError:
        pass
    with pytest.raises(ConfigError) as info:
        load_scenario("stationkeep", {k: value})
    assert info.value.key == key


def test_config_error_is_a_value_error_and_a_tetherdyn_error():
    assert issubclass(ConfigError, ValueError)
    assert issubclass(ConfigError, tetherdyn.TetherdynError)


def test_courant_limit_message_gives_the_allowed_range():
    with pytest.raises(ConfigError) as info:
        load_scenario("stationkeep", ["numerics.courant=1.5"])
    assert "1.5" in info.value.reason
    assert "limit 1" in info.value.reason


def test_malformed_toml_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[initial]\nlength = = 3\n")
    with pytest.raises(ConfigError) as info:
        load_scenario(bad)
    assert info.value.key == "scenario"
    assert "bad.toml" in info.value.reason
    assert "line 2" in info.value.reason


def test_missing_file_and_unknown_scenario(tmp_path):
    with pytest.raises(ConfigError) as info:
        load_scenario(tmp_path / "nope.toml")
    assert info.value.key == "scenario"
    with pytest.raises(ConfigError) as info:
        load_scenario("no_such_builtin")
    assert info.value.key == "scenario"
    assert "stationkeep" in info.value.reason  # lists the built-in scenarios


@pytest.mark.parametrize(
    ("typo", "meant"),
    [
        ("numerics.dxx", "numerics.dx"),
        ("initial.lenght", "initial.length"),
        ("run.duratoin", "run.duration"),
        ("numerics.courrant", "numerics.courant"),
        ("output.probe_distanse", "output.probe_distance"),
    ],
)
def test_unknown_key_suggests_the_closest_valid_key(typo, meant):
    assert meant in valid_keys()
    with pytest.raises(ConfigError) as info:
        load_scenario("stationkeep", [f"{typo}=1"])
    assert info.value.key == typo
    assert f"did you mean {meant!r}" in info.value.reason


def test_unknown_key_in_a_file_names_it_and_suggests(tmp_path):
    f = tmp_path / "typo.toml"
    f.write_text("[initial]\nlenght = 5000.0\n")
    with pytest.raises(ConfigError) as info:
        load_scenario(f)
    assert info.value.key == "initial.lenght"
    assert "'initial.length'" in info.value.reason


def test_unknown_section_in_a_file(tmp_path):
    f = tmp_path / "section.toml"
    f.write_text("[numeric]\ndx = 250.0\n")
    with pytest.raises(ConfigError) as info:
        load_scenario(f)
    assert info.value.key == "numeric"
    assert "numerics" in info.value.reason


def test_dt_and_courant_together_in_a_file_is_refused(tmp_path):
    f = tmp_path / "both.toml"
    f.write_text("[numerics]\ndt = 0.01\ncourant = 0.5\n")
    with pytest.raises(ConfigError) as info:
        load_scenario(f)
    assert info.value.key == "numerics.courant"


def test_scenarios_are_immutable():
    sc = load_scenario("stationkeep")
    for obj, field, value in [
        (sc, "name", "other"),
        (sc.initial, "length", 5e3),
        (sc.numerics, "dx", 100.0),
        (sc.run, "duration", 1.0),
        (sc.system, "subsatellite_mass", 1.0),
    ]:
        before = getattr(obj, field)
        with pytest.raises((pydantic.ValidationError, TypeError, AttributeError)):
            setattr(obj, field, value)
        assert getattr(obj, field) == before


def test_overrides_do_not_touch_the_builtin_scenario():
    a = load_scenario("stationkeep", ["initial.length=50km"])
    b = load_scenario("stationkeep")
    assert a.initial.length == 50e3
    assert b.initial.length == 10e3


@pytest.mark.parametrize(
    ("override", "attr", "expected"),
    [
        ("initial.length=100km", ("initial", "length"), 100e3),
        ("initial.length=7.5km", ("initial", "length"), 7500.0),
        ("initial.length=6500 m", ("initial", "length"), 6500.0),
        ("initial.length=1e5", ("initial", "length"), 100e3),
        ("numerics.dx=0.125km", ("numerics", "dx"), 125.0),
        ("output.probe_distance=2.5km", ("output", "probe_distance"), 2500.0),
        ("initial.v_amplitude=50cm", ("initial", "v_amplitude"), 0.5),
        ("run.duration=2h", ("run", "duration"), 7200.0),
        ("run.duration=90min", ("run", "duration"), 5400.0),
    ],
)
def test_overrides_accept_unit_suffixes(override, attr, expected):
    sc = load_scenario("stationkeep", [override])
    section, field = attr
    assert getattr(getattr(sc, section), field) == pytest.approx(expected, rel=1e-15)


def test_unknown_unit_is_refused():
    with pytest.raises(ConfigError) as info:
        load_scenario("stationkeep", ["initial.length=10 miles"])
    assert info.value.key == "initial.length"


def test_dt_and_courant_are_equivalent():
    sc_dt = scenario({"numerics.dt": PAPER_DT})
    c = sc_dt.system.wave_speed
    sc_c = scenario({"numerics.courant": PAPER_DT * c / 250.0})
    assert sc_dt.dt == pytest.approx(sc_c.dt, rel=1e-14)
    assert sc_dt.courant == pytest.approx(sc_c.courant, rel=1e-14)
    # docs/model.md, correction E9: dt = 0.0365 s at dx = 250 m is Courant 0.9974 (the paper rounds to 0.998)
    assert sc_dt.courant == pytest.approx(0.9974, abs=5e-5)
    # the shipped scenario states its step as that Courant number
    assert load_scenario("stationkeep").dt == pytest.approx(PAPER_DT, rel=1e-12)
    # and the two runs are the same run
    short = {"run.duration": 60.0, "output.interval": 1.0, "output.snapshot_interval": 60.0}
    r_dt = simulate(scenario({"numerics.dt": PAPER_DT, **short}))
    r_c = simulate(scenario({"numerics.courant": PAPER_DT * c / 250.0, **short}))
    assert r_dt.attrs["steps"] == r_c.attrs["steps"]
    for name in ("u_subsatellite", "libration", "modified_hamiltonian"):
        np.testing.assert_allclose(r_dt.series[name], r_c.series[name], rtol=1e-10, atol=1e-15)


def test_later_override_of_the_step_wins():
    sc = load_scenario("stationkeep", ["numerics.dt=0.01", "numerics.courant=0.5"])
    assert sc.courant == pytest.approx(0.5, rel=1e-14)
    sc = load_scenario("stationkeep", ["numerics.courant=0.5", "numerics.dt=0.01"])
    assert sc.dt == 0.01


def test_courant_scales_dt_with_dx():
    a = load_scenario("stationkeep", ["numerics.courant=0.5", "numerics.dx=125"])
    b = load_scenario("stationkeep", ["numerics.courant=0.5", "numerics.dx=250"])
    assert a.dt == pytest.approx(b.dt / 2, rel=1e-14)
    assert a.dt == pytest.approx(0.5 * 125.0 / a.system.wave_speed, rel=1e-14)


def test_build_scenario_from_nested_dict():
    sc = build_scenario({"initial": {"length": "20km"}, "numerics": {"courant": 0.5}})
    assert sc.initial.length == 20e3
    assert math.isclose(sc.courant, 0.5)
    with pytest.raises(ConfigError) as info:
        build_scenario({"initial": {"length": -1.0}})
    assert info.value.key == "initial.length"


@pytest.mark.parametrize(
    "override", ["run.duration=true", "initial.u_factor=false", "system.subsatellite_mass=true"]
)
def test_boolean_is_not_a_number(override):
    """pydantic's lax mode would read a TOML boolean as 1.0 or 0.0; it is refused."""
    with pytest.raises(ConfigError) as info:
        load_scenario("stationkeep", [override])
    assert info.value.key == override.split("=")[0]
    assert "boolean" in info.value.reason


def test_a_folder_named_like_a_builtin_scenario_does_not_shadow_it(tmp_path, monkeypatch):
    """An output folder called ``deploy`` in the working directory: ``deploy`` is still the
    built-in scenario; a folder of another name is refused as a directory, one line."""
    from tetherdyn.config import load_scenario
    from tetherdyn.errors import ConfigError

    monkeypatch.chdir(tmp_path)
    (tmp_path / "deploy").mkdir()
    (tmp_path / "results").mkdir()
    assert load_scenario("deploy").name == "deploy"
    with pytest.raises(ConfigError, match="is a directory"):
        load_scenario("results")
