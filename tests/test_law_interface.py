"""The control-law interface and the scheme facts configuration asks for.

* every law's settings accept only that law's keys; a key of another law is refused
  naming the law and listing its settings; a required key names the law;
* switching the law by an override drops the old law's keys; today's scenario files load
  and a scenario's TOML reads back to the same scenario;
* a law added in a test only (a PD length law: Tr cancels the reel force and gravity of
  Eq. 2a and adds a spring and a damper, so l'' = -w^2 (l - l_t) - 2 w l') runs through
  the one compiled stepper without recompiling it and follows its closed-form solution;
* the Courant and transverse limits, the largest accepted step and the accuracy advice
  come from the scheme registry, and the explicit scheme's effective-Courant check is the
  largest eigenvalue of the segment Hessian.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import pytest
from numba import njit
from pydantic import Field

from tetherdyn import ConfigError
from tetherdyn.config import (
    builtin_scenarios,
    control_models,
    load_scenario,
    read_toml,
    scenario_to_toml,
    valid_keys,
)
from tetherdyn.control.base import ControlLaw, LawSettings
from tetherdyn.control.laws import LAWS, register
from tetherdyn.numerics import explicit
from tetherdyn.numerics import schemes as S
from tetherdyn.parameters import Real, Scaling
from tetherdyn.physics import reel
from tetherdyn.results import to_dataset
from tetherdyn.simulate import control_law, simulate

# --------------------------------------------------------------------------------------
# per-law settings
# --------------------------------------------------------------------------------------


def test_a_key_of_another_law_names_the_law_and_lists_its_settings():
    with pytest.raises(ConfigError) as info:
        load_scenario("stationkeep", ['control.law="prescribed_rate"', "control.a2=0.004"])
    assert str(info.value) == (
        "control.a2: not a setting of law 'prescribed_rate' "
        "(its settings: motor_efficiency, power_limit, rate, rate_limit, rate_loop_gain, regenerative_efficiency, target_length, torque_limit)"
    )


def test_a_key_of_another_law_in_a_file_is_refused(tmp_path):
    f = tmp_path / "mixed.toml"
    f.write_text('[control]\nlaw = "prescribed_torque"\ntorque = 20.0\nrate = 1.0\n')
    with pytest.raises(ConfigError) as info:
        load_scenario(f)
    assert info.value.key == "control.rate"
    assert (
        "law 'prescribed_torque' (its settings: motor_efficiency, power_limit, rate_limit, regenerative_efficiency, torque, torque_limit)"
        in info.value.reason
    )


def test_locked_has_only_the_common_settings():
    with pytest.raises(ConfigError) as info:
        load_scenario("stationkeep", ["control.torque=1"])
    assert (
        info.value.reason
        == "not a setting of law 'locked' (its settings: motor_efficiency, power_limit, rate_limit, regenerative_efficiency, torque_limit)"
    )


def test_unknown_law_lists_the_registered_laws():
    with pytest.raises(ConfigError) as info:
        load_scenario("stationkeep", ['control.law="bang_bang"'])
    assert info.value.key == "control.law"
    for name in LAWS:
        assert name in info.value.reason
    assert "\n" not in str(info.value)


def test_a_required_setting_names_the_law_and_its_unit():
    with pytest.raises(ConfigError) as info:
        load_scenario("stationkeep", ['control.law="mission_function"'])
    assert info.value.key == "control.target_length"
    assert info.value.reason.startswith("required by law 'mission_function'")
    assert info.value.reason.endswith("[m]")


def test_a_key_of_no_law_is_an_unknown_key_with_a_suggestion():
    with pytest.raises(ConfigError) as info:
        load_scenario("deploy", ["control.a22=1"])
    assert info.value.key == "control.a22"
    assert "unknown key" in info.value.reason


def test_valid_keys_are_the_keys_of_every_law():
    keys = set(valid_keys())
    for model in control_models().values():
        assert {f"control.{k}" for k in model.model_fields} <= keys
    assert "control.torque_limit" in keys  # common to every law


def test_switching_the_law_drops_the_old_laws_keys():
    """deploy is a mission-function file; prescribed_rate keeps its target_length (a
    key both laws have) as the stop length and drops a1 .. k."""
    sc = load_scenario("deploy", ["control.law=prescribed_rate", "control.rate=5"])
    assert type(sc.control) is LAWS["prescribed_rate"].Settings
    assert sc.control.model_dump() == {
        "law": "prescribed_rate",
        "torque_limit": None,
        "rate_limit": None,
        "power_limit": None,
        "motor_efficiency": 1.0,
        "regenerative_efficiency": 0.0,
        "rate_loop_gain": None,
        "rate": 5.0,
        "target_length": 100e3,
    }
    # a key of the old law given together with the new law is refused by name
    with pytest.raises(ConfigError) as info:
        load_scenario("deploy", ["control.law=prescribed_torque", "control.a2=0.004"])
    assert "law 'prescribed_torque'" in info.value.reason


@pytest.mark.parametrize("name", builtin_scenarios())
def test_scenario_files_load_and_their_toml_reads_back_the_same(name, tmp_path):
    sc = load_scenario(name)
    f = tmp_path / f"{name}.toml"
    f.write_text(scenario_to_toml(sc))
    again = load_scenario(f)
    assert again == sc
    assert set(read_toml(name).get("control", {})) <= set(type(sc.control).model_fields)


def test_results_have_the_mission_function_only_for_a_law_that_has_one():
    short = ["run.duration=60", "numerics.dx=1000", "output.interval=10"]
    for source, has in (("deploy", True), ("stationkeep", False)):
        ds = to_dataset(simulate(load_scenario(source, short)))
        assert ("mission_function" in ds) is has
        assert ds.attrs["control_law"] == load_scenario(source).control.law
        assert ("mission_dissipation" in ds) is True


# --------------------------------------------------------------------------------------
# a law registered in the test only
# --------------------------------------------------------------------------------------

W, TARGET = len(reel.CONTROL), len(reel.CONTROL) + 1


class PDSettings(LawSettings):
    """A PD length law (test only)."""

    law: Literal["pd_length"] = Field("pd_length")
    omega: Real = Field(1e-3, gt=0, json_schema_extra={"unit": "rad/s"})
    target_length: Real = Field(12e3, gt=0, json_schema_extra={"unit": "m"})


@njit(reel.LAW_SIGNATURE)
def pd_torque(c, length, rate, reel_force, mass, gravity, eps_e, r_d, time, dt):
    """Tr/r_D = q - g_r + m_r [w^2 (l - l_t) + 2 w l']: l'' = -w^2 (l - l_t) - 2 w l'."""
    w = c[W]
    return r_d * (reel_force - gravity + mass * (w * w * (length - c[TARGET]) + 2.0 * w * rate))


@dataclass(frozen=True)
class PDLength(ControlLaw):
    omega: float = 0.0
    target_length: float = 0.0

    name = "pd_length"
    Settings = PDSettings
    kinematic = False
    torque_function = staticmethod(pd_torque)

    @classmethod
    def from_settings(cls, settings: Any, scaling: Scaling) -> PDLength:
        return cls(
            omega=scaling.to_dimensionless(settings.omega, "rate"),
            target_length=scaling.to_dimensionless(settings.target_length, "length"),
        )

    def _fill(self, c):
        c[W] = self.omega
        c[TARGET] = self.target_length


@pytest.fixture
def pd_law():
    register(PDLength)
    yield PDLength
    del LAWS[PDLength.name]


def test_a_law_added_in_a_test_runs_through_the_same_compiled_stepper(pd_law):
    """Critically damped, l(t) = l_t + (l0 - l_t)(1 + w t) e^{-w t} from rest at l0 = 10 km.

    The stepper is not compiled again for the new law (one specialization for all), and
    the length follows the closed form to 1e-7 of the 2 km step (measured 3.2e-5 m, 1.6e-8;
    the reel kick is second order in dt = 0.146 s).
    """
    base = [
        "numerics.dx=1000",
        "run.duration=3000",
        "output.interval=100",
        "initial.libration_deg=0",
        "initial.v_amplitude=0",
        "initial.u_factor=1",
    ]
    simulate(load_scenario("stationkeep", [*base, "control.law=prescribed_torque"]))
    compiled = len(explicit.advance.signatures)
    sc = load_scenario("stationkeep", [*base, 'control.law="pd_length"', "control.omega=2e-3"])
    assert type(control_law(sc)) is PDLength
    r = simulate(sc)
    assert r.status == "completed", r.message
    assert len(explicit.advance.signatures) == compiled
    w, lt, l0 = 2e-3, 12e3, 10e3
    t = r.time
    expected = lt + (l0 - lt) * (1 + w * t) * np.exp(-w * t)
    err = np.max(np.abs(r.series["length"] - expected))
    assert err < 1e-7 * abs(lt - l0), err
    assert "mission_function" not in to_dataset(r)  # the law has none


def test_a_law_added_in_a_test_is_validated_by_its_own_settings(pd_law):
    with pytest.raises(ConfigError) as info:
        load_scenario("stationkeep", ['control.law="pd_length"', "control.omega=-1"])
    assert info.value.key == "control.omega"
    with pytest.raises(ConfigError) as info:
        load_scenario("stationkeep", ['control.law="pd_length"', "control.rate=1"])
    assert info.value.reason == (
        "not a setting of law 'pd_length' (its settings: motor_efficiency, omega, power_limit, rate_limit, regenerative_efficiency, target_length, torque_limit)"
    )


# --------------------------------------------------------------------------------------
# scheme facts
# --------------------------------------------------------------------------------------


def test_the_allowed_schemes_are_the_registry():
    with pytest.raises(ConfigError) as info:
        load_scenario("stationkeep", ['numerics.scheme="rk4"'])
    for name in S.SCHEMES:
        assert repr(name) in info.value.reason
    for name in S.SCHEMES:
        assert load_scenario("stationkeep", [f'numerics.scheme="{name}"']).scheme is S.SCHEMES[name]


@pytest.mark.parametrize("name", sorted(S.SCHEMES))
def test_config_refuses_exactly_beyond_the_schemes_largest_step(name):
    """Accepted just below ``largest_step``, refused just above (either limit binds)."""
    sc = load_scenario("retrieve", [f'numerics.scheme="{name}"', "numerics.dx=1000"])
    scheme = sc.scheme
    dt_max = scheme.largest_step(sc.numerics.dx, sc.system.wave_speed, sc.transverse_wave_speed)
    assert math.isfinite(dt_max)
    out = f"output.interval={10 * dt_max}"
    load_scenario(
        "retrieve",
        [
            f'numerics.scheme="{name}"',
            "numerics.dx=1000",
            f"numerics.dt={dt_max * (1 - 1e-9)}",
            out,
        ],
    )
    with pytest.raises(ConfigError) as info:
        load_scenario(
            "retrieve",
            [
                f'numerics.scheme="{name}"',
                "numerics.dx=1000",
                f"numerics.dt={dt_max * (1 + 1e-9)}",
                out,
            ],
        )
    assert info.value.key == "numerics.dt"
    assert f"of the {name} scheme" in info.value.reason


def test_config_asks_the_registry_for_the_limit(monkeypatch):
    halved = dataclasses.replace(S.SCHEMES["explicit"], stability_limit=0.5)
    monkeypatch.setitem(S.SCHEMES, "explicit", halved)
    with pytest.raises(ConfigError) as info:
        load_scenario("stationkeep", ["numerics.courant=0.6"])
    assert "stability limit 0.5 of the explicit scheme" in info.value.reason
    assert load_scenario("stationkeep", ["numerics.courant=0.6", "numerics.unsafe=true"])


def test_step_advice_follows_the_schemes_accuracy_limit():
    for name, scheme in S.SCHEMES.items():
        sc = load_scenario("retrieve", [f'numerics.scheme="{name}"', "numerics.dx=1000"])
        ct = sc.transverse_courant
        assert bool(sc.step_warnings()) is (ct > scheme.accurate_transverse_limit)
    imex = S.SCHEMES["imex"]
    between = 0.5 * (imex.accurate_transverse_limit + imex.transverse_limit)
    base = ['numerics.scheme="imex"', "numerics.dx=1000", "output.interval=60"]
    c_t = load_scenario("retrieve", base).transverse_wave_speed
    sc = load_scenario("retrieve", [*base, f"numerics.dt={between * 1000 / c_t}"])
    assert sc.transverse_courant == pytest.approx(between, rel=1e-12)
    assert sc.step_warnings() and "imex scheme stays stable" in sc.step_warnings()[0]


@pytest.mark.parametrize(("slope", "eps"), [(0.0, 1e-4), (0.1, 2e-3), (0.186, 1e-3), (0.5, 0.0)])
def test_explicit_state_check_is_the_largest_eigenvalue_of_the_segment_hessian(slope, eps):
    """Effective Courant c dt/dx sqrt(lambda_max([[1, t], [t, eps + t^2]])) against 1."""
    scheme = S.SCHEMES["explicit"]
    lam = float(np.linalg.eigvalsh(np.array([[1.0, slope], [slope, eps + slope**2]]))[-1])
    critical = 1.0 / math.sqrt(lam)  # the Courant number at which it reaches the limit
    assert scheme.check_state(critical * (1 - 1e-9), eps, slope, True) == ""
    if slope > 0:
        fault = scheme.check_state(critical * (1 + 1e-9), eps, slope, True)
        assert "effective Courant number" in fault and "\n" not in fault
    assert scheme.check_state(0.999, eps, slope, False) == ""  # the linear strain: speed 1
    assert S.SCHEMES["imex"].check_state(10.0, eps, slope, True) == ""


def test_a_checkpoint_with_every_laws_keys_still_resumes(tmp_path):
    """Checkpoints of earlier versions stored one control table with every law's keys
    (defaults for the other laws); they resume with the chosen law's keys only."""
    import json

    from tetherdyn.simulate import Run

    sc = load_scenario("deploy", ["numerics.dx=1000", "run.duration=120"])
    run = Run(sc)
    run.advance_output()
    path = run.save_checkpoint(tmp_path / "old.ckpt.npz")
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    data = json.loads(str(arrays["scenario_json"]))
    data["control"].update({"torque": 0.0, "rate": 0.0})  # the old flat table
    arrays["scenario_json"] = np.array(json.dumps(data))
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    again = Run.from_checkpoint(path)
    assert again.scenario == sc
    a, b = again.run(), Run(sc).run()
    np.testing.assert_array_equal(a.series["length"], b.series["length"])
