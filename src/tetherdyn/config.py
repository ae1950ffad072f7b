"""Scenarios: TOML files and ``--set`` overrides -> validated, immutable parameter objects.

A scenario has the sections ``[system] [initial] [control] [numerics] [run] [output]``,
all in SI units (angles in degrees where the key says ``_deg``).  Every value is
checked when the scenario is built; a refused value raises :class:`ConfigError`
naming the key and the allowed range.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    model_validator,
)

from .errors import ConfigError
from .parameters import Length, Real, SystemParameters
from .units import parse_time

Time = Annotated[float, BeforeValidator(parse_time)]

#: The paper's time step (s) on its grid of dx = PAPER_DX (Courant number 0.9974).
PAPER_DT = 0.0365
#: The paper's node spacing (m).
PAPER_DX = 250.0


class _Section(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class InitialState(_Section):
    """Initial state (Eqs. 20-21)."""

    length: Length = Field(
        10e3,
        gt=0,
        allow_inf_nan=False,
        description="Deployed unstretched tether length l",
        json_schema_extra={"unit": "m"},
    )
    length_rate: Real = Field(
        0.0, allow_inf_nan=False, description="Reel-out rate l'", json_schema_extra={"unit": "m/s"}
    )
    libration_deg: Real = Field(
        0.0,
        gt=-90,
        lt=90,
        allow_inf_nan=False,
        description="Libration angle Theta from the local vertical",
        json_schema_extra={"unit": "deg"},
    )
    libration_rate: Real = Field(
        0.0,
        allow_inf_nan=False,
        description="Libration rate Theta'",
        json_schema_extra={"unit": "rad/s"},
    )
    u_factor: Real = Field(
        1.0,
        ge=0,
        le=10,
        allow_inf_nan=False,
        description="Longitudinal displacement as a multiple of the static elongation u_e",
        json_schema_extra={"unit": "1"},
    )
    v_amplitude: Length = Field(
        0.0,
        allow_inf_nan=False,
        description="Amplitude of v = A sin(pi x / l)",
        json_schema_extra={"unit": "m"},
    )
    v_modes: tuple[Real, ...] = Field(
        (),
        description="Amplitudes A_n of v = sum A_n sin(n pi x / l), n = 1, 2, ... (replaces v_amplitude)",
        json_schema_extra={"unit": "m"},
    )

    @model_validator(mode="after")
    def _modes(self) -> InitialState:
        if self.v_modes and self.v_amplitude != 0.0:
            raise ConfigError(
                "initial.v_modes", "give either initial.v_amplitude or initial.v_modes, not both"
            )
        if any(not math.isfinite(a) for a in self.v_modes):
            raise ConfigError("initial.v_modes", "must be finite numbers (no NaN or inf)")
        return self

    @property
    def mode_amplitudes(self) -> tuple[float, ...]:
        """Amplitudes (m) of the sine shapes, n = 1, 2, ..."""
        if self.v_modes:
            return tuple(self.v_modes)
        return (self.v_amplitude,) if self.v_amplitude else ()


class ControlSettings(_Section):
    """Reel control (Sec. III).  ``locked`` holds the drum (stationkeeping at fixed length)."""

    law: Literal["locked", "mission_function", "prescribed_torque", "prescribed_rate"] = Field(
        "locked",
        description="Control law: locked, mission_function (Eqs. 14-15), prescribed_torque, prescribed_rate",
    )
    a1: Real = Field(
        1.0,
        gt=0,
        allow_inf_nan=False,
        description="Mission function weight a1 (dimensionless)",
        json_schema_extra={"unit": "1"},
    )
    a2: Real = Field(
        0.002,
        gt=0,
        allow_inf_nan=False,
        description="Mission function weight a2 (dimensionless)",
        json_schema_extra={"unit": "1"},
    )
    a3: Real = Field(
        10.0,
        gt=0,
        allow_inf_nan=False,
        description="Mission function weight a3 (dimensionless)",
        json_schema_extra={"unit": "1"},
    )
    p: Real = Field(
        0.0,
        ge=-10,
        le=10,
        allow_inf_nan=False,
        description="Exponent p of the artificial potential l^p",
        json_schema_extra={"unit": "1"},
    )
    k: Real = Field(
        1.0,
        gt=0,
        allow_inf_nan=False,
        description="Dissipation gain k of Eq. (15) (dimensionless)",
        json_schema_extra={"unit": "1"},
    )
    target_length: Length | None = Field(
        None,
        gt=0,
        allow_inf_nan=False,
        description="Objective length l_m (mission_function) or stop length (prescribed_rate)",
        json_schema_extra={"unit": "m"},
    )
    torque: Real = Field(
        0.0,
        allow_inf_nan=False,
        description="Drum torque of prescribed_torque",
        json_schema_extra={"unit": "N m"},
    )
    rate: Real = Field(
        0.0,
        allow_inf_nan=False,
        description="Reel rate l' of prescribed_rate",
        json_schema_extra={"unit": "m/s"},
    )
    torque_limit: Real | None = Field(
        None,
        gt=0,
        allow_inf_nan=False,
        description="Optional limit on |drum torque| (saturation)",
        json_schema_extra={"unit": "N m"},
    )


class NumericsSettings(_Section):
    """Discretization and time stepping."""

    dx: Length = Field(
        250.0,
        gt=0,
        allow_inf_nan=False,
        description="Node spacing (unstretched)",
        json_schema_extra={"unit": "m"},
    )
    dt: Time | None = Field(
        None,
        gt=0,
        allow_inf_nan=False,
        description=(
            "Time step. Unset, it follows dx: explicit 0.0365 s x dx / 250 m (the paper's step, "
            "Courant number 0.9974); imex the largest whole fraction of output.interval with "
            "transverse Courant number c_t dt/dx <= 0.5 (imex accepts up to 3, accurate to 1)"
        ),
        json_schema_extra={"unit": "s"},
    )
    courant: Real | None = Field(
        None,
        gt=0,
        allow_inf_nan=False,
        description="Time step as the Courant number c dt / dx (alternative to dt)",
        json_schema_extra={"unit": "1"},
    )
    scheme: Literal["explicit", "imex"] = Field(
        "explicit",
        description=(
            "Time-stepping scheme: explicit (the paper's; stable to c dt/dx <= 1) or imex "
            "(implicit elastic forces; steps up to transverse Courant number c_t dt/dx = 3)"
        ),
    )
    strain: Literal["large_deflection", "linear"] = Field(
        "large_deflection", description="Strain model: Eq. (1) or du/ds"
    )
    compression: Literal["allowed", "none"] = Field(
        "allowed", description="allowed: tension = EA eps (the paper); none: EA max(eps, 0)"
    )

    strain_limit: Real = Field(
        0.05,
        gt=0,
        allow_inf_nan=False,
        description="Largest |strain| before a run is stopped as diverged (the model is linear elastic)",
        json_schema_extra={"unit": "1"},
    )
    checkpoint_interval: Time | None = Field(
        None,
        gt=0,
        allow_inf_nan=False,
        description="Simulated time between checkpoints (CLI: next to the results file)",
        json_schema_extra={"unit": "s"},
    )
    unsafe: bool = Field(
        False, description="Skip the stability-limit check of the time step (for experiments)"
    )

    @model_validator(mode="after")
    def _step(self) -> NumericsSettings:
        if self.dt is not None and self.courant is not None:
            raise ConfigError(
                "numerics.courant", "give either numerics.dt or numerics.courant, not both"
            )
        return self


class RunSettings(_Section):
    duration: Time = Field(
        3600.0,
        gt=0,
        allow_inf_nan=False,
        description="Simulated time",
        json_schema_extra={"unit": "s"},
    )


class OutputSettings(_Section):
    interval: Time = Field(
        10.0,
        gt=0,
        allow_inf_nan=False,
        description="Interval of the time series",
        json_schema_extra={"unit": "s"},
    )
    snapshot_interval: Time = Field(
        600.0,
        gt=0,
        allow_inf_nan=False,
        description="Interval of the u, v snapshots along the tether",
        json_schema_extra={"unit": "s"},
    )
    probe_distance: Length = Field(
        5000.0,
        ge=0,
        allow_inf_nan=False,
        description="Probe position: unstretched distance from the subsatellite",
        json_schema_extra={"unit": "m"},
    )


class Scenario(_Section):
    """A complete, validated scenario."""

    name: str = Field("custom", description="Scenario name")
    system: SystemParameters = Field(default_factory=SystemParameters)
    initial: InitialState = Field(default_factory=InitialState)
    control: ControlSettings = Field(default_factory=ControlSettings)
    numerics: NumericsSettings = Field(default_factory=NumericsSettings)
    run: RunSettings = Field(default_factory=RunSettings)
    output: OutputSettings = Field(default_factory=OutputSettings)

    @model_validator(mode="after")
    def _consistent(self) -> Scenario:
        L = self.system.tether_length
        dx = self.numerics.dx
        if dx > L / 4:
            raise ConfigError(
                "numerics.dx",
                f"{dx:g} m is too coarse: must be at most tether_length/4 = {L / 4:g} m",
            )
        if not (2 * dx <= self.initial.length < L):
            raise ConfigError(
                "initial.length",
                f"{self.initial.length:g} m is outside the allowed range [2 dx, tether_length) = [{2 * dx:g}, {L:g}) m",
            )
        shortest = min(self.initial.length, self.control.target_length or math.inf)
        if self.output.probe_distance >= shortest:
            raise ConfigError(
                "output.probe_distance",
                f"{self.output.probe_distance:g} m must be less than the deployed length "
                f"({shortest:g} m: the initial or target length, whichever is shorter)",
            )
        ctl = self.control
        if ctl.law == "mission_function":
            if ctl.target_length is None:
                raise ConfigError(
                    "control.target_length",
                    "the mission_function law needs a target length l_m (m)",
                )
        if ctl.target_length is not None and not (2 * dx <= ctl.target_length < L):
            raise ConfigError(
                "control.target_length",
                f"{ctl.target_length:g} m is outside the allowed range [2 dx, tether_length) = [{2 * dx:g}, {L:g}) m",
            )
        if ctl.law == "locked" and self.initial.length_rate != 0.0:
            raise ConfigError(
                "initial.length_rate", "must be 0 with control.law = 'locked' (the drum is held)"
            )
        if self.numerics.scheme == "imex" and not self.numerics.unsafe:
            ct = self.transverse_courant
            if ct > IMEX_TRANSVERSE_LIMIT:
                key = "numerics.courant" if self.numerics.courant is not None else "numerics.dt"
                dt_max = IMEX_TRANSVERSE_LIMIT * dx / self.transverse_wave_speed
                raise ConfigError(
                    key,
                    f"transverse Courant number c_t dt/dx = {ct:.3g} exceeds the limit "
                    f"{IMEX_TRANSVERSE_LIMIT:g} of the imex scheme (beyond it its Newton iterations "
                    f"stop converging): dt <= {dt_max:.3g} s for dx = {dx:g} m",
                )
        courant = self.courant
        limit = STABILITY_LIMITS[self.numerics.scheme]
        if courant > limit and not self.numerics.unsafe:
            key = "numerics.courant" if self.numerics.courant is not None else "numerics.dt"
            raise ConfigError(
                key,
                f"Courant number c dt/dx = {courant:.4g} exceeds the stability limit {limit:g} of the "
                f"{self.numerics.scheme} scheme (dt <= {limit * dx / self.system.wave_speed:.4g} s for dx = {dx:g} m)",
            )
        if self.output.interval < self.dt:
            raise ConfigError(
                "output.interval",
                f"{self.output.interval:g} s is shorter than the time step {self.dt:.4g} s",
            )
        return self

    @property
    def dt(self) -> float:
        """Time step, s: ``numerics.dt``, else from ``numerics.courant``, else the scheme's
        default (:attr:`dt_origin` says which).

        The explicit default is the paper's step scaled with the grid, ``0.0365 s x dx / 250 m``
        (exactly 0.0365 s on the paper's grid, Courant number 0.9974).  The imex default is the
        largest whole fraction ``output.interval / n`` of the output interval whose transverse
        Courant number ``c_t dt / dx`` is at most :data:`IMEX_DEFAULT_TRANSVERSE_COURANT`, so
        output times fall on the requested grid (the headline numbers of the paper's runs hold
        there, docs/performance.md).
        """
        n = self.numerics
        if n.dt is not None:
            return n.dt
        c = self.system.wave_speed
        if n.courant is not None:
            return n.courant * n.dx / c
        if n.scheme == "imex":
            c_t = self.transverse_wave_speed
            dt_max = IMEX_DEFAULT_TRANSVERSE_COURANT * n.dx / c_t if c_t > 0 else math.inf
            interval = self.output.interval
            return interval / max(1, math.ceil(interval / dt_max))
        return PAPER_DT * (n.dx / PAPER_DX)

    @property
    def dt_origin(self) -> str:
        """Where :attr:`dt` comes from, in words (printed beside it in run summaries)."""
        n = self.numerics
        if n.dt is not None:
            return "set by numerics.dt"
        if n.courant is not None:
            return f"from numerics.courant = {n.courant:g}"
        if n.scheme == "imex":
            return (
                f"imex default: transverse Courant number <= {IMEX_DEFAULT_TRANSVERSE_COURANT:g}, "
                f"output.interval / {round(self.output.interval / self.dt)}"
            )
        return f"follows dx: {PAPER_DT:g} s x dx / {PAPER_DX:g} m"

    @property
    def courant(self) -> float:
        """c dt / dx."""
        return self.dt * self.system.wave_speed / self.numerics.dx

    @property
    def transverse_wave_speed(self) -> float:
        """sqrt(T / rho_T) with T the largest equilibrium tension along the run (m/s).

        The equilibrium tension at the reel-out point, Eqs. (6)-(7), at the longer of the
        initial and target lengths.
        """
        from .physics.equilibrium import equilibrium_strain

        sysd = self.system.dimensionless()
        lengths = [self.initial.length, self.control.target_length or 0.0]
        longest = max(lengths) / self.system.tether_length
        eps = float(equilibrium_strain(longest, 0.0, sysd))
        return math.sqrt(max(eps, 0.0) * self.system.axial_stiffness / self.system.linear_density)

    @property
    def transverse_courant(self) -> float:
        """c_t dt / dx with c_t = :attr:`transverse_wave_speed`."""
        return self.transverse_wave_speed * self.dt / self.numerics.dx

    @property
    def steps_per_output(self) -> int:
        """Time steps between two outputs of the series: ``output.interval / dt`` rounded.

        Output times are whole numbers of steps (the stepping is never shortened to meet
        an output time), so the series' interval is this many steps of :attr:`dt`, which
        may differ a little from ``output.interval`` (:attr:`output_interval`).
        """
        return max(1, round(self.output.interval / self.dt))

    @property
    def output_interval(self) -> float:
        """The interval of the recorded series, s: :attr:`steps_per_output` steps."""
        return self.steps_per_output * self.dt

    @property
    def outputs_per_snapshot(self) -> int:
        """Outputs between two u, v snapshots: ``output.snapshot_interval`` in outputs, rounded."""
        return max(1, round(self.output.snapshot_interval / self.output_interval))

    def output_time_note(self) -> str:
        """'' when output times fall on the requested grid, else what they are instead."""
        interval, actual = self.output.interval, self.output_interval
        if abs(actual - interval) <= 1e-9 * interval:
            return ""
        return (
            f"output.interval = {interval:g} s is not a whole number of steps of "
            f"dt = {self.dt:.4g} s: the series are recorded every {self.steps_per_output} "
            f"steps = {actual:.6g} s and the snapshots every "
            f"{self.outputs_per_snapshot * actual:.6g} s (select a time with "
            f"ds.sel(time=t, method='nearest'))"
        )

    def step_warnings(self) -> list[str]:
        """Advice on the time step that does not refuse the scenario."""
        out = []
        if self.numerics.scheme == "imex" and self.transverse_courant > IMEX_ACCURATE_LIMIT:
            out.append(
                f"numerics.dt = {self.dt:.3g} s: transverse Courant number {self.transverse_courant:.2f} "
                f"> {IMEX_ACCURATE_LIMIT:g}; the imex scheme stays stable but transverse waves lose "
                f"accuracy (see docs/performance.md, accuracy against dt)"
            )
        return out

    def to_dict(self) -> dict[str, Any]:
        return self.model_dump(mode="json", exclude_none=True)


STABILITY_LIMITS = {"explicit": 1.0, "imex": math.inf}
#: imex: largest transverse Courant number c_t dt / dx accepted (the paper's retrieval runs
#: at 2.0 and diverges at 4.1: the simplified-Newton iterations stop converging), and the
#: one up to which the paper's headline numbers stay within 2 % of the explicit scheme.
IMEX_TRANSVERSE_LIMIT = 3.0
IMEX_ACCURATE_LIMIT = 1.0
#: imex: transverse Courant number of the default step (both paper runs keep every
#: headline number there; docs/performance.md, accuracy against dt).
IMEX_DEFAULT_TRANSVERSE_COURANT = 0.5

SECTIONS = ("system", "initial", "control", "numerics", "run", "output")


def _section_models() -> dict[str, type[BaseModel]]:
    return {
        "system": SystemParameters,
        "initial": InitialState,
        "control": ControlSettings,
        "numerics": NumericsSettings,
        "run": RunSettings,
        "output": OutputSettings,
    }


def valid_keys() -> list[str]:
    """Every dotted key a scenario accepts."""
    keys = ["name"]
    for sec, model in _section_models().items():
        keys += [f"{sec}.{f}" for f in model.model_fields]
    return keys


def _suggest(key: str) -> str:
    """A hint for an unknown dotted key: the same key name in another section first
    (``numerics.a2`` -> ``control.a2``), else the closest key of any section."""
    keys = valid_keys()
    name = key.rsplit(".", 1)[-1]
    same = [k for k in keys if k.rsplit(".", 1)[-1] == name]
    if same:
        return f" (did you mean {same[0]!r}?)"
    close = difflib.get_close_matches(key, keys, n=1, cutoff=0.5)
    if not close:  # a misspelt key name in the wrong section: match the names alone
        names = {k.rsplit(".", 1)[-1]: k for k in keys}
        near = difflib.get_close_matches(name, list(names), n=1, cutoff=0.6)
        close = [names[near[0]]] if near else []
    return f" (did you mean {close[0]!r}?)" if close else ""


def _describe(err: dict[str, Any], prefix: str = "") -> ConfigError:
    loc = ".".join(str(p) for p in err["loc"] if not isinstance(p, int))
    key = f"{prefix}{loc}" if loc else prefix.rstrip(".")
    kind = err["type"]
    ctx = err.get("ctx", {})
    value = err.get("input")
    if kind == "extra_forbidden":
        return ConfigError(key, f"unknown key{_suggest(key)}")
    if kind == "value_error" and isinstance(ctx.get("error"), ConfigError):
        inner: ConfigError = ctx["error"]
        return inner
    bounds = {
        "greater_than": f"must be > {ctx.get('gt')}",
        "greater_than_equal": f"must be >= {ctx.get('ge')}",
        "less_than": f"must be < {ctx.get('lt')}",
        "less_than_equal": f"must be <= {ctx.get('le')}",
        "finite_number": "must be a finite number (no NaN or inf)",
    }
    if kind in bounds:
        return ConfigError(key, f"{value!r} {bounds[kind]}")
    msg = err["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    return ConfigError(
        key, f"{msg} (got {value!r})" if value is not None and kind != "value_error" else msg
    )


def build_scenario(data: dict[str, Any]) -> Scenario:
    """Validate a nested dict (TOML layout) into a :class:`Scenario`."""
    for key in data:
        if key not in (*SECTIONS, "name"):
            close = difflib.get_close_matches(key, SECTIONS, n=1, cutoff=0.5)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigError(key, f"unknown section{hint}; sections are {', '.join(SECTIONS)}")
    for sec in SECTIONS:
        if sec in data and not isinstance(data[sec], dict):
            raise ConfigError(sec, "must be a table of keys")
        for key in data.get(sec, {}):
            full = f"{sec}.{key}"
            if full not in valid_keys():
                raise ConfigError(full, f"unknown key{_suggest(full)}")
    try:
        return Scenario.model_validate(data)
    except ConfigError:
        raise
    except ValidationError as exc:
        raise _describe(dict(exc.errors()[0])) from None


def _parse_value(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(data: dict[str, Any], overrides: list[str] | dict[str, Any]) -> dict[str, Any]:
    """Apply ``key=value`` strings (values read as TOML, else as text) or a dict to ``data``."""
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in data.items()}
    items: list[tuple[str, Any]] = []
    if isinstance(overrides, dict):
        items = list(overrides.items())
    else:
        for item in overrides:
            if "=" not in item:
                raise ConfigError(item, "an override must look like section.key=value")
            key, text = item.split("=", 1)
            items.append((key.strip(), _parse_value(text.strip())))
    for key, value in items:
        if key == "name":
            out["name"] = value
            continue
        if key not in valid_keys():
            raise ConfigError(key, f"unknown key{_suggest(key)}")
        sec, name = key.split(".", 1)
        section = out.setdefault(sec, {})
        # the time step is given one way: a new dt replaces a courant number and vice versa
        # and the transverse shape one way: v_modes replaces v_amplitude and vice versa
        replaces = {
            "numerics.dt": "courant",
            "numerics.courant": "dt",
            "initial.v_modes": "v_amplitude",
            "initial.v_amplitude": "v_modes",
        }
        if key in replaces:
            section.pop(replaces[key], None)
        section[name] = value
    return out


def builtin_scenarios() -> list[str]:
    """Names of the scenario files shipped with the package."""
    files = resources.files("tetherdyn") / "scenarios"
    return sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".toml"))


def builtin_text(name: str) -> str:
    if name not in builtin_scenarios():
        raise ConfigError(
            "scenario", f"unknown scenario {name!r} (built-in: {', '.join(builtin_scenarios())})"
        )
    return (resources.files("tetherdyn") / "scenarios" / f"{name}.toml").read_text()


def read_toml(source: str | Path) -> dict[str, Any]:
    """The raw table of a built-in scenario name or a TOML file; syntax errors name file, line and column."""
    path = Path(source)
    if path.suffix == ".toml" or path.exists():
        if not path.exists():
            raise ConfigError("scenario", f"no such file: {path}")
        text, where = path.read_text(), str(path)
    else:
        text, where = builtin_text(str(source)), f"<built-in {source}>"
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("scenario", f"{where}: invalid TOML: {exc}") from None
    data.setdefault("name", path.stem if path.suffix == ".toml" else str(source))
    return data


def load_scenario(
    source: str | Path = "stationkeep", overrides: list[str] | dict[str, Any] | None = None
) -> Scenario:
    """Load a built-in scenario or a TOML file, apply overrides, validate."""
    data = read_toml(source)
    if overrides:
        data = apply_overrides(data, overrides)
    return build_scenario(data)


def scenario_to_toml(scenario: Scenario) -> str:
    """The scenario as a TOML document: every key of every section, with its unit.

    Keys that are not set (no value: an optional limit, the step when it follows dx) are
    written as comments, with the value in effect where there is one, so a file made from
    this text shows every key and still leaves them unset.
    """
    d = scenario.to_dict()
    lines = [f'name = "{d.pop("name")}"', ""]
    in_effect = {
        ("numerics", "dt"): f"{scenario.dt:.6g}",
        ("numerics", "courant"): f"{scenario.courant:.6g}",
    }
    for sec in SECTIONS:
        lines.append(f"[{sec}]")
        values = d.get(sec, {})
        for key, info in type(getattr(scenario, sec)).model_fields.items():
            unit = (info.json_schema_extra or {}).get("unit", "")  # type: ignore[union-attr]
            comment = f"  # {info.description}" + (f" [{unit}]" if unit and unit != "1" else "")
            if key in values:
                lines.append(f"{key} = {_toml_value(values[key])}{comment}")
            elif (sec, key) in in_effect:
                lines.append(f"# {key} = {in_effect[sec, key]}{comment} (not set; in effect)")
            else:
                lines.append(f"# {key} ={comment} (not set)")
        lines.append("")
    return "\n".join(lines)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(value)
