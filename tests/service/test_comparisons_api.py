"""POST/GET /v1/comparisons in-process, without workers: every bad request is a problem+json that
names the field and stores nothing; tenants see only their own measurements, runs and
comparisons; diagnose is refused clearly while the build has no diagnosis. SQLite and
PostgreSQL."""

from __future__ import annotations

import copy
import secrets
from typing import Any

import pytest
import sqlalchemy as sa
from svc_helpers import SHORT_SPEC, TINY_CSV, auth, problem

from service.comparisons import diagnosis
from service.comparisons.models import Comparison
from service.db import Database
from service.engine import queue
from service.engine.models import Job
from service.tenants.service import create_api_key

SHORT = SHORT_SPEC
CSV = TINY_CSV


def counts(db: Database) -> tuple[int, int]:
    with db.session() as s:
        return (
            s.scalar(sa.select(sa.func.count()).select_from(Comparison)) or 0,
            s.scalar(sa.select(sa.func.count()).select_from(Job)) or 0,
        )


@pytest.fixture
def measurement(client: Any, tenant: tuple[int, str]) -> str:
    r = client.post("/v1/measurements", files={"file": ("m.csv", CSV)}, headers=auth(tenant[1]))
    assert r.status_code == 201, r.text
    return r.json()["id"]


def test_a_comparison_is_queued_as_a_job(
    client: Any, tenant: tuple[int, str], measurement: str
) -> None:
    r = client.post(
        "/v1/comparisons",
        json={"measurement_id": measurement, "spec": SHORT},
        headers=auth(tenant[1]),
    )
    assert r.status_code == 202, r.text
    body = r.json()
    assert r.headers["location"] == f"/v1/comparisons/{body['id']}"
    assert body["status"] == "queued" and body["metrics"] is None and body["failures"] is None
    job = client.get(f"/v1/jobs/{body['job_id']}", headers=auth(tenant[1])).json()
    assert job["kind"] == "comparison" and job["status"] == "queued"
    got = client.get(r.headers["location"], headers=auth(tenant[1])).json()
    assert got["id"] == body["id"] and got["options"]["diagnose"] is False


@pytest.mark.parametrize(
    "change, status, field",
    [
        ({}, 422, "spec"),  # neither spec nor job_id
        ({"spec": SHORT, "job_id": "x"}, 422, "spec"),  # both
        ({"spec": {**SHORT, "colour": "red"}}, 422, "spec.colour"),
        ({"spec": {**SHORT, "solver": {"t_end_us": 10}}}, 422, "spec.solver.t_end_us"),
        ({"spec": SHORT, "channels": ["heart.pressure"]}, 422, "channels[0]"),
        ({"spec": SHORT, "channels": ["bfd", "bfd"]}, 422, "channels[1]"),
        ({"spec": SHORT, "windows": [[10, 60], [40, 20]]}, 422, "windows[1]"),
        ({"spec": SHORT, "windows": {"late": [90, 90]}}, 422, "windows.late"),
        ({"spec": SHORT, "candidates": ["gap"]}, 422, "candidates"),
        ({"spec": SHORT, "shot": 0}, 422, "shot"),
        ({"spec": SHORT, "job_id": None, "extra": 1}, 422, "extra"),
    ],
)
def test_bad_requests_name_the_field_and_store_nothing(
    client: Any,
    tenant: tuple[int, str],
    db: Database,
    measurement: str,
    change: dict,
    status: int,
    field: str,
) -> None:
    before = counts(db)
    r = client.post(
        "/v1/comparisons",
        json={"measurement_id": measurement, **change},
        headers=auth(tenant[1]),
    )
    body = problem(r, status)
    assert body["errors"][0]["field"] == field, body
    assert counts(db) == before


