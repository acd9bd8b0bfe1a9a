"""The effect catalog: named physical or measurement-chain mechanisms, off in the baseline.

An effect (PHYSICS.md 2.4, VALIDATION.md 5) has a few bounded parameters and an off state.
It acts only through data (ARCHITECTURE.md "Effects and plugins"):

- a physical effect's ``apply(model, params)`` edits the arrays of a built ``ShotModel``
  before the time loop: material-table columns reserved for it (Prony terms, Cowper-Symonds,
  compaction), contact gaps and stiffnesses, the laminate's per-segment bending multiplier,
  rows of the built-in source table (``kernels.timeloop``: constant forces, linear springs and
  dashpots on laminate or tissue nodes). No kernel is recompiled for any combination.
- a measurement-chain effect's ``transform(histories, params)`` changes recorded channels
  (sensor gain and lag, mount resonance) after the run. Physical effects never do that.

Effects from other packages register through the ``babt.effects`` entry point group: each
entry point names an ``Effect`` object (or a callable returning one or a list of them); its
``version`` goes into result provenance.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from importlib import import_module
from importlib.metadata import entry_points
from typing import Any

ENTRY_POINT_GROUP = "babt.effects"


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
    kind: str = "physical"  # or "measurement"
    source: str = ""
    equations: str = ""
    apply: Callable[[Any, dict[str, float]], None] | None = None
    transform: Callable[[Any, dict[str, float]], None] | None = None

    def defaults(self) -> dict[str, float]:
        return {p.name: p.default for p in self.params}


def _builtin() -> list[Effect]:
    # Imported lazily (the effect modules import the solver's assembly, which imports the
    # spec, which imports this package). Importing the submodule ``catalog`` binds its name on
    # this package and would shadow the function, so the function is bound again afterwards.
    module = import_module(f"{__name__}.catalog")
    globals()["catalog"] = _catalog
    return list(module.BUILTIN_EFFECTS)


def _plugins() -> list[Effect]:
    found: list[Effect] = []
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        obj = ep.load()
        if callable(obj) and not isinstance(obj, Effect):
            obj = obj()
        items = obj if isinstance(obj, list | tuple) else [obj]
        for item in items:
            if not isinstance(item, Effect):
                raise TypeError(f"entry point {ep.name!r} of {ENTRY_POINT_GROUP} is not an Effect")
            found.append(item)
    return found


@cache
def _catalog() -> dict[str, Effect]:
    """Every effect known to this installation (built-in first, then plugins), by name."""
    out: dict[str, Effect] = {}
    for effect in _builtin() + _plugins():
        if effect.name in out:
            raise ValueError(f"effect {effect.name!r} is registered twice")
        out[effect.name] = effect
    return out


catalog = _catalog
