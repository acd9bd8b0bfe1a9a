"""/metrics: open by default, behind an API key with BABT_METRICS_KEY_REQUIRED; the workers'
liveness and the jobs' retries from the database; this process's HTTP responses counted by
method and status code."""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from datetime import timedelta
from typing import Any

import pytest
import sqlalchemy as sa
from fastapi.testclient import TestClient
from prometheus_client.parser import text_string_to_metric_families
from svc_helpers import auth, problem

from service.app import create_app
from service.db import Database, utcnow
from service.engine import presence, queue
from service.engine.models import Job, WorkerPresence
from service.settings import Settings


@pytest.fixture
def make_client(db: Database, settings: Settings) -> Iterator[Any]:
    opened: list[TestClient] = []

    def make(**changes: Any) -> TestClient:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            c = TestClient(
                create_app(settings.model_copy(update=changes), db), raise_server_exceptions=False
            )
            c.__enter__()
        opened.append(c)
        return c

    yield make
    for c in opened:
        c.__exit__(None, None, None)


def samples(client: Any, name: str, **headers: str) -> dict[tuple[tuple[str, str], ...], float]:
    """The samples of metric ``name`` in a scrape, by their sorted labels."""
    r = client.get("/metrics", headers=headers)
    assert r.status_code == 200, r.text
    out = {}
    for family in text_string_to_metric_families(r.text):
        for s in family.samples:
            if s.name == name:
                out[tuple(sorted(s.labels.items()))] = s.value
    return out


def responses(client: Any, method: str, status: int) -> float:
    found = samples(client, "babt_http_responses_total")
    return found.get((("method", method), ("status", str(status))), 0.0)


def test_metrics_are_open_by_default(client: Any) -> None:
    r = client.get("/metrics")
    assert r.status_code == 200 and "babt_queue_depth" in r.text


def test_metrics_need_a_key_when_the_setting_says_so(
    make_client: Any, tenant: tuple[int, str]
) -> None:
    client = make_client(metrics_key_required=True, rate_limit_burst=1, rate_limit_per_s=0.01)
    body = problem(client.get("/metrics"), 401)
    assert body["type"] == "/problems/unauthorized"
    problem(client.get("/metrics", headers=auth("babt_not-a-key")), 401)
    for _ in range(3):  # a scrape takes no token of the key's rate limit
        r = client.get("/metrics", headers=auth(tenant[1]))
        assert r.status_code == 200 and "babt_queue_depth" in r.text
    assert client.get("/v1/jobs", headers=auth(tenant[1])).status_code == 200
    problem(client.get("/v1/jobs", headers=auth(tenant[1])), 429)
    assert client.get("/healthz").status_code == 200  # the other operations routes stay open


def test_http_responses_are_counted_by_method_and_status(
    make_client: Any, tenant: tuple[int, str]
) -> None:
    client = make_client(max_body_bytes=1000)
    app = client.app

    @app.get("/boom", include_in_schema=False)
    def boom() -> None:
        raise RuntimeError("unexpected")

    before = {
        k: responses(client, *k)
        for k in [("GET", 200), ("GET", 401), ("GET", 404), ("POST", 413), ("GET", 500)]
    }
    for _ in range(3):
        client.get("/healthz")
    for _ in range(2):
        client.get("/v1/jobs")  # no key
    client.get("/v1/nothing-here")
    problem(client.post("/v1/jobs", content=b"x" * 2000, headers=auth(tenant[1])), 413)
    assert client.get("/boom").status_code == 500
    r = client.request("BREW", "/healthz")
    after = {k: responses(client, *k) for k in before}
    # the scrapes before this one are GET 200s too
    assert after[("GET", 200)] - before[("GET", 200)] == 3 + len(before)
    assert after[("GET", 401)] - before[("GET", 401)] == 2
    assert after[("GET", 404)] - before[("GET", 404)] == 1
    assert after[("POST", 413)] - before[("POST", 413)] == 1
    assert after[("GET", 500)] - before[("GET", 500)] == 1
    assert responses(client, "other", r.status_code) == 1
    labels = {tuple(k for k, _ in key) for key in samples(client, "babt_http_responses_total")}
    assert labels == {("method", "status")}  # never the path


def test_worker_liveness(client: Any, db: Database) -> None:
    assert samples(client, "babt_worker_last_heartbeat_age_seconds") == {}
    assert samples(client, "babt_workers_alive") == {
        (("state", "warming_up"),): 0.0,
        (("state", "ready"),): 0.0,
    }
    presence.report(db, "w-ready", supervisor="s", state=presence.READY)
    presence.report(db, "w-warm", supervisor="s", state=presence.WARMING_UP)
    presence.report(db, "w-gone", supervisor="s", state=presence.READY)
    with db.write() as conn:  # the settings' lease is 1 s: 30 s old is a worker gone
        conn.execute(
            sa.update(WorkerPresence)
            .where(WorkerPresence.id == "w-gone")
            .values(heartbeat_at=utcnow() - timedelta(seconds=30))
        )
    assert samples(client, "babt_workers_alive") == {
        (("state", "warming_up"),): 1.0,
        (("state", "ready"),): 1.0,
    }
    assert samples(client, "babt_workers_stale") == {(): 1.0}
    (age,) = samples(client, "babt_worker_last_heartbeat_age_seconds").values()
    assert 0.0 <= age < 1.0
    with db.write() as conn:
        conn.execute(sa.update(WorkerPresence).values(heartbeat_at=utcnow() - timedelta(seconds=7)))
    (age,) = samples(client, "babt_worker_last_heartbeat_age_seconds").values()
    assert 7.0 <= age < 8.0
    assert samples(client, "babt_workers_stale") == {(): 3.0}


def test_job_retries(client: Any, db: Database, tenant: tuple[int, str]) -> None:
    runs = {  # status, attempts, retry_base
        "failed after three runs": ("failed", 3, 0),
        "running its second": ("running", 2, 0),
        "a continuation's first run": ("running", 4, 3),
        "queued again after one": ("queued", 1, 0),
        "never run": ("queued", 0, 0),
    }
    with db.write() as conn:
        for status, attempts, base in runs.values():
            job_id = queue.insert_job(conn, tenant_id=tenant[0], kind="test.sleep", payload={})
            conn.execute(
                sa.update(Job)
                .where(Job.id == job_id)
                .values(status=status, attempts=attempts, retry_base=base)
            )
    retries = samples(client, "babt_job_retries")
    retried = samples(client, "babt_jobs_retried")
    assert retries[(("state", "failed"),)] == 2.0
    assert retries[(("state", "running"),)] == 1.0
    assert retries[(("state", "queued"),)] == 0.0
    assert retried[(("state", "failed"),)] == 1.0
    assert retried[(("state", "running"),)] == 1.0
    assert sum(retried.values()) == 2.0
