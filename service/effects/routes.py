"""GET /v1/effects: the effect catalog (built-in effects first, then plugins) as API.md shows."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from solver.effects import Effect, catalog

from ..auth import CurrentTenant

router = APIRouter(prefix="/v1/effects", tags=["effects"])


def effect_json(effect: Effect) -> dict[str, Any]:
    """One catalog entry: name, summary, mechanism, params with unit, default and bounds,
    the channels it acts on, and its kind and version (a plugin's version is in provenance)."""
    return {
        "name": effect.name,
        "summary": effect.summary,
        "mechanism": effect.mechanism,
        "params": [
            {"name": p.name, "unit": p.unit, "default": p.default, "min": p.min, "max": p.max}
            for p in effect.params
        ],
        "channels": list(effect.channels),
        "kind": effect.kind,
        "version": effect.version,
    }


@router.get("")
def list_effects(tenant: CurrentTenant) -> list[dict[str, Any]]:
    """Every effect a spec may name in ``effects[]``, with its parameters' bounds."""
    return [effect_json(e) for e in catalog().values()]
