"""Presets are data: one JSON file per projectile, armour, armour material and impact site.

Adding a preset is adding a file to the matching folder. Every uncertain value is an entry
``{"value", "unit", "min", "max", "source"}``; calibration writes ``"calibrated"`` records
beside the value (target, range allowed, value found).
"""

from __future__ import annotations

import hashlib
import json
from functools import cache
from importlib import resources
from typing import Any

KINDS = ("projectiles", "armors", "materials", "impact_sites")


@cache
def names(kind: str) -> tuple[str, ...]:
    """Names of the presets of one kind (file stems), sorted."""
    folder = resources.files(__package__).joinpath(kind)
    return tuple(sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".json")))


@cache
def _load_text(kind: str, name: str) -> str:
    if kind not in KINDS:
        raise KeyError(kind)
    if name not in names(kind):
        raise KeyError(name)
    return resources.files(__package__).joinpath(kind, f"{name}.json").read_text()


def load(kind: str, name: str) -> dict[str, Any]:
    """A fresh copy of preset ``name`` of ``kind``; KeyError when there is none."""
    return json.loads(_load_text(kind, name))


def value(entry: Any) -> Any:
    """The number of a parameter entry (``{"value": ...}``) or the entry itself."""
    return entry["value"] if isinstance(entry, dict) and "value" in entry else entry


def parameters(kind: str, name: str) -> dict[str, float]:
    """The preset's model parameters as plain numbers (SI units, names carry the unit)."""
    return {k: value(v) for k, v in load(kind, name).get("parameters", {}).items()}


@cache
def digest() -> str:
    """SHA-256 over every preset file: part of the solver version, so a recalibrated preset
    never reuses a cached result computed with the old values."""
    h = hashlib.sha256()
    for kind in KINDS:
        for name in names(kind):
            h.update(f"{kind}/{name}\n".encode())
            h.update(_load_text(kind, name).encode())
    return h.hexdigest()
