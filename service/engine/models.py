"""Tables: jobs (the queue), results (shared by jobs with the same cache key) and histories.

A job's ``attempts`` column counts its claims (runs) and is the fencing token of every write a
worker makes; ``retry_base`` is the value of ``attempts`` at which the current step's retry
budget started (a continuation step or a released lease gets a fresh budget without rewinding
the token). Two numbers follow, each counted one way: ``counted_attempts``, the runs of the
current step counted against ``BABT_MAX_ATTEMPTS`` (a run that failed, crashed or lost its lease
counts; one given back by a stopping worker does not), never above that maximum; and ``run``,
the number of the run that ``progress`` and ``stage`` belong to (every claim, a given-back one
too; progress starts again at 0 on each run).
Histories are binary blobs, one row per (result, shot, channel).
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

import sqlalchemy as sa
from sqlalchemy.orm import Mapped, mapped_column

from ..db import Base, utcnow

QUEUED = "queued"
RUNNING = "running"
WAITING = "waiting"  # a parent waiting for its child jobs; shown as "running"
SUCCEEDED = "succeeded"
FAILED = "failed"
CANCELLED = "cancelled"
TERMINAL = (SUCCEEDED, FAILED, CANCELLED)
ACTIVE = (QUEUED, RUNNING, WAITING)
STATUSES = (QUEUED, RUNNING, WAITING, SUCCEEDED, FAILED, CANCELLED)


class Result(Base):
    __tablename__ = "results"

    id: Mapped[int] = mapped_column(primary_key=True)
    kind: Mapped[str] = mapped_column(sa.String(32))
    summary: Mapped[dict[str, Any]] = mapped_column(sa.JSON)
    cache_key: Mapped[str | None] = mapped_column(sa.String(64), index=True, default=None)
    spec_sha256: Mapped[str | None] = mapped_column(sa.String(64), default=None)
    solver_version: Mapped[str | None] = mapped_column(sa.String(64), default=None)
    plugin_versions: Mapped[dict[str, Any]] = mapped_column(sa.JSON, default=dict)
    wall_s: Mapped[float] = mapped_column(default=0.0)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


class Job(Base):
    __tablename__ = "jobs"
    __table_args__ = (
        sa.UniqueConstraint("tenant_id", "idempotency_key"),
        sa.Index("ix_jobs_status_id", "status", "id"),
        sa.Index("ix_jobs_tenant_id_id", "tenant_id", "id"),
    )

    id: Mapped[str] = mapped_column(sa.String(36), primary_key=True)
    tenant_id: Mapped[int] = mapped_column(sa.ForeignKey("tenants.id"))
    kind: Mapped[str] = mapped_column(sa.String(32))
    status: Mapped[str] = mapped_column(sa.String(16), default=QUEUED)
    payload: Mapped[dict[str, Any]] = mapped_column(sa.JSON)
    spec_sha256: Mapped[str | None] = mapped_column(sa.String(64), default=None)
    idempotency_key: Mapped[str | None] = mapped_column(sa.String(200), default=None)
    request_sha256: Mapped[str | None] = mapped_column(sa.String(64), default=None)
    parent_id: Mapped[str | None] = mapped_column(
        sa.ForeignKey("jobs.id"), index=True, default=None
    )
    step: Mapped[int] = mapped_column(default=0)
    pending_children: Mapped[int] = mapped_column(default=0)
    attempts: Mapped[int] = mapped_column(default=0)
    retry_base: Mapped[int] = mapped_column(default=0)
    worker_id: Mapped[str | None] = mapped_column(sa.String(120), default=None)
    lease_until: Mapped[datetime | None] = mapped_column(default=None)
    progress: Mapped[float] = mapped_column(default=0.0)
    stage: Mapped[str | None] = mapped_column(sa.String(120), default=None)
    error: Mapped[dict[str, Any] | None] = mapped_column(sa.JSON, default=None)
    result_id: Mapped[int | None] = mapped_column(sa.ForeignKey("results.id"), default=None)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    started_at: Mapped[datetime | None] = mapped_column(default=None)
    finished_at: Mapped[datetime | None] = mapped_column(default=None)

    @property
    def counted_attempts(self) -> int:
        """Runs of the current step counted against the maximum (0 before the first)."""
        return max(self.attempts - self.retry_base, 0)

    @property
    def run(self) -> int:
        """The number of the run that ``progress`` belongs to (0 before the first claim)."""
        return self.attempts


class History(Base):
    __tablename__ = "histories"
    __table_args__ = (sa.UniqueConstraint("result_id", "shot", "channel"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    result_id: Mapped[int] = mapped_column(sa.ForeignKey("results.id", ondelete="CASCADE"))
    shot: Mapped[int]
    channel: Mapped[str] = mapped_column(sa.String(80))
    dtype: Mapped[str] = mapped_column(sa.String(8))
    length: Mapped[int]
    t0_s: Mapped[float]
    dt_s: Mapped[float]
    unit: Mapped[str] = mapped_column(sa.String(16))
    sha256: Mapped[str] = mapped_column(sa.String(64))
    data: Mapped[bytes] = mapped_column(sa.LargeBinary)


class WorkerPresence(Base):
    """One worker process as ``/readyz`` sees it: its state, refreshed while it lives.

    ``supervisor`` names the ``babt serve``/``babt worker`` process that started it; a row whose
    ``heartbeat_at`` is older than a lease belongs to a worker that is gone and is ignored.
    """

    __tablename__ = "workers"

    id: Mapped[str] = mapped_column(sa.String(120), primary_key=True)
    supervisor: Mapped[str] = mapped_column(sa.String(120), index=True)
    state: Mapped[str] = mapped_column(sa.String(16))
    started_at: Mapped[datetime] = mapped_column(default=utcnow)
    heartbeat_at: Mapped[datetime] = mapped_column(default=utcnow)
