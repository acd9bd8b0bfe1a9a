"""GET /v1/effects: the catalog in API.md's shape (the installed catalog, and a stand-in effect
checked field by field), behind the API key. SQLite and PostgreSQL."""

from __future__ import annotations

from typing import Any

import pytest
from svc_helpers import auth

from service.effects import routes
from solver.effects import Effect, EffectParam, catalog


def test_the_installed_catalog(client: Any, tenant: tuple[int, str]) -> None:
    r = client.get("/v1/effects", headers=auth(tenant[1]))
    assert r.status_code == 200
    body = r.json()
    assert [e["name"] for e in body] == list(catalog())
    for e in body:
        assert {"name", "summary", "mechanism", "params", "channels"} <= set(e)
        assert e["summary"] and e["mechanism"]
        for p in e["params"]:
            assert set(p) == {"name", "unit", "default", "min", "max"}
            assert p["min"] <= p["default"] <= p["max"]


def test_the_shape_of_one_effect(
    client: Any, tenant: tuple[int, str], monkeypatch: pytest.MonkeyPatch
) -> None:
    gap = Effect(
        name="test_gap",
        summary="an air gap between insert and chest",
        mechanism="contact opens at a gap",
        params=(EffectParam("gap_mm", "mm", 0.0, 0.0, 20.0, source="assumed"),),
        channels=("bfd", "sternum.accel"),
        version="1.2",
    )
    monkeypatch.setattr(routes, "catalog", lambda: {"test_gap": gap})
    body = client.get("/v1/effects", headers=auth(tenant[1])).json()
    assert body == [
        {
            "name": "test_gap",
            "summary": "an air gap between insert and chest",
            "mechanism": "contact opens at a gap",
            "params": [{"name": "gap_mm", "unit": "mm", "default": 0.0, "min": 0.0, "max": 20.0}],
            "channels": ["bfd", "sternum.accel"],
            "kind": "physical",
            "version": "1.2",
        }
    ]


def test_the_catalog_needs_a_key(client: Any) -> None:
    r = client.get("/v1/effects")
    assert r.status_code == 401
    assert r.headers["content-type"].startswith("application/problem+json")
