"""Idempotency-Key on every POST that creates something: the same key and body answer the
resource the first request made (same Location, nothing new stored); the same key with another
body is a 422 problem; keys are per tenant and per route. SQLite and PostgreSQL."""

from __future__ import annotations

import json
from typing import Any

import pytest
import sqlalchemy as sa
from svc_helpers import SHORT_SPEC, TINY_CSV, auth, problem

from service.db import Database
from service.engine.models import Job


def n_jobs(db: Database) -> int:
    with db.session() as s:
        return s.scalar(sa.select(sa.func.count()).select_from(Job)) or 0


@pytest.fixture
def measurement(client: Any, tenant: tuple[int, str]) -> str:
    r = client.post(
        "/v1/measurements", files={"file": ("m.csv", TINY_CSV)}, headers=auth(tenant[1])
    )
    assert r.status_code == 201, r.text
    return str(r.json()["id"])


def twice(client: Any, key: str, path: str, first: dict[str, Any], other: dict[str, Any]) -> str:
    h = {**auth(key), "Idempotency-Key": "k-1"}
    a = client.post(path, headers=h, **first)
    assert a.status_code in (201, 202), a.text
    b = client.post(path, headers=h, **first)
    assert b.status_code == a.status_code, b.text
    assert b.headers["location"] == a.headers["location"]
    assert b.json() == a.json()
    problem(client.post(path, headers=h, **other), 422)
    return str(a.headers["location"])


def test_comparisons_honour_the_key(
    client: Any, db: Database, tenant: tuple[int, str], measurement: str
) -> None:
    body = {"measurement_id": measurement, "spec": SHORT_SPEC}
    before = n_jobs(db)
    twice(client, tenant[1], "/v1/comparisons", {"json": body}, {"json": {**body, "shot": 2}})
    assert n_jobs(db) == before + 1
    # no key: two comparisons
    for _ in range(2):
        assert client.post("/v1/comparisons", json=body, headers=auth(tenant[1])).status_code == 202
    assert n_jobs(db) == before + 3


def test_studies_and_revisions_honour_the_key(
    client: Any, db: Database, tenant: tuple[int, str], measurement: str
) -> None:
    body = {"measurement_id": measurement, "spec": SHORT_SPEC, "name": "a"}
    location = twice(
        client, tenant[1], "/v1/studies", {"json": body}, {"json": {**body, "name": "b"}}
    )
    before = n_jobs(db)
    revisions = f"{location}/revisions"
    twice(client, tenant[1], revisions, {"json": {"note": "x"}}, {"json": {"note": "y"}})
    assert n_jobs(db) == before + 1
    assert len(client.get(location, headers=auth(tenant[1])).json()["revisions"]) == 2


def test_measurements_honour_the_key(client: Any, tenant: tuple[int, str]) -> None:
    channel = {"name": "bfd", "unit": "mm", "time_s": [0, 1e-6], "values": [0, 1]}
    twice(
        client,
        tenant[1],
        "/v1/measurements",
        {"json": {"channels": [channel]}},
        {"json": {"channels": [{**channel, "values": [0, 2]}]}},
    )
    files = {"file": ("m.csv", TINY_CSV)}
    h = {**auth(tenant[1]), "Idempotency-Key": "k-2"}
    a = client.post("/v1/measurements", files=files, headers=h)
    b = client.post("/v1/measurements", files=files, headers=h)
    assert a.status_code == b.status_code == 201 and a.json()["id"] == b.json()["id"]
    r = client.post("/v1/measurements", files=files, data={"name": "other"}, headers=h)
    problem(r, 422)


def test_keys_are_per_tenant(
    client: Any, db: Database, tenant: tuple[int, str], measurement: str
) -> None:
    from service.tenants.service import create_api_key

    with db.session(write=True) as session:
        _, other_key = create_api_key(session, tenant_name="other")
    h = {"Idempotency-Key": "shared"}
    channel = {"name": "bfd", "unit": "mm", "time_s": [0, 1e-6], "values": [0, 1]}
    body = json.dumps({"channels": [channel]})
    ids = [
        client.post(
            "/v1/measurements",
            content=body,
            headers={**auth(k), **h, "content-type": "application/json"},
        ).json()["id"]
        for k in (tenant[1], other_key)
    ]
    assert ids[0] != ids[1]
