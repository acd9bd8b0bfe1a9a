"""Prometheus metrics read from the database at scrape time.

Workers are other processes (often other hosts), so the numbers come from the record they all
share: jobs by state, queue depth (claimable jobs), and the solve-time histogram of results.
"""

from __future__ import annotations

from collections.abc import Iterator

import sqlalchemy as sa
from prometheus_client.core import GaugeMetricFamily, HistogramMetricFamily, Metric
from prometheus_client.registry import Collector

from .db import Database
from .engine.models import QUEUED, RUNNING, STATUSES, Job, Result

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