def test_diagnose_requests(
    client: Any, tenant: tuple[int, str], db: Database, measurement: str
) -> None:
    before = counts(db)

    def post(**extra: Any) -> Any:
        return client.post(
            "/v1/comparisons",
            json={"measurement_id": measurement, "spec": SHORT, "diagnose": True, **extra},
            headers=auth(tenant[1]),
        )

    if diagnosis.module() is None:
        body = problem(post(), 422)
        assert body["detail"] == "diagnose: diagnosis is not available in this build"
        assert body["errors"][0]["field"] == "diagnose"
        assert counts(db) == before
        return
    body = problem(post(candidates=["armor_body_gap", "no_such_effect"]), 422)
    assert body["errors"][0]["field"] == "candidates[1]"
    assert counts(db) == before
    r = post(candidates=["armor_body_gap"])
    assert r.status_code == 202, r.text
    assert r.json()["options"]["diagnose"] is True


def test_job_id_must_be_the_tenants_succeeded_simulation(
    client: Any, tenant: tuple[int, str], db: Database, measurement: str
) -> None:
    key = tenant[1]
    running = client.post("/v1/jobs", json=SHORT, headers=auth(key)).json()["id"]
    with db.write() as conn:
        inserted = queue.insert_job(conn, tenant_id=tenant[0], kind="test.sleep", payload={})
    other_kind = inserted if isinstance(inserted, str) else inserted.id
    before = counts(db)

    def post(job_id: str, key: str = key) -> Any:
        return client.post(
            "/v1/comparisons",
            json={"measurement_id": measurement, "job_id": job_id},
            headers=auth(key),
        )

    assert problem(post(running), 409)["job_status"] == "queued"
    assert problem(post(other_kind), 422)["errors"][0]["field"] == "job_id"
    assert problem(post("0190aaaa-0000-7000-8000-000000000000"), 404)
    with db.session(write=True) as s:
        _, other = create_api_key(s, tenant_name=f"other-{secrets.token_hex(3)}")
    # Another tenant sees neither the measurement nor the job.
    assert "measurement" in problem(post(running, other), 404)["detail"]
    assert counts(db) == before


def test_another_tenants_comparison_is_not_found(
    client: Any, tenant: tuple[int, str], db: Database, measurement: str
) -> None:
    r = client.post(
        "/v1/comparisons",
        json={"measurement_id": measurement, "spec": SHORT},
        headers=auth(tenant[1]),
    )
    location = r.headers["location"]
    with db.session(write=True) as s:
        _, other = create_api_key(s, tenant_name=f"other-{secrets.token_hex(3)}")
    problem(client.get(location, headers=auth(other)), 404)
    problem(client.get(f"{location}/plot.png", headers=auth(other)), 404)
    problem(client.get(f"{location}/plot.png", headers=auth(tenant[1])), 409)
    spec = copy.deepcopy(SHORT)
    r = client.post(
        "/v1/comparisons",
        json={"measurement_id": measurement, "spec": spec},
        headers=auth(other),
    )
    problem(r, 404)


def test_a_diagnosis_child_whose_model_blew_up_is_a_bad_point_not_a_failure() -> None:
    """A child simulation that failed with a SolverError (deterministic: the worker records
    ``{"type": "solver_error"}``) answers the diagnosis as ``SolveFailed``; a child that ended
    otherwise (cancelled, failed after its retries) stops the diagnosis, as before."""
    mod = diagnosis.module()
    if mod is None:
        pytest.skip("this build has no solver.validation.diagnosis.diagnose")
    blown = {
        "status": "failed",
        "error": {"type": "solver_error", "reason": "inverted_element",
                  "message": "inverted_element: tissue element 1 (muscle) failed at t = 9.00 us"},
    }  # fmt: skip
    answer = diagnosis.failed_answer(mod, blown)
    assert isinstance(answer, mod.SolveFailed)
    assert answer.reason.startswith("inverted_element: tissue element 1")
    crashed = {"status": "failed", "error": {"type": "error", "reason": "OSError", "message": "x"}}
    assert diagnosis.failed_answer(mod, crashed) is None
    assert diagnosis.failed_answer(mod, {"status": "cancelled", "error": None}) is None
