"""The queue's statements in-process: claim, lease take-over and fencing, retries, reaping,
cancel, child jobs and continuations, release on stop. Each runs on SQLite and PostgreSQL."""

from __future__ import annotations

from datetime import timedelta

import babt_test_kinds  # noqa: F401  (registers test.sleep and test.fanout)
import pytest
import sqlalchemy as sa

from service.db import Database, utcnow
from service.engine import kinds, queue, results
from service.engine.models import History, Job, Result
from service.engine.worker import Worker
from service.settings import Settings
from solver.errors import SolverError

KINDS = ["test.sleep", "test.fanout", "test.solver_error"]


def _solver_error(ctx: kinds.JobContext) -> kinds.Outcome:
    raise SolverError("nan", "a NaN appeared in the plate", t_us=12.5)


kinds.register("test.solver_error", _solver_error)


def submit(db: Database, tenant_id: int, kind: str = "test.sleep", **payload: object) -> str:
    with db.write() as conn:
        return queue.insert_job(conn, tenant_id=tenant_id, kind=kind, payload=dict(payload))


def job(db: Database, job_id: str) -> Job:
    with db.session() as s:
        return s.get_one(Job, job_id)


def claim(db: Database, worker: str, lease: float = 30.0) -> list[queue.Claim]:
    return queue.claim(db, worker_id=worker, kinds=KINDS, lease_seconds=lease, max_attempts=3)


def expire(db: Database, job_id: str) -> None:
    with db.write() as conn:
        conn.execute(
            sa.update(Job)
            .where(Job.id == job_id)
            .values(lease_until=utcnow() - timedelta(seconds=1))
        )


def count(db: Database, model: type) -> int:
    with db.session() as s:
        return s.scalar(sa.select(sa.func.count()).select_from(model)) or 0


def test_claim_takes_each_job_once(db: Database, tenant: tuple[int, str]) -> None:
    ids = [submit(db, tenant[0]) for _ in range(3)]
    a = claim(db, "A")
    b = claim(db, "B")
    c = claim(db, "C")
    assert [x.job_id for x in a + b + c] == ids  # oldest first, each to one worker
    assert claim(db, "D") == []
    assert all(x.attempts == 1 for x in a + b + c)


def test_taken_over_worker_cannot_write(db: Database, tenant: tuple[int, str]) -> None:
    job_id = submit(db, tenant[0])
    (old,) = claim(db, "A")
    assert claim(db, "B") == []  # the lease holds
    expire(db, job_id)
    (new,) = claim(db, "B")
    assert new.job_id == job_id and new.attempts == 2
    stale = kinds.Succeeded(summary={"who": "A"})
    assert not queue.heartbeat(db, old, lease_seconds=30, progress=0.5, stage="x")
    assert not queue.complete(db, old, stale)
    assert not queue.fail(db, old, error={"type": "x"})
    assert queue.retry_or_fail(db, old, error={"type": "x"}, max_attempts=3) is None
    assert not queue.release(db, old)
    assert count(db, Result) == 0
    assert job(db, job_id).status == "running" and job(db, job_id).worker_id == "B"
    assert queue.complete(db, new, kinds.Succeeded(summary={"who": "B"}))
    done = job(db, job_id)
    assert done.status == "succeeded" and done.attempts == 2
    assert results.result_summary(db, done.result_id) == {"who": "B"}
    assert count(db, Result) == 1


def test_transient_errors_are_retried_then_fail(
    db: Database, settings: Settings, tenant: tuple[int, str]
) -> None:
    job_id = submit(db, tenant[0], fail="transient")
    w = Worker(settings, db)
    for _ in range(settings.max_attempts):
        assert w.run_once()
    assert not w.run_once()
    j = job(db, job_id)
    assert j.status == "failed" and j.attempts == settings.max_attempts == 3
    assert j.error["reason"] == "RuntimeError" and "asked to fail" in j.error["message"]


