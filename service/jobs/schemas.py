"""What /v1/jobs answers: a job's status and progress, and a page of jobs."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel

from ..db import iso_utc
from ..engine.models import WAITING, Job

Status = Literal["queued", "running", "succeeded", "failed", "cancelled"]
HistoryFormat = Literal["json", "csv", "npz"]


class JobOut(BaseModel):
    id: str
    kind: str
    status: Status
    progress: float
    stage: str | None
    created_at: str | None
    started_at: str | None
    finished_at: str | None
    attempts: int
    error: dict[str, Any] | None
    spec_sha256: str | None
    parent_id: str | None

    @classmethod
    def of(cls, job: Job) -> JobOut:
        return cls(
            id=job.id,
            kind=job.kind,
            # A parent waiting for its child jobs is still working, as the API sees it.
            status="running" if job.status == WAITING else job.status,  # type: ignore[arg-type]
            progress=job.progress,
            stage=job.stage,
            created_at=iso_utc(job.created_at),
            started_at=iso_utc(job.started_at),
            finished_at=iso_utc(job.finished_at),
            attempts=job.attempts,
            error=job.error,
            spec_sha256=job.spec_sha256,
            parent_id=job.parent_id,
        )


class JobPage(BaseModel):
    items: list[JobOut]
    next_cursor: str | None
