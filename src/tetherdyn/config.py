"""Scenarios: TOML files and ``--set`` overrides -> validated, immutable parameter objects.

A scenario has the sections ``[system] [orbit] [environment] [initial] [control]
[numerics] [run] [output]`` (and ``[[forces]]`` tables), all in SI units (angles in degrees where the key says ``_deg``).  Every value is
checked when the scenario is built; a refused value raises :class:`ConfigError`
naming the key and the allowed range.
"""

from __future__ import annotations

import difflib
import math
import tomllib
import unicodedata
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    SerializeAsAny,
    ValidationError,
    model_validator,
)
from pydantic.fields import FieldInfo

from .control.laws import LAWS, LawSettings
from .errors import ConfigError
from .forces.terms import FORCES, ForceSettings
from .numerics.schemes import SCHEMES, Scheme
from .parameters import DEFAULT_ORBIT_RADIUS, DimensionlessSystem, Length, Real, SystemParameters
from .units import parse_time

Time = Annotated[float, BeforeValidator(parse_time)]

#: The paper's time step (s) on its grid of dx = PAPER_DX (Courant number 0.9974).
PAPER_DT = 0.0365
#: The paper's node spacing (m).
PAPER_DX = 250.0
#: Multirate kick of the slow forces in the explicit scheme (``numerics.slow_force_steps``
#: unset): the kick interval k dt at most this many acoustic crossings dx / c of a segment ...
SLOW_FORCE_COURANT = 20.0
#: ... and at most this fraction of the shortest transverse period 2 dx / c_t on the grid
#: (20 steps, 0.73 s, at the paper's step; the impulses start to excite the tether's
#: elastic modes beyond about 2 s: docs/model.md section 4.14).
SLOW_FORCE_PERIOD_FRACTION = 0.4
#: The IMEX scheme's multirate kick: k dt at most this fraction of the fundamental transverse
#: period 2 l / c_t(l) of the shortest tether of the run (docs/model.md section 4.14).
SLOW_FORCE_IMEX_FRACTION = 0.02
#: Most mesh segments tether_length / dx a scenario may ask for (10^6: dx >= 0.13 m for the
#: paper's 130-km tether; the paper's grid has 520).  A finer mesh would not fit in memory.
MAX_SEGMENTS = 10**6
#: c dt / dx of the paper's step on the paper's grid (Table 1's c = 6831.3 m/s; the paper
#: rounds it to 0.998): ``PAPER_DT * c / PAPER_DX`` to 13 digits (a test checks it).
PAPER_COURANT = 0.9973698745534


