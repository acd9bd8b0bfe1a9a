"""/v1/jobs: thin routes over ``jobs.service`` (sync defs: they run in the thread pool)."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Header, Query, Response
from fastapi.responses import JSONResponse, PlainTextResponse

from solver.spec import JobSpec

from ..auth import CurrentTenant
from ..deps import DatabaseDep, ReadSession
from ..engine import histories as hist_codec
from ..fields import INT32_MAX, PathId, QueryText
from ..pages import Limit
from ..problems import Problem
from . import service
from .result_csv import RESULT_FORMATS, summary_csv
from .schemas import HistoryFormat, JobOut, JobPage, Status

router = APIRouter(prefix="/v1/jobs", tags=["jobs"])


@router.post("", status_code=202, response_model=JobOut)
def submit_job(
    spec: JobSpec,
    tenant: CurrentTenant,
    db: DatabaseDep,
    response: Response,
    idempotency_key: Annotated[str | None, Header()] = None,
) -> JobOut:
    """Queue a simulation of the spec (SPEC.md); poll the ``Location`` for its status."""
    job, _created = service.submit_simulation(
        db, tenant_id=tenant.id, spec=spec, idempotency_key=idempotency_key
    )
    response.headers["Location"] = f"/v1/jobs/{job.id}"
    return JobOut.of(job)


@router.get("", response_model=JobPage)
def list_jobs(
    tenant: CurrentTenant,
    session: ReadSession,
    status: Status | None = None,
    name: QueryText = None,
    limit: Limit = 50,
    cursor: str | None = None,
) -> JobPage:
    """The tenant's jobs, newest first, of one ``status`` and spec ``name`` when given; pass
    ``next_cursor`` back as ``cursor`` for more."""
    jobs, next_cursor = service.list_jobs(
        session, tenant_id=tenant.id, status=status, limit=limit, cursor=cursor, name=name
    )
    return JobPage(items=[JobOut.of(j) for j in jobs], next_cursor=next_cursor)


@router.get("/{job_id}", response_model=JobOut)
def get_job(job_id: PathId, tenant: CurrentTenant, session: ReadSession) -> JobOut:
    return JobOut.of(service.get_job(session, tenant_id=tenant.id, job_id=job_id))


@router.delete("/{job_id}", response_model=JobOut)
def cancel_job(job_id: PathId, tenant: CurrentTenant, db: DatabaseDep) -> JobOut:
    """Cancel a queued or running job; a running one stops at its next heartbeat."""
    return JobOut.of(service.cancel_job(db, tenant_id=tenant.id, job_id=job_id))


@router.get("/{job_id}/result")
def get_result(
    job_id: PathId, tenant: CurrentTenant, session: ReadSession, format: QueryText = "json"
) -> Any:
    """The result of RESULT.md as JSON, or as one CSV row of its fields (a header of JSON
    pointers); 409 problem+json while the job has not succeeded, 406 for another format."""
    if format not in RESULT_FORMATS:
        raise Problem(
            406,
            f"format: '{format}' is not one of {', '.join(RESULT_FORMATS)}",
            slug="not-acceptable",
            errors=[{"field": "format", "message": f"one of {', '.join(RESULT_FORMATS)}"}],
        )
    result = service.get_result(session, tenant_id=tenant.id, job_id=job_id)
    if format == "csv":
        return PlainTextResponse(
            summary_csv(result),
            media_type="text/csv",
            headers={"Content-Disposition": f'attachment; filename="{job_id}.result.csv"'},
        )
    return JSONResponse(result)


@router.get("/{job_id}/histories")
def get_histories(
    job_id: PathId,
    tenant: CurrentTenant,
    session: ReadSession,
    channels: QueryText = None,
    format: HistoryFormat = "json",
    shot: Annotated[int, Query(ge=1, le=INT32_MAX)] = 1,
) -> Any:
    """Time histories of shot ``shot`` (SI units): JSON, the measurement CSV, or NumPy npz."""
    names = [c.strip() for c in channels.split(",") if c.strip()] if channels else None
    hist = service.get_histories(
        session, tenant_id=tenant.id, job_id=job_id, shot=shot, channels=names
    )
    if format == "csv":
        return PlainTextResponse(
            hist_codec.to_csv(hist),
            media_type="text/csv",
            headers={"Content-Disposition": f'attachment; filename="{job_id}.shot{shot}.csv"'},
        )
    if format == "npz":
        return Response(
            hist_codec.to_npz(hist),
            media_type="application/octet-stream",
            headers={"Content-Disposition": f'attachment; filename="{job_id}.shot{shot}.npz"'},
        )
    return JSONResponse({"shot": shot, **hist_codec.to_json(hist)})