@pytest.mark.parametrize(
    "kind, payload", [("test.sleep", {"fail": "permanent"}), ("test.solver_error", {})]
)
def test_deterministic_failures_fail_at_once(
    db: Database, settings: Settings, tenant: tuple[int, str], kind: str, payload: dict
) -> None:
    job_id = submit(db, tenant[0], kind, **payload)
    assert Worker(settings, db).run_once()
    j = job(db, job_id)
    assert j.status == "failed" and j.attempts == 1
    assert j.error["type"] == "solver_error"
    assert j.error["reason"] in ("test_failure", "nan")


def test_expired_lease_with_no_retries_left_is_reaped(
    db: Database, tenant: tuple[int, str]
) -> None:
    job_id = submit(db, tenant[0])
    for attempt in range(1, 4):
        (c,) = claim(db, f"W{attempt}")
        assert c.attempts == attempt
        expire(db, job_id)
    assert claim(db, "W4") == []
    assert queue.reap_expired(db, max_attempts=3) == 1
    j = job(db, job_id)
    assert j.status == "failed" and j.error["type"] == "lease_expired" and j.attempts == 3


def test_cancel_queued_and_running(db: Database, tenant: tuple[int, str]) -> None:
    queued = submit(db, tenant[0])
    running = submit(db, tenant[0])
    with db.write() as conn:
        assert queue.cancel(conn, queued)
    (c,) = claim(db, "A")
    assert c.job_id == running
    with db.write() as conn:
        assert queue.cancel(conn, running)
        assert not queue.cancel(conn, running)  # already ended
    assert job(db, queued).status == "cancelled" and job(db, running).status == "cancelled"
    # The worker learns it at its next heartbeat and can write nothing.
    assert not queue.heartbeat(db, c, lease_seconds=30, progress=0.1, stage="x")
    assert not queue.complete(db, c, kinds.Succeeded(summary={}))
    assert job(db, running).status == "cancelled"


def test_fanout_continues_on_one_worker(
    db: Database, settings: Settings, tenant: tuple[int, str]
) -> None:
    parent = submit(db, tenant[0], "test.fanout", n=4)
    w = Worker(settings, db)
    steps = 0
    while w.run_once():
        steps += 1
        assert steps < 20
    p = job(db, parent)
    assert p.status == "succeeded" and p.step == 1
    assert results.result_summary(db, p.result_id) == {"children": 4, "succeeded": 4, "sum": 6}
    assert steps == 1 + 4 + 1  # spawn, four children, continuation


def test_cancelled_child_lets_parent_continue_and_cancel_cascades(
    db: Database, settings: Settings, tenant: tuple[int, str]
) -> None:
    parent = submit(db, tenant[0], "test.fanout", n=2)
    w = Worker(settings, db)
    assert w.run_once()  # spawns
    assert job(db, parent).status == "waiting"
    first, second = (c["id"] for c in results.children_of(db, parent))
    with db.write() as conn:
        queue.cancel(conn, first)
    assert w.run_once()  # the other child
    assert job(db, parent).status == "queued"  # continuation queued
    assert w.run_once()
    assert results.result_summary(db, job(db, parent).result_id)["succeeded"] == 1

    other = submit(db, tenant[0], "test.fanout", n=3)
    assert w.run_once()
    with db.write() as conn:
        queue.cancel(conn, other)
    assert {c["status"] for c in results.children_of(db, other)} == {"cancelled"}
    assert not w.run_once()


def test_stop_releases_the_lease_without_spending_an_attempt(
    db: Database, settings: Settings, tenant: tuple[int, str]
) -> None:
    job_id = submit(db, tenant[0], seconds=5.0)
    w = Worker(settings.model_copy(update={"stop_grace_seconds": 0.0}), db)
    w.request_stop()
    (c,) = claim(db, w.worker_id)
    assert w.execute(c) == "released"
    j = job(db, job_id)
    assert j.status == "queued" and j.attempts == 1 and j.retry_base == 1
    assert count(db, History) == 0
