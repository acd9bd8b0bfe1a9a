"""``/readyz`` and the workers' state: a host that started workers is ready once one of them
can claim (503 while they warm up), an API-only host stays ready and only reports them; each
worker process records its state in the database, across processes, on SQLite and PostgreSQL."""

from __future__ import annotations

from datetime import timedelta
from typing import Any

import sqlalchemy as sa
from svc_helpers import problem, wait_for

from service.db import Database, utcnow
from service.engine import presence
from service.engine.models import WorkerPresence


def _rows(db: Database) -> list[WorkerPresence]:
    with db.session() as s:
        return list(s.scalars(sa.select(WorkerPresence)))


def test_api_only_host_is_ready_without_workers(client: Any) -> None:
    r = client.get("/readyz")
    assert r.status_code == 200, r.text
    assert r.json()["status"] == "ready"
    assert r.json()["workers"] == {"state": "none", "ready": 0, "warming_up": 0, "started_here": 0}


def test_a_host_with_workers_is_ready_once_one_of_them_is(client: Any, db: Database) -> None:
    presence.report(db, "h:1:aa", supervisor="h:9:ss", state=presence.WARMING_UP)
    presence.report(db, "h:2:bb", supervisor="h:9:ss", state=presence.WARMING_UP)
    presence.report(db, "elsewhere:3:cc", supervisor="elsewhere:8:tt", state=presence.READY)

    # an API-only host: ready, with every live worker reported
    workers = client.get("/readyz").json()["workers"]
    assert workers == {"state": "ready", "ready": 1, "warming_up": 2, "started_here": 0}

    client.app.state.local_workers = ("h:9:ss", 2)  # as ``babt serve --workers 2`` sets it
    body = problem(client.get("/readyz"), 503)
    assert body["type"] == "/problems/workers-not-ready" and "warming up" in body["detail"]
    expected = {"state": "warming_up", "ready": 0, "warming_up": 2, "started_here": 2}
    assert body["workers"] == expected

    presence.report(db, "h:1:aa", supervisor="h:9:ss", state=presence.READY)
    r = client.get("/readyz")
    assert r.status_code == 200 and r.json()["workers"]["state"] == "ready"
    assert r.json()["workers"]["ready"] == 1 and r.json()["workers"]["warming_up"] == 1

    # a row not refreshed for a lease is a worker that is gone
    with db.write() as conn:
        conn.execute(
            sa.update(WorkerPresence).values(heartbeat_at=utcnow() - timedelta(seconds=60))
        )
    body = problem(client.get("/readyz"), 503)
    assert body["workers"]["state"] == "none" and "not started" in body["detail"]


def test_worker_processes_record_warming_up_then_ready(db: Database, start_workers: Any) -> None:
    workers = start_workers(
        2,
        BABT_KIND_MODULES="babt_test_kinds,babt_slow_import",
        BABT_TEST_IMPORT_SLEEP_S="4",
    )

    def states() -> list[str]:
        return sorted(r.state for r in _rows(db))

    wait_for(lambda: states() == ["warming_up", "warming_up"], 60, "two workers warming up")
    wait_for(lambda: states() == ["ready", "ready"], 60, "both workers ready")
    rows = _rows(db)
    assert {r.supervisor for r in rows} == {rows[0].supervisor}
    assert int(rows[0].supervisor.split(":")[1]) == workers.proc.pid
    with db.read() as conn:
        seen = presence.summary(conn, fresh_seconds=1.0, supervisor=rows[0].supervisor)
    assert seen == {"state": "ready", "ready": 2, "warming_up": 0}
    assert workers.stop(timeout=30) == 0
    assert _rows(db) == []  # a worker that stops removes its row
