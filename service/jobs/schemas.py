"""What /v1/jobs answers: a job's status and progress, and a page of jobs."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel

from ..db import iso_utc
from ..engine.models import WAITING, Job

Status = Literal["queued", "running", "succeeded", "failed", "cancelled"]
HistoryFormat = Literal["json", "csv", "npz"]


def spec_of(job: Job) -> dict[str, Any] | None:
    spec = (job.payload or {}).get("spec")
    return spec if isinstance(spec, dict) else None


def inputs_of(spec: dict[str, Any] | None) -> dict[str, Any] | None:
    """What tells one job's spec from another at a glance: the projectile preset and velocity,
    the armour and impact site presets, the effect names and the number of shots."""
    if spec is None:
        return None

    def part(key: str) -> dict[str, Any]:
        value = spec.get(key)
        return value if isinstance(value, dict) else {}

    projectile = part("projectile")
    shots = spec.get("shots")
    return {
        "projectile": projectile.get("preset"),
        "velocity_m_s": projectile.get("velocity_m_s"),
        "armor": part("armor").get("preset"),
        "impact_site": part("impact_site").get("preset"),
        "effects": [e.get("name") for e in spec.get("effects") or [] if isinstance(e, dict)],
        "shots": len(shots) if isinstance(shots, list) and shots else 1,
    }


class JobOut(BaseModel):
    id: str
    kind: str
    name: str | None
    inputs: dict[str, Any] | None
    status: Status
    progress: float
    stage: str | None
    created_at: str | None
    started_at: str | None
    finished_at: str | None
    attempts: int
    run: int
    error: dict[str, Any] | None
    spec_sha256: str | None
    parent_id: str | None

    @classmethod
    def of(cls, job: Job) -> JobOut:
        spec = spec_of(job)
        name = None if spec is None else spec.get("name")
        return cls(
            id=job.id,
            kind=job.kind,
            name=name if isinstance(name, str) else None,
            inputs=inputs_of(spec),
            # A parent waiting for its child jobs is still working, as the API sees it.
            status="running" if job.status == WAITING else job.status,  # type: ignore[arg-type]
            progress=job.progress,
            stage=job.stage,
            created_at=iso_utc(job.created_at),
            started_at=iso_utc(job.started_at),
            finished_at=iso_utc(job.finished_at),
            attempts=job.counted_attempts,
            run=job.run,
            error=job.error,
            spec_sha256=job.spec_sha256,
            parent_id=job.parent_id,
        )


class JobPage(BaseModel):
    items: list[JobOut]
    next_cursor: str | None
