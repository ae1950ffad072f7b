"""System parameters (SI) and the paper's nondimensionalization.

The defaults are Table 1 of the paper; the orbit radius of Sec. V (6620 km) is the default
of the scenario's ``orbit.semi_major_axis`` (:data:`DEFAULT_ORBIT_RADIUS`).
:class:`Scaling` is the *only* place where SI values are turned into the paper's
dimensionless variables (length ``L``, time ``L / sqrt(E_T A_T / rho_T)``, mass
``rho_T L``) and back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

from .units import parse_length, reject_bool

Length = Annotated[float, BeforeValidator(parse_length)]
#: A plain number: booleans are refused.
Real = Annotated[float, BeforeValidator(reject_bool)]

Quantity = Literal[
    "length",
    "time",
    "mass",
    "velocity",
    "acceleration",
    "rate",
    "force",
    "torque",
    "energy",
    "area",
    "density",
    "power",
]

#: The paper's orbit radius R_0 (Sec. V), m: the default of ``orbit.semi_major_axis``.
DEFAULT_ORBIT_RADIUS = 6620e3


class SystemParameters(BaseModel):
    """Physical parameters of the tethered subsatellite system, SI units (Table 1).

    Every field is validated when the object is built; the object is immutable.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    tether_length: Length = Field(
        130e3,
        gt=0,
        allow_inf_nan=False,
        description="Total unstretched tether length L",
        json_schema_extra={"unit": "m"},
    )
    youngs_modulus: Real = Field(
        7.0e10,
        gt=0,
        allow_inf_nan=False,
        description="Young's modulus E_T",
        json_schema_extra={"unit": "Pa"},
    )
    cross_section: Real = Field(
        3.14e-6,
        gt=0,
        allow_inf_nan=False,
        description="Tether cross section A_T",
        json_schema_extra={"unit": "m^2"},
    )
    linear_density: Real = Field(
        4.71e-3,
        gt=0,
        allow_inf_nan=False,
        description="Mass per unit length rho_T",
        json_schema_extra={"unit": "kg/m"},
    )
    drum_mass: Real = Field(
        1500.0,
        gt=0,
        allow_inf_nan=False,
        description="Reel drum mass m_D (solid disc)",
        json_schema_extra={"unit": "kg"},
    )
    subsatellite_mass: Real = Field(
        500.0,
        gt=0,
        allow_inf_nan=False,
        description="Subsatellite mass m_S",
        json_schema_extra={"unit": "kg"},
    )
    drum_radius: Length = Field(
        1.0,
        gt=0,
        allow_inf_nan=False,
        description="Drum radius r_D",
        json_schema_extra={"unit": "m"},
    )
    drum_offset: Length = Field(
        12.0,
        ge=0,
        allow_inf_nan=False,
        description="Distance |d| of the drum axis P from the centre of mass",
        json_schema_extra={"unit": "m"},
    )
    drum_angle: Real = Field(
        math.pi / 3,
        ge=-math.pi,
        le=math.pi,
        allow_inf_nan=False,
        description="Angle alpha of d from the local vertical",
        json_schema_extra={"unit": "rad"},
    )
    orbit_rate: Real = Field(
        1.18e-3,
        gt=0,
        allow_inf_nan=False,
        description="Orbital angular velocity Omega",
        json_schema_extra={"unit": "rad/s"},
    )
    deployment_direction: Literal["up", "down"] = Field(
        "up",
        description=(
            "Side of the main body the subsatellite goes to: up (radially out, the paper's "
            "runs) or down (toward the Earth); the kernels' X axis points that way (drum_angle "
            "is measured from it)"
        ),
    )

    @property
    def axial_stiffness(self) -> float:
        """E_T A_T, N."""
        return self.youngs_modulus * self.cross_section

    @property
    def wave_speed(self) -> float:
        """Longitudinal wave speed sqrt(E_T A_T / rho_T), m/s."""
        return math.sqrt(self.axial_stiffness / self.linear_density)

    @property
    def scaling(self) -> Scaling:
        return Scaling.from_parameters(self)

    def dimensionless(self, orbit_radius: float = DEFAULT_ORBIT_RADIUS) -> DimensionlessSystem:
        """The same system in the paper's dimensionless variables; ``orbit_radius`` R_0 [m]
        (the scenario's ``orbit.semi_major_axis``; it enters only constant terms of H, Eq. 8)."""
        s = self.scaling
        return DimensionlessSystem(
            omega=self.orbit_rate * s.time,
            subsatellite_mass=self.subsatellite_mass / s.mass,
            drum_mass=self.drum_mass / s.mass,
            drum_radius=self.drum_radius / s.length,
            d_cos_alpha=self.drum_offset * math.cos(self.drum_angle) / s.length,
            d_sin_alpha=self.drum_offset * math.sin(self.drum_angle) / s.length,
            orbit_radius=orbit_radius / s.length,
        )


@dataclass(frozen=True)
class Scaling:
    """The paper's nondimensionalization (Sec. II, "Equations of Motion").

    length unit ``L`` (m), time unit ``L / c`` with ``c = sqrt(E_T A_T / rho_T)`` (s),
    mass unit ``rho_T L`` (kg). Derived: force unit ``E_T A_T`` (N), so the
    dimensionless tension equals the strain.
    """

    length: float
    time: float
    mass: float

    @classmethod
    def from_parameters(cls, p: SystemParameters) -> Scaling:
        return cls(
            length=p.tether_length,
            time=p.tether_length / p.wave_speed,
            mass=p.linear_density * p.tether_length,
        )

    def unit(self, quantity: Quantity) -> float:
        """SI size of one dimensionless unit of ``quantity``."""
        L, T, M = self.length, self.time, self.mass
        return {
            "length": L,
            "time": T,
            "mass": M,
            "velocity": L / T,
            "acceleration": L / T**2,
            "rate": 1.0 / T,
            "force": M * L / T**2,
            "torque": M * L**2 / T**2,
            "energy": M * L**2 / T**2,
            "area": L**2,
            "density": M / L**3,
            "power": M * L**2 / T**3,
        }[quantity]

    def to_dimensionless(self, value, quantity: Quantity):
        """SI value(s) -> dimensionless."""
        return value / self.unit(quantity)

    def to_si(self, value, quantity: Quantity):
        """Dimensionless value(s) -> SI."""
        return value * self.unit(quantity)


@dataclass(frozen=True)
class DimensionlessSystem:
    """Dimensionless constants used by the physics kernels (symbols of Eq. 2)."""

    omega: float  # Omega
    subsatellite_mass: float  # m_S
    drum_mass: float  # m_D
    drum_radius: float  # r_D
    d_cos_alpha: float  # d cos(alpha)
    d_sin_alpha: float  # d sin(alpha)
    orbit_radius: float  # R_0
