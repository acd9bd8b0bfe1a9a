"""The built-in effect catalog (PHYSICS.md 2.4): eleven mechanisms, each off in the baseline.

- interface (``contact_effects``): armor_body_gap, curvature_mismatch, trauma_pad; they set
  the contact gap0, kc and cc and may move the laminate;
- laminate (``laminate_effects``): laminate_delamination (S_BEND per segment), edge_support
  (source springs of kind 3);
- tissue (``tissue_effects``): cavity_gaps, tissue_viscoelasticity, strain_rate_hardening,
  compaction; material-table columns (and lumped masses);
- measurement (``measurement_effects``): sensor_interface, accelerometer_mount; recorded
  channels only.

Every effect's defaults are its off state, and with them ``apply``/``transform`` change nothing
(tests/effects check the run is bit-identical to the baseline). ``channels`` are fnmatch
patterns over RESULT.md channel names.
"""

from __future__ import annotations

import sys
import types

from . import Effect
from .contact_effects import EFFECTS as _CONTACT
from .laminate_effects import EFFECTS as _LAMINATE
from .measurement_effects import EFFECTS as _MEASUREMENT
from .tissue_effects import EFFECTS as _TISSUE

BUILTIN_EFFECTS: tuple[Effect, ...] = _CONTACT + _LAMINATE + _TISSUE + _MEASUREMENT


# Stopgap: importing this module binds the attribute ``solver.effects.catalog`` to it, which
# shadows the registry's ``catalog()`` function for any later ``from solver.effects import
# catalog``. So the module also answers as that function (call, ``cache_clear``). It can go
# once ``solver/effects/__init__.py`` restores its function (docs/requests_effects.md).
_REGISTRY_CATALOG = getattr(sys.modules[__package__], "catalog", None)


class _CatalogModule(types.ModuleType):
    def __call__(self) -> dict[str, Effect]:
        return _REGISTRY_CATALOG()  # type: ignore[misc]

    def cache_clear(self) -> None:
        _REGISTRY_CATALOG.cache_clear()  # type: ignore[union-attr]


if callable(_REGISTRY_CATALOG) and not isinstance(_REGISTRY_CATALOG, types.ModuleType):
    sys.modules[__name__].__class__ = _CatalogModule
