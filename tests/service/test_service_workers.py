"""Worker processes (``babt worker``) against the queue: exactly-once completion, kill -9 and
lease take-over, a job longer than many leases, cancel while running, SIGTERM, continuations.
Short leases (1 s) and heartbeats (0.2 s) keep them quick. SQLite and PostgreSQL."""

from __future__ import annotations

import json
import os
import signal
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

import pytest
import sqlalchemy as sa
from svc_helpers import auth, wait_for

from service.db import Database
from service.engine import queue, results
from service.engine.models import Job, Result

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]


def submit(db: Database, tenant_id: int, kind: str = "test.sleep", **payload: object) -> str:
    with db.write() as conn:
        return queue.insert_job(conn, tenant_id=tenant_id, kind=kind, payload=dict(payload))


def job(db: Database, job_id: str) -> Job:
    with db.session() as s:
        return s.get_one(Job, job_id)


def events(log: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in log.read_text().splitlines()] if log.exists() else []


def statuses(db: Database) -> Counter[str]:
    with db.session() as s:
        return Counter(s.scalars(sa.select(Job.status)))


def test_200_jobs_on_4_processes_finish_exactly_once(
    db: Database, tenant: tuple[int, str], start_workers: Any, tmp_path: Path
) -> None:
    log = tmp_path / "runs.jsonl"
    ids = [submit(db, tenant[0], seconds=0.01, log=str(log)) for _ in range(200)]
    workers = start_workers(4)
    wait_for(lambda: statuses(db)["succeeded"] == 200, 120, "200 jobs to succeed")
    assert workers.stop() == 0
    with db.session() as s:
        rows = s.execute(sa.select(Job.id, Job.attempts, Job.worker_id, Job.result_id)).all()
        results = s.scalar(sa.select(sa.func.count()).select_from(Result))
    assert sorted(r.id for r in rows) == sorted(ids)
    assert all(r.attempts == 1 for r in rows)
    assert len({r.result_id for r in rows}) == 200 == results
    assert len({r.worker_id.rsplit(":", 2)[1] for r in rows}) > 1  # the work was shared
    runs: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for e in events(log):
        runs[e["job"]].append(e)
    assert set(runs) == set(ids)
    for job_id, evs in runs.items():
        assert [e["event"] for e in evs] == ["start", "end"], job_id  # run once, never twice


def test_kill_9_mid_job_is_retried_by_another_worker(
    db: Database, tenant: tuple[int, str], start_workers: Any, tmp_path: Path
) -> None:
    log = tmp_path / "runs.jsonl"
    job_id = submit(db, tenant[0], seconds=2.0, log=str(log))
    start_workers(2)
    first = wait_for(
        lambda: job(db, job_id).worker_id if job(db, job_id).status == "running" else None,
        60,
        "the job to start",
    )
    wait_for(lambda: events(log), 10, "the handler to start")
    victim = int(first.split(":")[1])
    os.kill(victim, signal.SIGKILL)
    wait_for(lambda: job(db, job_id).status == "succeeded", 60, "the retry to succeed")
    j = job(db, job_id)
    assert j.attempts == 2
    assert j.worker_id != first
    starts = [e for e in events(log) if e["event"] == "start"]
    assert [e["attempt"] for e in starts] == [1, 2]
    assert starts[0]["pid"] == victim != starts[1]["pid"]
    assert results.result_summary(db, j.result_id)["attempt"] == 2


def test_job_longer_than_many_leases_keeps_its_lease(
    db: Database, tenant: tuple[int, str], start_workers: Any, tmp_path: Path
) -> None:
    log = tmp_path / "runs.jsonl"
    job_id = submit(db, tenant[0], seconds=5.0, log=str(log))  # five 1-s leases
    start_workers(2)
    wait_for(lambda: job(db, job_id).status == "running", 60, "the job to start")
    seen_progress = wait_for(lambda: job(db, job_id).progress > 0.2, 10, "progress")
    assert seen_progress
    wait_for(lambda: job(db, job_id).status == "succeeded", 60, "the job to succeed")
    assert job(db, job_id).attempts == 1
    assert [e["event"] for e in events(log)] == ["start", "end"]


def test_cancel_a_running_job_over_http(
    db: Database,
    tenant: tuple[int, str],
    client: Any,
    start_workers: Any,
    tmp_path: Path,
) -> None:
    log = tmp_path / "runs.jsonl"
    job_id = submit(db, tenant[0], seconds=30.0, log=str(log))
    start_workers(1)
    wait_for(lambda: job(db, job_id).status == "running", 60, "the job to start")
    r = client.delete(f"/v1/jobs/{job_id}", headers=auth(tenant[1]))
    assert r.status_code == 200 and r.json()["status"] == "cancelled"
    wait_for(lambda: any(e["event"] == "stopped" for e in events(log)), 10, "the solve to stop")
    # The worker is free again and the cancelled job stays cancelled.
    nxt = submit(db, tenant[0], seconds=0.0)
    wait_for(lambda: job(db, nxt).status == "succeeded", 30, "the next job")
    assert job(db, job_id).status == "cancelled" and job(db, job_id).result_id is None


def test_sigterm_releases_a_long_job_and_exits(
    db: Database, tenant: tuple[int, str], start_workers: Any, tmp_path: Path
) -> None:
    job_id = submit(db, tenant[0], seconds=30.0)
    workers = start_workers(1, BABT_STOP_GRACE_SECONDS="0.3")
    wait_for(lambda: job(db, job_id).status == "running", 60, "the job to start")
    assert workers.stop(timeout=20) == 0
    j = job(db, job_id)
    assert j.status == "queued" and j.attempts == 1 and j.retry_base == 1 and j.worker_id is None


def test_sigterm_lets_a_short_job_finish(
    db: Database, tenant: tuple[int, str], start_workers: Any
) -> None:
    job_id = submit(db, tenant[0], seconds=1.0)
    workers = start_workers(1, BABT_STOP_GRACE_SECONDS="10")
    wait_for(lambda: job(db, job_id).status == "running", 60, "the job to start")
    assert workers.stop(timeout=20) == 0
    assert job(db, job_id).status == "succeeded"


def test_continuations_never_block_a_single_worker(
    db: Database, tenant: tuple[int, str], start_workers: Any
) -> None:
    parents = [submit(db, tenant[0], "test.fanout", n=3) for _ in range(3)]
    start_workers(1)
    wait_for(lambda: all(job(db, p).status == "succeeded" for p in parents), 60, "three fan-outs")
    for p in parents:
        assert results.result_summary(db, job(db, p).result_id) == {
            "children": 3,
            "succeeded": 3,
            "sum": 3,
        }


def test_workers_stop_when_their_supervisor_is_killed(
    db: Database, tenant: tuple[int, str], start_workers: Any
) -> None:
    job_id = submit(db, tenant[0], seconds=30.0)
    workers = start_workers(1, BABT_STOP_GRACE_SECONDS="0.3")
    wait_for(lambda: job(db, job_id).status == "running", 60, "the job to start")
    child = int(job(db, job_id).worker_id.split(":")[1])
    workers.proc.kill()
    workers.proc.wait(10)

    def gone() -> bool:
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            return True
        return False

    wait_for(gone, 20, "the orphaned worker to exit")
    assert job(db, job_id).status == "queued"  # its lease was released, not left to expire
