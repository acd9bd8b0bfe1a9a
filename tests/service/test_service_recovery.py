"""Recovery and attempt counting: the supervisor gives a killed worker's job back at once, fenced
against anything the dead worker could still write; a run given back by a stopping worker is not
counted against the maximum; progress is that of the run it names."""

from __future__ import annotations

import os
import signal
from pathlib import Path
from typing import Any

import babt_test_kinds  # noqa: F401  (registers test.sleep)
from svc_helpers import wait_for
from test_service_queue import claim, job, submit

from service.db import Database
from service.engine import queue
from service.engine.outcomes import Succeeded


def test_abandon_requeues_at_once_and_fences_the_dead_worker(
    db: Database, tenant: tuple[int, str]
) -> None:
    job_id = submit(db, tenant[0], seconds=1.0)
    (old,) = claim(db, "host:1:aa", lease=600.0)
    assert queue.heartbeat(db, old, lease_seconds=600.0, progress=0.443, stage="solving")
    assert queue.abandon(db, "host:1:aa", max_attempts=3, reason="killed (SIGKILL)") == 1
    j = job(db, job_id)
    assert j.status == "queued" and j.worker_id is None and j.lease_until is None
    assert j.error is not None and j.error["type"] == "worker_died"
    assert j.counted_attempts == 1  # the dead run counts, as an expired lease would
    # whatever the dead worker still sends changes nothing, before and after a new claim
    assert not queue.heartbeat(db, old, lease_seconds=600.0, progress=0.9, stage="x")
    (new,) = claim(db, "host:2:bb", lease=600.0)
    assert new.attempts == 2
    assert not queue.complete(db, old, Succeeded(summary={"late": True}))
    assert queue.abandon(db, "host:1:aa", max_attempts=3, reason="again") == 0
    j = job(db, job_id)
    assert j.status == "running" and j.worker_id == "host:2:bb" and j.progress == 0.0
    assert j.run == 2 and j.counted_attempts == 2
    assert queue.complete(db, new, Succeeded(summary={"ok": True}))
    assert job(db, job_id).status == "succeeded"


def test_abandon_fails_a_job_with_no_attempts_left(db: Database, tenant: tuple[int, str]) -> None:
    job_id = submit(db, tenant[0], seconds=1.0)
    for n in range(1, 4):
        (c,) = claim(db, f"host:{n}:aa")
        assert queue.abandon(db, c.worker_id, max_attempts=3, reason="killed") == 1
    j = job(db, job_id)
    assert j.status == "failed" and j.error is not None and j.error["type"] == "worker_died"
    assert j.counted_attempts == 3 and j.finished_at is not None
    assert claim(db, "host:9:aa") == []


def test_graceful_stops_do_not_count_and_progress_names_its_run(
    db: Database, tenant: tuple[int, str]
) -> None:
    job_id = submit(db, tenant[0], seconds=1.0)
    for n in range(1, 4):  # three stops, each after some progress
        (c,) = claim(db, f"w{n}")
        assert queue.heartbeat(db, c, lease_seconds=30.0, progress=0.443, stage="solving")
        assert queue.release(db, c)
        j = job(db, job_id)
        assert j.status == "queued" and j.counted_attempts == 0 and j.run == n
    (c,) = claim(db, "w4")
    j = job(db, job_id)
    assert (j.run, j.counted_attempts, j.progress) == (4, 1, 0.0)  # a new run starts at 0
    assert queue.heartbeat(db, c, lease_seconds=30.0, progress=0.111, stage="solving")
    assert queue.complete(db, c, Succeeded(summary={}))
    j = job(db, job_id)
    assert j.status == "succeeded" and j.counted_attempts == 1 <= 3 and j.run == 4


def test_supervisor_gives_a_killed_workers_job_back_before_its_lease_ends(
    db: Database, tenant: tuple[int, str], start_workers: Any, tmp_path: Path
) -> None:
    job_id = submit(db, tenant[0], seconds=2.0, log=str(tmp_path / "runs.jsonl"))
    # one worker and a lease far longer than the test: only the supervisor can free the job
    start_workers(1, BABT_LEASE_SECONDS="600", BABT_HEARTBEAT_SECONDS="0.2")
    first = wait_for(
        lambda: job(db, job_id).worker_id if job(db, job_id).status == "running" else None,
        60,
        "the job to start",
    )
    os.kill(int(first.split(":")[1]), signal.SIGKILL)
    wait_for(lambda: job(db, job_id).status == "succeeded", 90, "the restarted worker to run it")
    j = job(db, job_id)
    assert j.worker_id != first and j.run == 2 and j.counted_attempts == 2
