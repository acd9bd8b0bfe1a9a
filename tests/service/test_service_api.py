"""HTTP API of /v1/jobs and the operations routes, in-process with the app's own client.

Malformed bodies must give 4xx problem+json naming the field and store nothing; a tenant sees
only its own jobs; Idempotency-Key replays; pagination; result and histories sub-resources.
"""

from __future__ import annotations

import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import sqlalchemy as sa
from svc_helpers import auth

from service.db import Database
from service.engine import kinds, queue
from service.engine.models import Job
from solver.result import Histories

ROOT = Path(__file__).resolve().parents[2]
PAPER_B1 = json.loads((ROOT / "examples" / "paper_b1.json").read_text())


def problem(r: Any, status: int) -> dict[str, Any]:
    assert r.status_code == status, r.text
    assert r.headers["content-type"].startswith("application/problem+json")
    body = r.json()
    assert body["status"] == status and body["title"] and "type" in body and "instance" in body
    return body


def job_count(db: Database) -> int:
    with db.session() as s:
        return s.scalar(sa.select(sa.func.count()).select_from(Job)) or 0


def test_submit_gives_202_location_and_a_queued_job(client: Any, tenant: tuple[int, str]) -> None:
    r = client.post("/v1/jobs", json=PAPER_B1, headers=auth(tenant[1]))
    assert r.status_code == 202
    body = r.json()
    assert r.headers["location"] == f"/v1/jobs/{body['id']}"
    assert body["status"] == "queued" and body["kind"] == "simulation" and body["attempts"] == 0
    assert body["run"] == 0
    got = client.get(r.headers["location"], headers=auth(tenant[1])).json()
    for key in (
        "id",
        "status",
        "progress",
        "stage",
        "created_at",
        "started_at",
        "finished_at",
        "attempts",
        "error",
    ):
        assert key in got
    assert got["id"] == body["id"] and got["progress"] == 0.0
    problem(client.get(f"/v1/jobs/{body['id']}/result", headers=auth(tenant[1])), 409)


def test_every_example_spec_is_accepted(client: Any, tenant: tuple[int, str]) -> None:
    for path in sorted((ROOT / "examples").glob("*.json")):
        r = client.post("/v1/jobs", json=json.loads(path.read_text()), headers=auth(tenant[1]))
        assert r.status_code == 202, (path.name, r.text)


@pytest.mark.parametrize(
    "patch, field",
    [
        ({"colour": "red"}, "colour"),
        ({"projectile": {"velocity_m_s": 872.1, "spin": 3}}, "projectile.spin"),
        ({"projectile": {"velocity_m_s": "fast"}}, "projectile.velocity_m_s"),
        ({"projectile": {"velocity_m_s": 5000}}, "projectile.velocity_m_s"),
        ({"solver": {"t_end_us": 10}}, "solver.t_end_us"),
        ({"shots": [{"velocity_m_s": 800}, {"velocity_m_s": -1}]}, "shots[1].velocity_m_s"),
        ({"armor": {"preset": "cardboard"}}, "armor.preset"),
        ({"effects": [{"name": "no_such_effect"}]}, "effects[0]"),
    ],
)
def test_bad_fields_are_422_naming_the_field_and_store_nothing(
    client: Any, db: Database, tenant: tuple[int, str], patch: dict, field: str
) -> None:
    spec = {**PAPER_B1, **patch}
    body = problem(client.post("/v1/jobs", json=spec, headers=auth(tenant[1])), 422)
    fields = [e["field"] for e in body["errors"]]
    assert any(f.startswith(field) for f in fields), fields
    assert job_count(db) == 0


