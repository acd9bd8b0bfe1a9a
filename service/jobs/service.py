"""Job logic behind the routes: submit (idempotent), read, list, cancel, result, histories.

Every lookup is scoped to the tenant: another tenant's job id is simply not found (404).
"""

from __future__ import annotations

import hashlib
from typing import Any

import rfc8785
import sqlalchemy as sa
from sqlalchemy.orm import Session

from solver.result import Histories
from solver.spec import JobSpec, spec_sha256

from .. import idempotency, pages
from ..db import Database
from ..engine import histories as hist_codec
from ..engine import queue
from ..engine.models import SUCCEEDED, WAITING, History, Job, Result
from ..engine.simulation import KIND as SIMULATION
from ..problems import Problem
from .schemas import JobOut


def submit_simulation(
    db: Database, *, tenant_id: int, spec: JobSpec, idempotency_key: str | None
) -> tuple[Job, bool]:
    """Queue a simulation of ``spec``; returns the job and whether it is new.

    With an ``Idempotency-Key`` already used by this tenant: the same body gives back the same
    job, another body is a 422.
    """
    body = spec.model_dump(mode="json", exclude_unset=True)
    request_sha = hashlib.sha256(rfc8785.dumps(body)).hexdigest()
    if idempotency_key is not None:
        idempotency.check_key(idempotency_key)
        existing = _replay(db, tenant_id, idempotency_key, request_sha)
        if existing is not None:
            return existing, False
    digest = spec_sha256(spec)
    try:
        with db.write() as conn:
            job = queue.insert_job_row(
                conn,
                tenant_id=tenant_id,
                kind=SIMULATION,
                payload={"spec": body},
                spec_sha256=digest,
                idempotency_key=idempotency_key,
                request_sha256=request_sha if idempotency_key else None,
            )
    except sa.exc.IntegrityError:
        # Another request with the same key won the race: answer as its replay.
        existing = _replay(db, tenant_id, idempotency_key or "", request_sha)
        if existing is None:
            raise
        return existing, False
    return job, True


def _replay(db: Database, tenant_id: int, key: str, request_sha: str) -> Job | None:
    with db.session() as session:
        job = session.scalar(
            sa.select(Job).where(Job.tenant_id == tenant_id, Job.idempotency_key == key)
        )
    if job is not None and job.request_sha256 != request_sha:
        raise Problem(
            422,
            "this Idempotency-Key was used with another body",
            slug="idempotency-key-reused",
        )
    return job


def get_job(session: Session, *, tenant_id: int, job_id: str) -> Job:
    job = session.scalar(sa.select(Job).where(Job.id == job_id, Job.tenant_id == tenant_id))
    if job is None:
        raise Problem(404, f"no job {job_id}", slug="not-found")
    return job


def list_jobs(
    session: Session,
    *,
    tenant_id: int,
    status: str | None,
    limit: int,
    cursor: str | None,
    name: str | None = None,
) -> tuple[list[Job], str | None]:
    """The tenant's jobs, newest first, of one status and spec ``name`` when given; the cursor
    is opaque (the last id seen)."""
    query = sa.select(Job).where(Job.tenant_id == tenant_id)
    if name is not None:
        query = query.where(Job.payload["spec"]["name"].as_string() == name)
    if status == "running":
        query = query.where(Job.status.in_(["running", WAITING]))
    elif status is not None:
        query = query.where(Job.status == status)
    return pages.page(session, query, Job.id, limit=limit, cursor=cursor)


def cancel_job(db: Database, *, tenant_id: int, job_id: str) -> Job:
    """Cancel a queued or running job (and its child jobs); 409 when it has already ended."""
    with db.write() as conn:
        owned = conn.execute(
            sa.select(Job.id).where(Job.id == job_id, Job.tenant_id == tenant_id)
        ).first()
        if owned is None:
            raise Problem(404, f"no job {job_id}", slug="not-found")
        if not queue.cancel(conn, job_id):
            status = conn.execute(sa.select(Job.status).where(Job.id == job_id)).scalar_one()
            raise Problem(409, f"job {job_id} has already ended ({status})", slug="job-ended")
    with db.session() as session:
        return session.get_one(Job, job_id)


def _result_id(job: Job) -> int:
    if job.status != SUCCEEDED or job.result_id is None:
        shown = "running" if job.status == WAITING else job.status
        raise Problem(
            409,
            f"job {job.id} is {shown}; its result exists once it has succeeded",
            slug="result-not-ready",
            job_status=shown,
        )
    return job.result_id


def get_result(session: Session, *, tenant_id: int, job_id: str) -> dict[str, Any]:
    """The result JSON of a succeeded job (RESULT.md); 409 while it has not succeeded."""
    job = get_job(session, tenant_id=tenant_id, job_id=job_id)
    summary = session.get_one(Result, _result_id(job)).summary
    # a stored result may answer several jobs (reuse): the job's own name is added on reading
    out = JobOut.of(job)
    return {**summary, "job": {"id": job.id, "name": out.name, "inputs": out.inputs}}


def get_histories(
    session: Session,
    *,
    tenant_id: int,
    job_id: str,
    shot: int,
    channels: list[str] | None,
) -> Histories:
    """One shot's histories, all channels or the named ones."""
    result_id = _result_id(get_job(session, tenant_id=tenant_id, job_id=job_id))
    stored = session.execute(
        sa.select(History.shot, History.channel)
        .where(History.result_id == result_id)
        .order_by(History.id)
    ).all()
    shots = sorted({r.shot for r in stored})
    if shot not in shots:
        raise Problem(
            404,
            f"the result has no shot {shot}" + (f" (shots 1 to {shots[-1]})" if shots else ""),
            slug="not-found",
        )
    known = [r.channel for r in stored if r.shot == shot]
    if channels:
        missing = [c for c in channels if c not in known]
        if missing:
            message = f"unknown channels {', '.join(missing)}; known: {', '.join(known)}"
            raise Problem(
                422,
                message,
                slug="validation-error",
                errors=[{"field": "channels", "message": message}],
            )
    query = sa.select(History).where(History.result_id == result_id, History.shot == shot)
    if channels:
        query = query.where(History.channel.in_(channels))
    rows = {row.channel: row for row in session.scalars(query)}
    order = channels or known
    try:
        return hist_codec.decode(rows[name] for name in order)
    except hist_codec.CorruptHistory as exc:
        raise Problem(500, str(exc), slug="corrupt-history") from None
