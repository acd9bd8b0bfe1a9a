"""The effect catalog: named physical or measurement-chain mechanisms, off in the baseline.

An effect fills the solver's data-driven hook slots (PHYSICS.md 2.4, ARCHITECTURE.md
"Effects and plugins"). The catalog itself is added with issue 6; until then it is empty and
every effect name in a spec is rejected as unknown.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class EffectParam:
    name: str
    unit: str
    default: float
    min: float
    max: float


@dataclass(frozen=True)
class Effect:
    name: str
    summary: str
    mechanism: str
    params: tuple[EffectParam, ...] = field(default_factory=tuple)
    channels: tuple[str, ...] = field(default_factory=tuple)
    version: str = "builtin"


def catalog() -> dict[str, Effect]:
    """Every effect known to this installation, by name."""
    return {}