@pytest.mark.parametrize("token", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_non_finite_numbers_are_refused(
    client: Any, db: Database, tenant: tuple[int, str], token: str
) -> None:
    text = json.dumps(PAPER_B1).replace("872.1", token)
    headers = {**auth(tenant[1]), "content-type": "application/json"}
    r = client.post("/v1/jobs", content=text, headers=headers)
    assert 400 <= r.status_code < 500
    body = problem(r, r.status_code)
    assert any("velocity_m_s" in e["field"] for e in body["errors"]), body
    assert job_count(db) == 0


@pytest.mark.parametrize(
    "content, status",
    [(b'{"projectile": ', 400), (b"[1, 2]", 422), (b"", 422), (b"not json", 400)],
)
def test_malformed_json_is_a_problem(
    client: Any, db: Database, tenant: tuple[int, str], content: bytes, status: int
) -> None:
    headers = {**auth(tenant[1]), "content-type": "application/json"}
    problem(client.post("/v1/jobs", content=content, headers=headers), status)
    assert job_count(db) == 0


def test_a_2_mib_body_is_413(client: Any, db: Database, tenant: tuple[int, str]) -> None:
    big = json.dumps({**PAPER_B1, "name": "x" * (2 << 20)})
    headers = {**auth(tenant[1]), "content-type": "application/json"}
    problem(client.post("/v1/jobs", content=big, headers=headers), 413)

    def chunks() -> Any:  # no Content-Length: counted as it arrives
        for k in range(0, len(big), 65536):
            yield big[k : k + 65536].encode()

    problem(client.post("/v1/jobs", content=chunks(), headers=headers), 413)
    assert job_count(db) == 0


def test_keys_and_tenants(client: Any, db: Database, tenant: tuple[int, str]) -> None:
    from service.tenants.service import create_api_key

    problem(client.post("/v1/jobs", json=PAPER_B1), 401)
    r = client.get("/v1/jobs", headers={"Authorization": "Bearer babt_wrong"})
    assert problem(r, 401) and r.headers["www-authenticate"].startswith("Bearer")
    problem(client.get("/v1/jobs", headers={"Authorization": "Basic abc"}), 401)
    mine = client.post("/v1/jobs", json=PAPER_B1, headers=auth(tenant[1])).json()["id"]
    with db.session(write=True) as s:
        _, other_key = create_api_key(s, tenant_name="other")
    other = auth(other_key)
    for method, path in [
        ("GET", f"/v1/jobs/{mine}"),
        ("GET", f"/v1/jobs/{mine}/result"),
        ("GET", f"/v1/jobs/{mine}/histories"),
        ("DELETE", f"/v1/jobs/{mine}"),
    ]:
        problem(client.request(method, path, headers=other), 404)
    assert client.get("/v1/jobs", headers=other).json()["items"] == []
    assert client.get(f"/v1/jobs/{mine}", headers=auth(tenant[1])).json()["status"] == "queued"


def test_idempotency_key(client: Any, db: Database, tenant: tuple[int, str]) -> None:
    h = {**auth(tenant[1]), "Idempotency-Key": "order-17"}
    first = client.post("/v1/jobs", json=PAPER_B1, headers=h)
    again = client.post("/v1/jobs", json=dict(reversed(list(PAPER_B1.items()))), headers=h)
    assert first.status_code == again.status_code == 202
    assert first.json()["id"] == again.json()["id"]
    assert again.headers["location"] == first.headers["location"]
    other = {**PAPER_B1, "projectile": {**PAPER_B1["projectile"], "velocity_m_s": 800.0}}
    body = problem(client.post("/v1/jobs", json=other, headers=h), 422)
    assert "Idempotency-Key" in body["detail"]
    fresh = client.post("/v1/jobs", json=PAPER_B1, headers=auth(tenant[1]))
    assert fresh.json()["id"] != first.json()["id"]
    assert job_count(db) == 2


def test_list_is_newest_first_paginated_and_filtered(client: Any, tenant: tuple[int, str]) -> None:
    h = auth(tenant[1])
    ids = [client.post("/v1/jobs", json=PAPER_B1, headers=h).json()["id"] for _ in range(7)]
    client.delete(f"/v1/jobs/{ids[3]}", headers=h)
    seen: list[str] = []
    cursor = None
    while True:
        params = {"limit": 3, **({"cursor": cursor} if cursor else {})}
        page = client.get("/v1/jobs", params=params, headers=h).json()
        seen += [j["id"] for j in page["items"]]
        cursor = page["next_cursor"]
        if cursor is None:
            break
    assert seen == sorted(ids, reverse=True)
    cancelled = client.get("/v1/jobs", params={"status": "cancelled"}, headers=h).json()
    assert [j["id"] for j in cancelled["items"]] == [ids[3]]
    problem(client.get("/v1/jobs", params={"status": "sleeping"}, headers=h), 422)
    problem(client.get("/v1/jobs", params={"limit": 0}, headers=h), 422)
    problem(client.get("/v1/jobs", params={"cursor": "%%%"}, headers=h), 422)


def test_cancel_twice_is_409(client: Any, tenant: tuple[int, str]) -> None:
    h = auth(tenant[1])
    job_id = client.post("/v1/jobs", json=PAPER_B1, headers=h).json()["id"]
    r = client.delete(f"/v1/jobs/{job_id}", headers=h)
    assert r.status_code == 200 and r.json()["status"] == "cancelled"
    problem(client.delete(f"/v1/jobs/{job_id}", headers=h), 409)
    problem(client.get(f"/v1/jobs/{job_id}/result", headers=h), 409)


def _finish_with_histories(db: Database, job_id: str) -> Histories:
    """Complete a job as a worker would, with two shots of made-up histories."""
    (c,) = queue.claim(db, worker_id="w", kinds=["simulation"], lease_seconds=30, max_attempts=3)
    assert c.job_id == job_id
    t = np.arange(5)
    h1 = Histories(0.0, 1e-6, {"bfd": t * 1e-3, "right_lung.pressure": t * 1e3})
    h1.channels["bfd"][2] = math.nan  # a missing sample survives storage
    h2 = Histories(0.0, 1e-6, {"bfd": t * 2e-3, "right_lung.pressure": t * 2e3})
    summary = {"bfd": {"peak_mm": 4.0}, "shots": [{}, {}]}
    assert queue.complete(db, c, kinds.Succeeded(summary=summary, histories=[h1, h2]))
    return h1


def test_result_and_histories_in_three_formats(
    client: Any, db: Database, tenant: tuple[int, str]
) -> None:
    h = auth(tenant[1])
    job_id = client.post("/v1/jobs", json=PAPER_B1, headers=h).json()["id"]
    stored = _finish_with_histories(db, job_id)
    assert client.get(f"/v1/jobs/{job_id}", headers=h).json()["status"] == "succeeded"
    assert client.get(f"/v1/jobs/{job_id}/result", headers=h).json()["bfd"]["peak_mm"] == 4.0

    j = client.get(f"/v1/jobs/{job_id}/histories", headers=h).json()
    assert list(j["channels"]) == ["bfd", "right_lung.pressure"]
    assert j["channels"]["bfd"]["unit"] == "m" and j["time_s"][1] == pytest.approx(1e-6)
    shot2 = client.get(f"/v1/jobs/{job_id}/histories?shot=2&channels=bfd", headers=h).json()
    assert list(shot2["channels"]) == ["bfd"] and shot2["channels"]["bfd"]["values"][1] == 2e-3

    csv = client.get(f"/v1/jobs/{job_id}/histories?format=csv", headers=h)
    assert csv.headers["content-type"].startswith("text/csv")
    lines = csv.text.splitlines()
    assert lines[0] == "time_s,bfd [m],right_lung.pressure [Pa]"
    assert len(lines) == 6 and lines[3].split(",")[1] == ""  # the NaN is an empty cell

    npz = client.get(f"/v1/jobs/{job_id}/histories?format=npz&channels=bfd", headers=h)
    arrays = np.load(io.BytesIO(npz.content))
    np.testing.assert_array_equal(arrays["bfd"], stored.channels["bfd"])
    np.testing.assert_allclose(arrays["time_s"], stored.t_s)

    problem(client.get(f"/v1/jobs/{job_id}/histories?shot=3", headers=h), 404)
    bad = problem(client.get(f"/v1/jobs/{job_id}/histories?channels=bfd,nope", headers=h), 422)
    assert "nope" in bad["detail"]
    problem(client.get(f"/v1/jobs/{job_id}/histories?format=xml", headers=h), 422)


def test_operations_routes(client: Any, tenant: tuple[int, str]) -> None:
    client.post("/v1/jobs", json=PAPER_B1, headers=auth(tenant[1]))
    assert client.get("/healthz").json() == {"status": "ok"}
    ready = client.get("/readyz")
    assert ready.status_code == 200 and ready.json()["status"] == "ready"
    text = client.get("/metrics").text
    assert 'babt_jobs{state="queued"} 1.0' in text
    assert "babt_queue_depth 1.0" in text
    assert 'babt_solve_seconds_bucket{le="+Inf"} 0.0' in text
    problem(client.get("/v1/nothing-here"), 404)
    problem(client.put("/v1/jobs", headers=auth(tenant[1])), 405)
    assert client.get("/openapi.json").status_code == 200