class _Section(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


#: The default epoch of the reference orbit (UTC, ISO 8601; the March equinox of 2025).
DEFAULT_EPOCH = "2025-03-20T12:00:00"
#: Earth's equatorial radius (WGS84), m: the orbit's perigee must be above it.
_EARTH_RADIUS = 6378137.0


def _epoch_text(value: Any) -> Any:
    """A TOML date-time or an ISO 8601 text as ISO text (validated)."""
    import datetime as _dt

    if isinstance(value, _dt.datetime):
        if value.tzinfo is not None:
            value = value.astimezone(_dt.UTC).replace(tzinfo=None)
        return value.isoformat()
    if isinstance(value, _dt.date):
        return value.isoformat() + "T00:00:00"
    if not isinstance(value, str):
        raise ValueError(f"{value!r} is not a date-time (ISO 8601 text, UTC)")
    import numpy as np

    try:
        np.datetime64(value.rstrip("Z"), "ns")
    except ValueError:
        raise ValueError(f"{value!r} is not an ISO 8601 date-time (UTC)") from None
    return value


class OrbitSettings(_Section):
    """The reference orbit of the centre of mass (classical elements at t = 0)."""

    semi_major_axis: Length = Field(
        DEFAULT_ORBIT_RADIUS,
        gt=_EARTH_RADIUS,
        allow_inf_nan=False,
        description=(
            "Semi-major axis a: the orbit radius R_0 of the circular orbit (Sec. V; enters "
            "constant terms of H, Eq. 8, and the environment's altitudes)"
        ),
        json_schema_extra={"unit": "m"},
    )
    eccentricity: Real = Field(
        0.0,
        ge=0,
        lt=1,
        allow_inf_nan=False,
        description="Eccentricity e of the reference orbit (mean motion system.orbit_rate; e > 0: the frame of docs/model.md 4.16; drag and the electrodynamic force follow it)",
        json_schema_extra={"unit": "1"},
    )
    inclination_deg: Real = Field(
        0.0,
        ge=0,
        le=180,
        allow_inf_nan=False,
        description="Inclination i of the orbit plane to the equator",
        json_schema_extra={"unit": "deg"},
    )
    raan_deg: Real = Field(
        0.0,
        ge=-360,
        le=360,
        allow_inf_nan=False,
        description="Right ascension of the ascending node",
        json_schema_extra={"unit": "deg"},
    )
    argument_of_perigee_deg: Real = Field(
        0.0,
        ge=-360,
        le=360,
        allow_inf_nan=False,
        description="Argument of perigee (circular orbit: the reference of the true anomaly)",
        json_schema_extra={"unit": "deg"},
    )
    true_anomaly_deg: Real = Field(
        0.0,
        ge=-360,
        le=360,
        allow_inf_nan=False,
        description="True anomaly at t = 0",
        json_schema_extra={"unit": "deg"},
    )
    epoch: Annotated[str, BeforeValidator(_epoch_text)] = Field(
        DEFAULT_EPOCH, description="UTC date-time of t = 0 (ISO 8601)"
    )
    gravity: Literal["central", "j2"] = Field(
        "central",
        description=(
            "Gravity of the reference orbit: central (the circle, or the Kepler ellipse with "
            "eccentricity) or j2 (the frame of the J2-propagated orbit, docs/model.md 4.17: "
            "a 3-D run; drag and the electrodynamic force follow it)"
        ),
    )

    @model_validator(mode="after")
    def _perigee(self) -> OrbitSettings:
        perigee = self.semi_major_axis * (1.0 - self.eccentricity)
        if perigee <= _EARTH_RADIUS:
            raise ConfigError(
                "orbit.eccentricity",
                f"{self.eccentricity:g} puts the perigee a (1 - e) = {perigee:.0f} m below the "
                f"Earth's equatorial radius {_EARTH_RADIUS:.0f} m",
            )
        return self


class EnvironmentSettings(_Section):
    """What the surroundings put on the tether (docs/environment.md)."""

    atmosphere: Literal["none", "exponential", "nrlmsis"] = Field(
        "none",
        description=(
            "Atmospheric density for the drag force: none, exponential (one band: "
            "reference_density, reference_altitude, scale_height) or nrlmsis (NRLMSIS 2.1 "
            "table along the orbit, at f107, f107a, ap)"
        ),
    )
    drag_coefficient_tether: Real = Field(
        2.2,
        gt=0,
        le=10,
        allow_inf_nan=False,
        description=(
            "Drag coefficient C_D of the tether in cross flow, on d x length (free-molecular "
            "2.10 with diffuse re-emission; 2.2 the conventional value, Cook 1965)"
        ),
        json_schema_extra={"unit": "1"},
    )
    drag_coefficient_subsatellite: Real = Field(
        2.2,
        gt=0,
        le=10,
        allow_inf_nan=False,
        description=(
            "Drag coefficient C_D of the subsatellite on subsatellite_area (free-molecular "
            "sphere 2.09; 2.2 conventional, Cook 1965)"
        ),
        json_schema_extra={"unit": "1"},
    )
    subsatellite_area: Real = Field(
        1.0,
        ge=0,
        le=1e4,
        allow_inf_nan=False,
        description="Projected area A of the subsatellite facing the flow",
        json_schema_extra={"unit": "m^2"},
    )
    f107: Real = Field(
        150.0,
        gt=0,
        le=500,
        allow_inf_nan=False,
        description="Daily F10.7 solar flux of the previous day (nrlmsis; 150: moderate)",
        json_schema_extra={"unit": "sfu"},
    )
    f107a: Real = Field(
        150.0,
        gt=0,
        le=500,
        allow_inf_nan=False,
        description="81-day mean F10.7 centred on the day (nrlmsis)",
        json_schema_extra={"unit": "sfu"},
    )
    ap: Real = Field(
        4.0,
        ge=0,
        le=400,
        allow_inf_nan=False,
        description="Daily geomagnetic Ap index (nrlmsis; 4: quiet)",
        json_schema_extra={"unit": "1"},
    )
    magnetic_field: Literal["none", "dipole", "igrf"] = Field(
        "none",
        description=(
            "Geomagnetic field for the electrodynamic force I dl x B (with current): none, "
            "dipole (aligned with the Earth's axis, 3.12e-5 T at the equator) or igrf (IGRF-14)"
        ),
    )
    current: Real = Field(
        0.0,
        ge=-1e3,
        le=1e3,
        allow_inf_nan=False,
        description=(
            "Current I in the tether, uniform (> 0 flows from the main body to the "
            "subsatellite; with magnetic_field)"
        ),
        json_schema_extra={"unit": "A"},
    )
    reference_density: Real = Field(
        2.789e-10,
        gt=0,
        allow_inf_nan=False,
        description="Density rho_0 at reference_altitude (exponential; Vallado's 200-250 km band)",
        json_schema_extra={"unit": "kg/m^3"},
    )
    reference_altitude: Length = Field(
        200e3,
        ge=0,
        allow_inf_nan=False,
        description="Altitude h_0 of reference_density (exponential)",
        json_schema_extra={"unit": "m"},
    )
    scale_height: Length = Field(
        37105.0,
        gt=0,
        allow_inf_nan=False,
        description="Scale height H of rho_0 exp(-(h - h_0)/H) (exponential)",
        json_schema_extra={"unit": "m"},
    )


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
    out_of_plane_deg: Real = Field(
        0.0,
        gt=-90,
        lt=90,
        allow_inf_nan=False,
        description="Out-of-plane libration angle phi, the chord's elevation above the orbit plane (a 3-D run when non-zero)",
        json_schema_extra={"unit": "deg"},
    )
    out_of_plane_rate: Real = Field(
        0.0,
        allow_inf_nan=False,
        description="Out-of-plane libration rate phi' (a 3-D run when non-zero)",
        json_schema_extra={"unit": "rad/s"},
    )
    w_amplitude: Length = Field(
        0.0,
        allow_inf_nan=False,
        description="Amplitude of the out-of-plane displacement w = B sin(pi x / l) (a 3-D run when non-zero)",
        json_schema_extra={"unit": "m"},
    )
    w_modes: tuple[Real, ...] = Field(
        (),
        description="Amplitudes B_n of w = sum B_n sin(n pi x / l), n = 1, 2, ... (replaces w_amplitude)",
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
        if self.w_modes and self.w_amplitude != 0.0:
            raise ConfigError(
                "initial.w_modes", "give either initial.w_amplitude or initial.w_modes, not both"
            )
        if any(not math.isfinite(a) for a in self.w_modes):
            raise ConfigError("initial.w_modes", "must be finite numbers (no NaN or inf)")
        return self

    @property
    def mode_amplitudes(self) -> tuple[float, ...]:
        """Amplitudes (m) of the sine shapes, n = 1, 2, ..."""
        if self.v_modes:
            return tuple(self.v_modes)
        return (self.v_amplitude,) if self.v_amplitude else ()

    @property
    def w_mode_amplitudes(self) -> tuple[float, ...]:
        """Amplitudes (m) of the out-of-plane sine shapes, n = 1, 2, ..."""
        if self.w_modes:
            return tuple(self.w_modes)
        return (self.w_amplitude,) if self.w_amplitude else ()

    @property
    def out_of_plane(self) -> bool:
        """Whether the state has out-of-plane motion (any out-of-plane key non-zero)."""
        return (
            self.out_of_plane_deg != 0.0
            or self.out_of_plane_rate != 0.0
            or any(a != 0.0 for a in self.w_mode_amplitudes)
        )


#: The law of a scenario that names none (the drum is held).
DEFAULT_LAW: str = LawSettings.model_fields["law"].default


def _control_settings(value: Any) -> LawSettings:
    """The ``[control]`` table validated by the settings model of the law it names
    (``control.law``, a union tagged by the law's name over the registry
    :data:`tetherdyn.control.laws.LAWS`): only that law's keys are accepted."""
    if isinstance(value, LawSettings):
        return value
    if not isinstance(value, dict):
        raise ConfigError("control", "must be a table of keys")
    name = value.get("law", DEFAULT_LAW)
    if not isinstance(name, str) or name not in LAWS:
        raise ConfigError("control.law", f"{name!r} is not a control law (laws: {', '.join(LAWS)})")
    model = LAWS[name].Settings
    try:
        return model.model_validate({**value, "law": name})
    except ValidationError as exc:
        err: dict[str, Any] = dict(exc.errors()[0])
        key = "control." + ".".join(str(p) for p in err["loc"] if not isinstance(p, int))
        if err["type"] == "extra_forbidden":
            own = ", ".join(sorted(k for k in model.model_fields if k != "law"))
            raise ConfigError(key, f"not a setting of law {name!r} (its settings: {own})") from None
        if err["type"] == "missing":
            info = model.model_fields[key.split(".", 1)[1]]
            unit = _unit_of(info)
            reason = f"required by law {name!r}: {info.description}"
            raise ConfigError(key, reason + (f" [{unit}]" if unit else "")) from None
        raise _describe(err, "control.") from None


def only_the_laws_keys(data: dict[str, Any]) -> dict[str, Any]:
    """``data`` (TOML layout) without the ``[control]`` keys its law does not have.

    For scenarios stored when one table held every law's settings (checkpoints of
    earlier versions): their other laws' keys carried only defaults.  A stored
    ``system.orbit_radius`` becomes ``orbit.semi_major_axis``.
    """
    system = data.get("system")
    if isinstance(system, dict) and "orbit_radius" in system:
        system = dict(system)
        radius = system.pop("orbit_radius")
        orbit = dict(data.get("orbit", {}))
        orbit.setdefault("semi_major_axis", radius)
        data = {**data, "system": system, "orbit": orbit}
    control = data.get("control")
    if not isinstance(control, dict):
        return data
    law = control.get("law", DEFAULT_LAW)
    if not isinstance(law, str) or law not in LAWS:
        return data
    own = LAWS[law].Settings.model_fields
    return {**data, "control": {k: v for k, v in control.items() if k in own}}


def _unit_of(info: FieldInfo) -> str:
    extra = info.json_schema_extra
    unit = extra.get("unit", "") if isinstance(extra, dict) else ""
    return "" if unit in ("", "1") else str(unit)


def _default_control() -> LawSettings:
    return LAWS[DEFAULT_LAW].Settings(law=DEFAULT_LAW)


ControlSettings = Annotated[SerializeAsAny[LawSettings], BeforeValidator(_control_settings)]
"""The ``[control]`` section: the settings of the chosen law (Sec. III)."""


def _force_settings(value: Any) -> tuple[ForceSettings, ...]:
    """The ``[[forces]]`` tables, each validated by the settings model of the term its
    ``kind`` names (the registry :data:`tetherdyn.forces.terms.FORCES`): only that term's
    keys are accepted; errors name the table as ``forces[i].key``."""
    if isinstance(value, (list, tuple)) and all(isinstance(v, ForceSettings) for v in value):
        return tuple(value)
    if not isinstance(value, (list, tuple)):
        raise ConfigError("forces", "must be an array of tables ([[forces]] with a kind each)")
    out = []
    for i, table in enumerate(value):
        where = f"forces[{i}]"
        if isinstance(table, ForceSettings):
            out.append(table)
            continue
        if not isinstance(table, dict):
            raise ConfigError(where, "must be a table of keys")
        kind = table.get("kind")
        if not isinstance(kind, str) or kind not in FORCES:
            raise ConfigError(
                f"{where}.kind", f"{kind!r} is not a force term (terms: {', '.join(FORCES)})"
            )
        env_key = FORCES[kind].environment_key
        if env_key:
            raise ConfigError(
                f"{where}.kind",
                f"{kind!r} is set by {env_key} in the scenario's [{env_key.split('.')[0]}] "
                "section, not by a [[forces]] table",
            )
        model = FORCES[kind].Settings
        try:
            out.append(model.model_validate(table))
        except ValidationError as exc:
            err: dict[str, Any] = dict(exc.errors()[0])
            key = f"{where}." + ".".join(str(p) for p in err["loc"] if not isinstance(p, int))
            if err["type"] == "extra_forbidden":
                own = ", ".join(sorted(k for k in model.model_fields if k != "kind"))
                raise ConfigError(
                    key, f"not a setting of force {kind!r} (its settings: {own})"
                ) from None
            if err["type"] == "missing":
                info = model.model_fields[key.split(".", 1)[1]]
                unit = _unit_of(info)
                reason = f"required by force {kind!r}: {info.description}"
                raise ConfigError(key, reason + (f" [{unit}]" if unit else "")) from None
            raise _describe(err, f"{where}.") from None
    return tuple(out)


ForcesSettings = Annotated[
    tuple[SerializeAsAny[ForceSettings], ...], BeforeValidator(_force_settings)
]
"""The ``[[forces]]`` tables: the external force terms of the run (none by default)."""

if TYPE_CHECKING:
    SchemeName = str
else:  # the schemes of the registry, so that config keeps no list of its own
    SchemeName = Literal[tuple(SCHEMES)]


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
    scheme: SchemeName = Field(
        "explicit",
        description=(
            "Time-stepping scheme (the registry tetherdyn.numerics.schemes): explicit (the "
            "paper's; stable to c dt/dx <= 1) or imex (implicit elastic forces; steps up to "
            "transverse Courant number c_t dt/dx = 3)"
        ),
    )
    strain: Literal["large_deflection", "linear"] = Field(
        "large_deflection", description="Strain model: Eq. (1) or du/ds"
    )
    compression: Literal["allowed", "none"] = Field(
        "allowed", description="allowed: tension = EA eps (the paper); none: EA max(eps, 0)"
    )

    slow_force_steps: int | None = Field(
        None,
        ge=1,
        le=1000,
        description=(
            "Steps k between two evaluations of the non-conservative environment forces "
            "(drag, Lorentz), each applied as a kick of k dt (multirate, docs/model.md 4.14). "
            "Unset: explicit, the largest k with k dt <= 20 dx / c and <= 0.4 of the shortest "
            "transverse period 2 dx / c_t (20 at the paper's step); imex, k dt <= 0.02 of the "
            "fundamental transverse period 2 l / c_t of the shortest tether, the output "
            "interval cut into equal windows (11 for the paper's runs at 0.476 s); 1: every step"
        ),
        json_schema_extra={"unit": "1"},
    )
    implicit_forces: bool = Field(
        False,
        description=(
            "IMEX scheme: take the non-conservative force terms implicitly at every step, "
            "with their Jacobian blocks (a stiff velocity-dependent force), instead of the "
            "multirate kick"
        ),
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
    dimensions: Annotated[
        Literal["auto", "2", "3"], BeforeValidator(lambda v: str(v) if isinstance(v, int) else v)
    ] = Field(
        "auto",
        description=(
            "Space dimensions of the run: auto (3 when an out-of-plane initial key, orbit.gravity = j2 or a "
            "force term's out-of-plane component is non-zero, otherwise 2, the planar code), "
            "2 or 3 (the 3-D kernels also for a planar state)"
        ),
    )

    @model_validator(mode="after")
    def _step(self) -> NumericsSettings:
        if self.dt is not None and self.courant is not None:
            raise ConfigError(
                "numerics.courant", "give either numerics.dt or numerics.courant, not both"
            )
        if self.implicit_forces and self.scheme != "imex":
            raise ConfigError(
                "numerics.implicit_forces",
                f'true needs numerics.scheme = "imex" (the {self.scheme} scheme has no implicit '
                "force path)",
            )
        if self.implicit_forces and self.slow_force_steps is not None:
            raise ConfigError(
                "numerics.slow_force_steps",
                "contradicts numerics.implicit_forces = true (no multirate kick then)",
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
    orbit: OrbitSettings = Field(default_factory=OrbitSettings)
    environment: EnvironmentSettings = Field(default_factory=EnvironmentSettings)
    initial: InitialState = Field(default_factory=InitialState)
    control: ControlSettings = Field(default_factory=_default_control)
    numerics: NumericsSettings = Field(default_factory=NumericsSettings)
    run: RunSettings = Field(default_factory=RunSettings)
    output: OutputSettings = Field(default_factory=OutputSettings)
    forces: ForcesSettings = Field((), description="External force terms ([[forces]] tables)")

    @model_validator(mode="after")
    def _consistent(self) -> Scenario:
        bad = [c for c in self.name if unicodedata.category(c) in ("Cc", "Cs")]
        if not self.name.strip() or bad:
            raise ConfigError(
                "name",
                f"{self.name!r} is not a usable name: it names the results file and is stored "
                "in it (give printable text, without control characters or undecodable bytes)",
            )
        L = self.system.tether_length
        dx = self.numerics.dx
        if dx > L / 4:
            raise ConfigError(
                "numerics.dx",
                f"{dx:g} m is too coarse: must be at most tether_length/4 = {L / 4:g} m",
            )
        if L / dx > MAX_SEGMENTS:
            raise ConfigError(
                "numerics.dx",
                f"{dx:g} m is too fine: must be at least tether_length/{MAX_SEGMENTS} = "
                f"{L / MAX_SEGMENTS:g} m (the mesh holds tether_length/dx nodes)",
            )
        if not (2 * dx <= self.initial.length < L):
            raise ConfigError(
                "initial.length",
                f"{self.initial.length:g} m is outside the allowed range [2 dx, tether_length) = [{2 * dx:g}, {L:g}) m",
            )
        ctl = self.control
        goal = ctl.goal_length
        shortest = min(self.initial.length, math.inf if goal is None else goal)
        if self.output.probe_distance >= shortest:
            raise ConfigError(
                "output.probe_distance",
                f"{self.output.probe_distance:g} m must be less than the deployed length "
                f"({shortest:g} m: the initial or target length, whichever is shorter)",
            )
        ctl.check(initial_rate=self.initial.length_rate, dx=dx, tether_length=L)
        if self.numerics.dimensions == "2" and self.initial.out_of_plane:
            raise ConfigError(
                "numerics.dimensions",
                "2 (planar) contradicts the non-zero out-of-plane initial keys "
                "(initial.out_of_plane_deg, out_of_plane_rate, w_amplitude, w_modes)",
            )
        self._check_orbit_and_environment()
        if self.numerics.dimensions == "2":
            for i, f in enumerate(self.forces):
                if f.out_of_plane:
                    raise ConfigError(
                        "numerics.dimensions",
                        f"2 (planar) contradicts forces[{i}], which pushes out of the orbit "
                        "plane (a non-zero Z component)",
                    )
            for f in self.environment_terms:
                if f.out_of_plane and f.kind == "drag":
                    raise ConfigError(
                        "numerics.dimensions",
                        "2 (planar) contradicts the drag in an inclined orbit "
                        f"(orbit.inclination_deg = {self.orbit.inclination_deg:g}): the "
                        "co-rotating atmosphere's wind has a component across the orbit plane "
                        "(give auto or 3)",
                    )
                if f.out_of_plane:
                    raise ConfigError(
                        "numerics.dimensions",
                        "2 (planar) contradicts the electrodynamic force of "
                        f"environment.magnetic_field = {self.environment.magnetic_field!r} "
                        f"(orbit.inclination_deg = {self.orbit.inclination_deg:g}): the field "
                        "has components in the orbit plane, so I dl x B leaves it (give auto or 3)",
                    )
        if self.dimensions == 3 and not self.scheme.three_dimensional:
            raise ConfigError(
                "numerics.scheme",
                f"the {self.scheme.name} scheme is planar only; a 3-D run "
                '(out-of-plane initial keys or numerics.dimensions = 3) needs "explicit"',
            )
        if not self.numerics.unsafe:
            refusal = self.scheme.step_refusal(
                self.dt, dx, self.system.wave_speed, lambda: self.transverse_wave_speed
            )
            if refusal:
                key = "numerics.courant" if self.numerics.courant is not None else "numerics.dt"
                raise ConfigError(key, refusal)
        if self.output.interval < self.dt:
            raise ConfigError(
                "output.interval",
                f"{self.output.interval:g} s is shorter than the time step {self.dt:.4g} s",
            )
        return self

    def _check_orbit_and_environment(self) -> None:
        """What the kernels cannot integrate, and the NRLMSIS and IGRF epochs (ConfigError)."""
        orbit, env = self.orbit, self.environment
        if orbit.gravity == "j2" and self.numerics.dimensions == "2":
            raise ConfigError(
                "numerics.dimensions",
                '2 (planar) contradicts orbit.gravity = "j2": the J2 frame also turns about '
                "the local vertical (the orbit plane precesses), which pushes the tether out "
                "of the plane (give auto or 3)",
            )
        if env.magnetic_field == "none" and env.current != 0.0:
            raise ConfigError(
                "environment.current",
                f'{env.current:g} A acts in no field: environment.magnetic_field is "none" '
                '(give "dipole" or "igrf" for the electrodynamic force, or current = 0)',
            )
        if env.atmosphere == "nrlmsis":
            import numpy as np

            perigee = orbit.semi_major_axis * (1.0 - orbit.eccentricity) - _EARTH_RADIUS
            lowest = perigee - (
                self.longest_length if self.system.deployment_direction == "down" else 0.0
            )
            if lowest >= 1000e3:
                raise ConfigError(
                    "orbit.semi_major_axis",
                    f'{orbit.semi_major_axis:g} m: with environment.atmosphere = "nrlmsis" '
                    f"the tether must come below 1000 km (the NRLMSIS range), but its lowest "
                    f"altitude is {lowest:g} m (give a lower orbit, or atmosphere = "
                    '"exponential" or "none")',
                )
            start = np.datetime64(orbit.epoch.rstrip("Z"), "ns")
            end = start + np.timedelta64(math.ceil(self.run.duration + 60.0), "s")
            lo, hi = np.datetime64("1957-10-01", "ns"), np.datetime64("2100-01-01", "ns")
            if start < lo or end >= hi:
                raise ConfigError(
                    "orbit.epoch",
                    f"{orbit.epoch!r}: the run (epoch to epoch + run.duration) must lie within "
                    "the NRLMSIS range 1957-10-01 to 2100-01-01",
                )
        if env.magnetic_field == "igrf" and env.current != 0.0:
            import numpy as np

            start = np.datetime64(orbit.epoch.rstrip("Z"), "ns")
            end = start + np.timedelta64(math.ceil(self.run.duration + 60.0), "s")
            lo, hi = np.datetime64("1900-01-01", "ns"), np.datetime64("2030-01-01", "ns")
            if start < lo or end > hi:
                raise ConfigError(
                    "orbit.epoch",
                    f"{orbit.epoch!r}: the run (epoch to epoch + run.duration) must lie within "
                    "the IGRF-14 range 1900-01-01 to 2030-01-01",
                )
        if env.atmosphere != "none":
            perigee_height = orbit.semi_major_axis * (1.0 - orbit.eccentricity) - _EARTH_RADIUS
            reach = self.longest_length
            if self.system.deployment_direction == "down" and reach >= perigee_height:
                at = "perigee " if orbit.eccentricity > 0.0 else ""
                raise ConfigError(
                    "system.tether_length"
                    if reach == self.system.tether_length
                    else "initial.length",
                    f"the deployed tether ({reach:g} m) would reach the ground from "
                    f"{perigee_height:g} m {at}altitude",
                )

    @property
    def longest_length(self) -> float:
        """The longest deployed length of the run, m: the initial or target length (the
        tether length when the law has no target and may pay out; the initial length when
        the law holds the drum)."""
        if LAWS[self.control.law].held:
            return float(self.initial.length)
        goal = self.control.goal_length
        if goal is None:
            return float(self.system.tether_length)
        return float(max(self.initial.length, goal))

    @property
    def environment_terms(self) -> tuple[ForceSettings, ...]:
        """The force terms that ``[orbit]`` and ``[environment]`` add (drag when
        ``environment.atmosphere`` is not "none")."""
        env, orbit = self.environment, self.orbit
        from .forces.drag import DragSettings, diameter_of
        from .forces.electrodynamic import ElectrodynamicSettings

        u0 = math.radians(orbit.argument_of_perigee_deg + orbit.true_anomaly_deg)
        placement = {
            "direction": self.system.deployment_direction,
            "semi_major_axis": orbit.semi_major_axis,
            "inclination": math.radians(orbit.inclination_deg),
            "raan": math.radians(orbit.raan_deg),
            "argument_of_latitude": u0,
            "epoch": orbit.epoch,
            "duration": self.run.duration,
            "reach": 1.05 * self.longest_length,
            "eccentricity": orbit.eccentricity,
            "argument_of_perigee": math.radians(orbit.argument_of_perigee_deg),
            "true_anomaly": math.radians(orbit.true_anomaly_deg),
            "gravity": orbit.gravity,
        }
        terms: list[ForceSettings] = []
        if env.magnetic_field != "none" and env.current != 0.0:
            terms.append(
                ElectrodynamicSettings(
                    magnetic_field=env.magnetic_field, current=env.current, **placement
                )
            )
        if env.atmosphere == "none":
            return tuple(terms)
        return (
            *terms,
            DragSettings(
                atmosphere=env.atmosphere,
                **placement,
                tether_diameter=diameter_of(self.system.cross_section),
                drag_coefficient_tether=env.drag_coefficient_tether,
                drag_coefficient_subsatellite=env.drag_coefficient_subsatellite,
                subsatellite_area=env.subsatellite_area,
                f107=env.f107,
                f107a=env.f107a,
                ap=env.ap,
                reference_density=env.reference_density,
                reference_altitude=env.reference_altitude,
                scale_height=env.scale_height,
            ),
        )

    @property
    def force_terms(self) -> tuple[ForceSettings, ...]:
        """Every force term of the run: the ``[[forces]]`` tables, then the terms of
        ``[environment]`` (what the steppers see, as one force set)."""
        return (*self.forces, *self.environment_terms)

    def dimensionless_system(self) -> DimensionlessSystem:
        """The system in the paper's variables, with R_0 = ``orbit.semi_major_axis``."""
        return self.system.dimensionless(self.orbit.semi_major_axis)

    @property
    def dt(self) -> float:
        """Time step, s: ``numerics.dt``, else from ``numerics.courant``, else the scheme's
        default (:attr:`dt_origin` says which).

        The default is the scheme's own (:meth:`~tetherdyn.numerics.schemes.Scheme.default_step`):
        for the explicit scheme the paper's step scaled with the grid, ``0.0365 s x dx / 250 m``
        (exactly 0.0365 s on the paper's grid, Courant number 0.9974); for imex the largest
        whole fraction ``output.interval / n`` of the output interval whose transverse Courant
        number ``c_t dt / dx`` is at most its ``default_transverse_courant`` (0.5), so output
        times fall on the requested grid (the headline numbers of the paper's runs hold there,
        docs/performance.md).
        """
        n = self.numerics
        if n.dt is not None:
            return n.dt
        c = self.system.wave_speed
        if n.courant is not None:
            return n.courant * n.dx / c
        own = self.scheme.default_step(n.dx, self.output.interval, self.transverse_wave_speed)
        return own if own is not None else PAPER_DT * (n.dx / PAPER_DX)

    @property
    def dt_origin(self) -> str:
        """Where :attr:`dt` comes from, in words (printed beside it in run summaries)."""
        n = self.numerics
        if n.dt is not None:
            return "set by numerics.dt"
        if n.courant is not None:
            return f"from numerics.courant = {n.courant:g}"
        own = self.scheme.default_transverse_courant
        if own is not None:
            return (
                f"{n.scheme} default: transverse Courant number <= {own:g}, "
                f"output.interval / {round(self.output.interval / self.dt)}"
            )
        return f"follows dx: {PAPER_DT:g} s x dx / {PAPER_DX:g} m"

    @property
    def scheme(self) -> Scheme:
        """The time-stepping scheme (:mod:`tetherdyn.numerics.schemes`), with its facts."""
        return SCHEMES[self.numerics.scheme]

    @property
    def dimensions(self) -> int:
        """Space dimensions of the run: 3 with out-of-plane motion, an out-of-plane force
        term or when ``numerics.dimensions = 3``, otherwise 2 (the planar code)."""
        setting = self.numerics.dimensions
        if setting == "auto":
            oop = self.initial.out_of_plane or any(f.out_of_plane for f in self.force_terms)
            return 3 if oop or self.orbit.gravity == "j2" else 2
        return int(setting)

    @property
    def slow_force_steps(self) -> int:
        """Steps k between two evaluations of the non-conservative force terms, the
        multirate kick (``numerics.slow_force_steps``; 0: the IMEX scheme takes them
        implicitly at every step, ``numerics.implicit_forces``).

        Unset, explicit: the largest k with k dt <= min(20 dx / c, 0.4 x 2 dx / c_t) (20 at
        the paper's step, 0.73 s): the explicit scheme carries the tether's elastic waves,
        and impulses of much more than that excite them (the kicks resonate with the
        longitudinal and transverse modes: measured from about 2 s on, docs/model.md 4.14).  IMEX
        (whose step is already a quarter of the grid's shortest transverse period): the
        slow forces load the tether smoothly along its length, so the interval is set by
        the slowest-resolved motion they drive, the fundamental transverse mode of the
        shortest tether of the run, k dt <= 0.02 x 2 l / c_t(l) (:attr:`fundamental_period`),
        and then the output interval's steps are cut into equal windows (the windows end at
        output times)."""
        if self.numerics.implicit_forces:
            return 0
        if self.numerics.slow_force_steps is not None:
            return self.numerics.slow_force_steps
        if self.numerics.scheme == "imex":
            n = self.steps_per_output
            span = SLOW_FORCE_IMEX_FRACTION * self.fundamental_period
            longest = n if span >= n * self.dt else max(1, math.floor(span / self.dt))
            return max(1, math.ceil(n / math.ceil(n / min(longest, n))))
        dx = self.numerics.dx
        span = SLOW_FORCE_COURANT * dx / self.system.wave_speed
        c_t = self.transverse_wave_speed
        if c_t > 0.0:
            span = min(span, SLOW_FORCE_PERIOD_FRACTION * 2.0 * dx / c_t)
        return max(1, math.floor(span / self.dt * (1.0 + 1e-9)))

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
        goal = self.control.goal_length
        lengths = [self.initial.length, 0.0 if goal is None else goal]
        longest = max(lengths) / self.system.tether_length
        eps = float(equilibrium_strain(longest, 0.0, sysd))
        return math.sqrt(max(eps, 0.0) * self.system.axial_stiffness / self.system.linear_density)

    @property
    def fundamental_period(self) -> float:
        """2 l / c_t(l), s: the period of the fundamental transverse mode of the shortest
        tether of the run (the initial or target length, whichever is shorter; c_t from its
        equilibrium tension at the reel-out point, Eqs. (6)-(7), as
        :attr:`transverse_wave_speed`)."""
        from .physics.equilibrium import equilibrium_strain

        sysd = self.system.dimensionless()
        goal = self.control.goal_length
        shortest = min(self.initial.length, math.inf if goal is None else goal)
        eps = float(equilibrium_strain(shortest / self.system.tether_length, 0.0, sysd))
        c_t = math.sqrt(max(eps, 0.0) * self.system.axial_stiffness / self.system.linear_density)
        return 2.0 * shortest / c_t if c_t > 0.0 else math.inf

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
        advice = self.scheme.step_advice(
            self.dt, self.numerics.dx, lambda: self.transverse_wave_speed
        )
        return [advice] if advice else []

    def to_dict(self) -> dict[str, Any]:
        d = self.model_dump(mode="json", exclude_none=True)
        if not d.get("forces"):  # no force terms: the layout of every earlier scenario
            d.pop("forces", None)
        return d


SECTIONS = ("system", "orbit", "environment", "initial", "control", "numerics", "run", "output")


def _section_models() -> dict[str, type[BaseModel]]:
    """The model of each section (for ``control``, the settings common to every law)."""
    return {
        "system": SystemParameters,
        "orbit": OrbitSettings,
        "environment": EnvironmentSettings,
        "initial": InitialState,
        "control": LawSettings,
        "numerics": NumericsSettings,
        "run": RunSettings,
        "output": OutputSettings,
    }


def control_models() -> dict[str, type[LawSettings]]:
    """The settings model of each registered control law, by ``control.law``."""
    return {name: law.Settings for name, law in LAWS.items()}


def section_fields(section: str) -> dict[str, FieldInfo]:
    """Every key of a section with its definition; for ``control``, the keys of every
    law (a key several laws share is given as the first of them defines it)."""
    if section != "control":
        return dict(_section_models()[section].model_fields)
    out: dict[str, FieldInfo] = {}
    for model in control_models().values():
        for key, info in model.model_fields.items():
            out.setdefault(key, info)
    return out


def field_info(key: str) -> FieldInfo:
    """The definition (description, unit, bounds) of a dotted scenario key."""
    sec, name = key.split(".", 1)
    return section_fields(sec)[name]


def valid_keys() -> list[str]:
    """Every dotted key a scenario accepts (``control``: the keys of any law)."""
    keys = ["name"]
    for sec in _section_models():
        keys += [f"{sec}.{f}" for f in section_fields(sec)]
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


#: Keys of earlier versions that a scenario may no longer give -> what replaced them.
REPLACED_KEYS = {
    "system.orbit_radius": (
        "orbit.semi_major_axis",
        "the orbit radius is the reference orbit's semi-major axis now (m; default 6620 km)",
    ),
}


def _refuse_replaced(key: str) -> None:
    if key in REPLACED_KEYS:
        new, why = REPLACED_KEYS[key]
        raise ConfigError(key, f"no longer a key: give {new} instead ({why})")


def build_scenario(data: dict[str, Any]) -> Scenario:
    """Validate a nested dict (TOML layout) into a :class:`Scenario`."""
    for key in data:
        if key not in (*SECTIONS, "name", "forces"):
            close = difflib.get_close_matches(key, SECTIONS, n=1, cutoff=0.5)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigError(key, f"unknown section{hint}; sections are {', '.join(SECTIONS)}")
    for sec in SECTIONS:
        if sec in data and not isinstance(data[sec], dict):
            raise ConfigError(sec, "must be a table of keys")
        for key in data.get(sec, {}):
            full = f"{sec}.{key}"
            _refuse_replaced(full)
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
        _refuse_replaced(key)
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
    law = out.get("control", {}).get("law")
    if any(key == "control.law" for key, _ in items) and isinstance(law, str) and law in LAWS:
        # a new law replaces the settings of the old one: keys the new law does not have
        # are dropped, unless given here too (then the law refuses them by name)
        given = {key for key, _ in items}
        own = LAWS[law].Settings.model_fields
        out["control"] = {
            k: v for k, v in out["control"].items() if k in own or f"control.{k}" in given
        }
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


def read_text_file(path: Path, key: str, what: str) -> str:
    """The UTF-8 text of ``path``; a directory, an unreadable file or bytes that are not
    text are refused as :class:`ConfigError` (``key``: what to name, ``what``: the kind
    of file expected)."""
    if path.is_dir():
        raise ConfigError(key, f"{path} is a directory, not a {what}")
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ConfigError(key, f"{path} is not a {what}: its bytes are not UTF-8 text") from None
    except OSError as exc:
        raise ConfigError(key, f"cannot read {path}: {exc.strerror or exc}") from None


def read_toml(source: str | Path) -> dict[str, Any]:
    """The raw table of a built-in scenario name or a TOML file; syntax errors name file, line and column."""
    path = Path(source)
    # a built-in name is the built-in scenario unless a file of that name exists (a folder
    # named like it, e.g. an output folder "deploy", does not shadow it)
    builtin = path.suffix != ".toml" and not path.is_file() and str(source) in builtin_scenarios()
    if not builtin and (path.suffix == ".toml" or path.exists()):
        if not path.exists():
            raise ConfigError("scenario", f"no such file: {path}")
        text, where = read_text_file(path, "scenario", "scenario file (TOML)"), str(path)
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
    lines += _forces_toml(d.get("forces", []))
    return "\n".join(lines)


def _forces_toml(tables: list[dict[str, Any]]) -> list[str]:
    """The ``[[forces]]`` tables of a scenario, then every registered term and its keys
    as comments (what a ``[[forces]]`` table may hold)."""
    lines: list[str] = []
    for table in tables:
        lines.append("[[forces]]")
        model = FORCES[table["kind"]].Settings
        for key, value in table.items():
            info = model.model_fields[key]
            unit = _unit_of(info)
            comment = f"  # {info.description}" + (f" [{unit}]" if unit else "")
            lines.append(f"{key} = {_toml_value(value)}{comment}")
        lines.append("")
    lines.append("# External force terms: one [[forces]] table per term, its kind one of")
    for kind, term in FORCES.items():
        if term.environment_key:
            continue
        keys = ", ".join(
            f"{k} [{_unit_of(i) or '1'}]"
            for k, i in term.Settings.model_fields.items()
            if k != "kind"
        )
        doc = (term.Settings.__doc__ or "").strip().rstrip(".")
        lines.append(f'#   "{kind}": {doc}; keys: {keys}')
    lines.append("")
    return lines


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(value)
