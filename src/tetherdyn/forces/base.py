"""What every external force term is made of (the interface; docs/extending.md).

A term is a class derived from :class:`ForceTerm`, in a module of its own, holding

* ``Settings``: its validated scenario settings (a :class:`ForceSettings` model, SI units),
  one ``[[forces]]`` table of a scenario whose ``kind`` is the term's ``name``;
* ``parameters``: its settings made dimensionless (through
  :class:`~tetherdyn.parameters.Scaling` only), the float vector its compiled function reads;
* ``function``: a numba function of the one signature
  :data:`tetherdyn.physics.force_terms.FORCE_SIGNATURE` acting on the whole node arrays
  (force, and when asked its Jacobian blocks, its potential or its power), in the run's
  dimension: (n, 2) node arrays in a planar run, (n, 3) in a 3-D one (``pos.shape[1]``);
* ``Settings.out_of_plane``: True when the settings give the term an out-of-plane (Z)
  component, which makes a run 3-D (``numerics.dimensions = "auto"``);
* ``conservative``: True when the force is ``-grad V`` of a potential its function returns
  (the Hamiltonian includes it); otherwise its work is integrated from its power (the
  ``force_work`` series) so that the energy balance H(t) - H(0) = work closes.

The time steppers see nothing else (:class:`tetherdyn.physics.force_terms.ForceSet`).
The registry of the terms by kind is :mod:`tetherdyn.forces.terms`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ..parameters import DimensionlessSystem, Scaling


class ForceSettings(BaseModel):
    """One ``[[forces]]`` table: the term's ``kind``, then its own keys (SI units)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    kind: str = Field(description="Force term (the registry tetherdyn.forces.terms)")

    @property
    def out_of_plane(self) -> bool:
        """Whether the term pushes out of the orbit plane (then the run is 3-D: a planar
        run would leave its Z component out).  Terms with an out-of-plane setting override it."""
        return False


@dataclass(frozen=True)
class ForceTerm:
    """Base of the force terms (class attributes only; one object per configured table)."""

    name: ClassVar[str]
    Settings: ClassVar[type[ForceSettings]]
    conservative: ClassVar[bool]
    function: ClassVar[Any]
    #: the scenario key that adds the term (e.g. ``environment.atmosphere``), or None for a
    #: term configured by a ``[[forces]]`` table
    environment_key: ClassVar[str | None] = None

    @classmethod
    def parameters(cls, settings: Any, scaling: Scaling, system: DimensionlessSystem) -> np.ndarray:
        """The term's dimensionless parameter vector (what ``function`` reads as ``p``)."""
        raise NotImplementedError
