"""Effect declarations: the catalog's names, parameters and ranges as pure data.

The spec validates effect uses against ``declared()``: the built-in declarations (one module
per group: ``contact``, ``laminate``, ``tissue``, ``measurement``, ``reference_model``) and
the effects other packages register through the ``babt.effects`` entry point group. Each
entry point names an ``Effect`` object (or a callable returning one or a list of them); its
``version`` goes into result provenance. Nothing here imports the model: the implementations
live in ``solver.effects``, whose ``catalog()`` pairs these declarations with them.
"""

from __future__ import annotations

from functools import cache
from importlib.metadata import entry_points

from .base import ENTRY_POINT_GROUP, Effect, EffectParam
from .contact import EFFECTS as _CONTACT
from .laminate import EFFECTS as _LAMINATE
from .measurement import EFFECTS as _MEASUREMENT
from .reference_model import EFFECTS as _REFERENCE_MODEL
from .tissue import EFFECTS as _TISSUE

BUILTIN_DECLARATIONS: tuple[Effect, ...] = (
    _CONTACT + _LAMINATE + _TISSUE + _MEASUREMENT + _REFERENCE_MODEL
)


@cache
def plugins() -> tuple[Effect, ...]:
    """The effects registered by installed packages (``babt.effects`` entry points)."""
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
    return tuple(found)


def by_name(effects: tuple[Effect, ...]) -> dict[str, Effect]:
    """The effects keyed by name, in order; a name given twice is an error."""
    out: dict[str, Effect] = {}
    for effect in effects:
        if effect.name in out:
            raise ValueError(f"effect {effect.name!r} is registered twice")
        out[effect.name] = effect
    return out


def declared() -> dict[str, Effect]:
    """Every effect known to this installation (built-in declarations first, then plugins)."""
    return by_name(BUILTIN_DECLARATIONS + plugins())


__all__ = [
    "BUILTIN_DECLARATIONS",
    "ENTRY_POINT_GROUP",
    "Effect",
    "EffectParam",
    "by_name",
    "declared",
    "plugins",
]
