"""Units accepted in measurement files and their conversion to SI (FORMATS.md).

Each accepted spelling maps to ``(SI unit, factor)`` with ``value_SI = factor * value``.
The measurement CSV accepts m, mm, cm; Pa, kPa, MPa; m/s, mm/ms; m/s^2, g. ISO-MME files spell
the same units their own way (``m/s**2``, ``G``), so those aliases are accepted too.
Standard gravity g = 9.80665 m/s^2 (CGPM 1901, ISO 80000-3).
"""

from __future__ import annotations

STANDARD_GRAVITY_M_S2 = 9.80665

_UNITS: dict[str, tuple[str, float]] = {
    # length
    "m": ("m", 1.0),
    "mm": ("m", 1e-3),
    "cm": ("m", 1e-2),
    # pressure and stress
    "pa": ("Pa", 1.0),
    "kpa": ("Pa", 1e3),
    "mpa": ("Pa", 1e6),
    "gpa": ("Pa", 1e9),
    "n/m^2": ("Pa", 1.0),
    "n/mm^2": ("Pa", 1e6),
    "n/mm**2": ("Pa", 1e6),
    "bar": ("Pa", 1e5),
    # velocity
    "m/s": ("m/s", 1.0),
    "mm/ms": ("m/s", 1.0),
    "mm/s": ("m/s", 1e-3),
    "km/h": ("m/s", 1.0 / 3.6),
    # acceleration
    "m/s^2": ("m/s^2", 1.0),
    "m/s**2": ("m/s^2", 1.0),
    "m/s2": ("m/s^2", 1.0),
    "m/(s*s)": ("m/s^2", 1.0),
    "mm/ms^2": ("m/s^2", 1e3),
    "mm/ms**2": ("m/s^2", 1e3),
    "g": ("m/s^2", STANDARD_GRAVITY_M_S2),
    "g0": ("m/s^2", STANDARD_GRAVITY_M_S2),
    # time
    "s": ("s", 1.0),
    "ms": ("s", 1e-3),
    "us": ("s", 1e-6),
    # dimensionless
    "1": ("1", 1.0),
    "-": ("1", 1.0),
    "%": ("1", 1e-2),
}


def to_si(unit: str) -> tuple[str, float]:
    """``(SI unit, factor)`` for a unit spelling; case-insensitive; unknown raises KeyError."""
    key = unit.strip().replace(" ", "").lower()
    if key not in _UNITS:
        raise KeyError(unit)
    return _UNITS[key]


def accepted_units() -> list[str]:
    """The unit spellings ``to_si`` knows, for error messages."""
    return sorted(_UNITS)


def dimension_matches(si_unit: str, expected_si_unit: str) -> bool:
    """Whether a converted unit fits a channel; channels of unknown unit ('1') take anything."""
    return expected_si_unit == "1" or si_unit == expected_si_unit
