"""Parsing of SI quantities written with a unit suffix ("100km", "2h")."""

from __future__ import annotations

import re

_LENGTH = {"m": 1.0, "km": 1e3, "mm": 1e-3, "cm": 1e-2}
_TIME = {"s": 1.0, "min": 60.0, "h": 3600.0, "d": 86400.0, "ms": 1e-3}
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_PATTERN = re.compile(rf"^\s*({_NUMBER})\s*([a-zA-Z]*)\s*$")


def reject_bool(value: object) -> object:
    """Refuse booleans where a number is expected (pydantic would read true as 1.0)."""
    if isinstance(value, bool):
        raise ValueError(f"expected a number, got the boolean {str(value).lower()}")
    return value


def _parse(value: object, table: dict[str, float], what: str) -> object:
    value = reject_bool(value)
    if not isinstance(value, str):
        return value
    match = _PATTERN.match(value)
    if not match:
        raise ValueError(f"cannot read {value!r} as a {what}")
    number, suffix = match.groups()
    if suffix == "":
        return float(number)
    if suffix not in table:
        allowed = ", ".join(table)
        raise ValueError(f"unknown {what} unit {suffix!r} in {value!r} (use {allowed})")
    return float(number) * table[suffix]


def parse_length(value: object) -> object:
    """Metres from ``1500``, ``"1500"``, ``"1500 m"`` or ``"1.5km"``; other types pass through."""
    return _parse(value, _LENGTH, "length")


def parse_time(value: object) -> object:
    """Seconds from ``3600``, ``"3600 s"``, ``"60min"`` or ``"1h"``."""
    return _parse(value, _TIME, "time")
