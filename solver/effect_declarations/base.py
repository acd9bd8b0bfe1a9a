"""What an effect is, as data: its name, documented parameters with ranges, claimed channels.

An ``Effect`` with ``apply`` and ``transform`` left ``None`` is a declaration: all the spec
needs to validate a use of it (name, parameter names and ranges). The built-in
implementations (``solver.effects``) attach ``apply`` (a physical effect: edits the built
``ShotModel`` before the time loop) or ``transform`` (a measurement-chain effect: changes the
recorded channels after the run) to these declarations. A reference-model effect (another
model's numerics, such as a tetrahedral mesh's locking) edits the model as a physical one does.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

ENTRY_POINT_GROUP = "babt.effects"

# channel groups an effect can claim (fnmatch patterns over RESULT.md channel names)
PLATE_CHANNELS = ("bfd", "plate.back_velocity")
PROJECTILE_CHANNELS = ("projectile.velocity", "projectile.length")  # the rod rides on the target
BODY_CHANNELS = (
    "*.pressure",
    "*.stress",
    "*.disp",
    "sternum.velocity",
    "sternum.accel",
    "vc_local",
)
PHYSICAL_CHANNELS = PLATE_CHANNELS + PROJECTILE_CHANNELS + BODY_CHANNELS


@dataclass(frozen=True)
class EffectParam:
    name: str
    unit: str
    default: float
    min: float
    max: float
    source: str = ""


@dataclass(frozen=True)
class Effect:
    name: str
    summary: str
    mechanism: str
    params: tuple[EffectParam, ...] = field(default_factory=tuple)
    channels: tuple[str, ...] = field(default_factory=tuple)
    version: str = "builtin"
    kind: str = "physical"  # or "measurement", or "reference_model" (another model's numerics)
    source: str = ""
    equations: str = ""
    apply: Callable[[Any, dict[str, float]], None] | None = None
    transform: Callable[[Any, dict[str, float]], None] | None = None

    def defaults(self) -> dict[str, float]:
        return {p.name: p.default for p in self.params}
