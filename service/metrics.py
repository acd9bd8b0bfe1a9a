"""Prometheus metrics: the shared record read at scrape time, and this process's responses.

Workers are other processes (often other hosts), so their numbers come from the record they
all share, read at each scrape: jobs by state, queue depth (claimable jobs), retries, the
solve-time histogram of results, and the workers' liveness from the ``workers`` table. HTTP
responses are counted by this API process (``ResponseCounter``), by method and status code
only (never the path, so the number of series stays bounded).
"""

from __future__ import annotations

from collections.abc import Iterator
from datetime import timedelta

import sqlalchemy as sa
from prometheus_client import Counter
from prometheus_client.core import GaugeMetricFamily, HistogramMetricFamily, Metric
from prometheus_client.registry import Collector, CollectorRegistry
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from .db import Database, utcnow
from .engine.models import QUEUED, RUNNING, STATUSES, Job, Result, WorkerPresence
from .engine.presence import READY, WARMING_UP

SOLVE_BUCKETS_S = (0.1, 0.5, 1.0, 2.0, 5.0, 10.0, 30.0, 60.0, 120.0, 300.0, 600.0)


class DatabaseCollector(Collector):
    def __init__(self, db: Database) -> None:
        self.db = db

    def collect(self) -> Iterator[Metric]:
        with self.db.read() as conn:
            by_state = dict(
                conn.execute(sa.select(Job.status, sa.func.count()).group_by(Job.status)).all()
            )
            bucket_cols = [
                sa.func.coalesce(sa.func.sum(sa.case((Result.wall_s <= b, 1), else_=0)), 0)
                for b in SOLVE_BUCKETS_S
            ]
            row = conn.execute(
                sa.select(
                    sa.func.count(), sa.func.coalesce(sa.func.sum(Result.wall_s), 0.0), *bucket_cols
                )
            ).one()
            counted = Job.attempts - Job.retry_base
            retried = {
                state: (int(jobs), int(retries or 0))
                for state, jobs, retries in conn.execute(
                    sa.select(Job.status, sa.func.count(), sa.func.sum(counted - 1))
                    .where(counted > 1)
                    .group_by(Job.status)
                ).all()
            }
            # one row per worker process: few enough to read whole
            beats = conn.execute(sa.select(WorkerPresence.state, WorkerPresence.heartbeat_at)).all()
        now = utcnow()
        fresh = now - timedelta(seconds=self.db.settings.lease_seconds)
        jobs = GaugeMetricFamily("babt_jobs", "Jobs by state", labels=["state"])
        for state in STATUSES:
            jobs.add_metric([state], by_state.get(state, 0))
        yield jobs
        yield GaugeMetricFamily(
            "babt_queue_depth", "Jobs queued and not yet claimed", value=by_state.get(QUEUED, 0)
        )
        yield GaugeMetricFamily(
            "babt_jobs_running", "Jobs held by a worker", value=by_state.get(RUNNING, 0)
        )
        count, total = int(row[0]), float(row[1])
        buckets = [(str(b), int(n)) for b, n in zip(SOLVE_BUCKETS_S, row[2:], strict=True)]
        buckets.append(("+Inf", count))
        yield HistogramMetricFamily(
            "babt_solve_seconds",
            "Wall time of each stored result's solve",
            buckets=buckets,
            sum_value=total,
        )
        jobs_retried = GaugeMetricFamily(
            "babt_jobs_retried",
            "Jobs whose current step has run more than once (counted attempts > 1)",
            labels=["state"],
        )
        retries = GaugeMetricFamily(
            "babt_job_retries",
            "Counted attempts beyond the first of each job's current step (BABT_MAX_ATTEMPTS)",
            labels=["state"],
        )
        for state in STATUSES:
            n_jobs, n_retries = retried.get(state, (0, 0))
            jobs_retried.add_metric([state], n_jobs)
            retries.add_metric([state], n_retries)
        yield jobs_retried
        yield retries
        alive = GaugeMetricFamily(
            "babt_workers_alive",
            "Worker processes whose heartbeat is younger than a lease, by state",
            labels=["state"],
        )
        for state in (WARMING_UP, READY):
            alive.add_metric([state], sum(1 for s, at in beats if s == state and at >= fresh))
        yield alive
        yield GaugeMetricFamily(
            "babt_workers_stale",
            "Worker rows not refreshed for a lease (a worker gone without removing its row)",
            value=sum(1 for _, at in beats if at < fresh),
        )
        age = GaugeMetricFamily(
            "babt_worker_last_heartbeat_age_seconds",
            "Seconds since the newest heartbeat of any worker (no sample: no worker row)",
        )
        if beats:
            newest = max(at for _, at in beats)
            age.add_metric([], max((now - newest).total_seconds(), 0.0))
        yield age


METHODS = frozenset({"GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS"})
"""HTTP methods counted by name; any other is counted as ``other``."""


def http_responses(registry: CollectorRegistry) -> Counter:
    """The counter behind ``babt_http_responses_total{method, status}`` in ``registry``."""
    return Counter(
        "babt_http_responses",
        "HTTP responses of this API process by method and status code",
        ["method", "status"],
        registry=registry,
    )


class ResponseCounter:
    """Pure ASGI middleware: counts each response by method and status code; a request that
    raised before a response started is counted as the 500 it becomes."""

    def __init__(self, app: ASGIApp, *, counter: Counter) -> None:
        self.app = app
        self.counter = counter

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        method = scope["method"] if scope["method"] in METHODS else "other"
        status: int | None = None

        async def counting_send(message: Message) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = int(message["status"])
            await send(message)

        try:
            await self.app(scope, receive, counting_send)
        except Exception:
            if status is None:
                status = 500
            raise
        finally:
            if status is not None:  # none: the client went away before an answer
                self.counter.labels(method, str(status)).inc()
