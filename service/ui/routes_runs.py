"""/ui/run, /ui/jobs: the Run form, the job list with live progress, a job's result page and
its printable run report. Thin: each calls ``jobs.service`` with the session's tenant."""

from __future__ import annotations

import secrets
from typing import Annotated, Any

from fastapi import APIRouter, Query, Request
from fastapi.responses import HTMLResponse, JSONResponse, RedirectResponse, Response
from sqlalchemy.orm import Session

from ..deps import DatabaseDep, ReadSession
from ..engine.models import SUCCEEDED
from ..fields import PathId, QueryText
from ..jobs import service as jobs
from ..jobs.schemas import JobOut, Status, spec_of
from . import curves, result_view, run_form
from .forms import PostedForm
from .render import UiRoute, page
from .session import CurrentUser

router = APIRouter(prefix="/ui", route_class=UiRoute, include_in_schema=False)
PROGRESS_IDS_MAX = 50


def _run_page(
    request: Request, user: Any, form: run_form.RunForm, case: str, status: int = 200
) -> HTMLResponse:
    return page(
        request,
        "run.html",
        status,
        user=user,
        form=form,
        case=case,
        cases=run_form.CASES,
        choices=run_form.choices(),
        numbers=run_form.NUMBERS,
        catalog=run_form.effects_catalog(),
        idempotency_key=secrets.token_urlsafe(16),
    )


@router.get("/run", response_class=HTMLResponse)
def run_page(request: Request, user: CurrentUser, case: QueryText = "paper_b1") -> Response:
    """The form, filled in with one of the paper's cases."""
    chosen = case if case in run_form.CASES else "paper_b1"
    return _run_page(request, user, run_form.from_spec(run_form.case_spec(chosen)), chosen)


@router.post("/run", response_class=HTMLResponse)
def submit_run(request: Request, user: CurrentUser, db: DatabaseDep, form: PostedForm) -> Response:
    """Queue the form's spec; a bad value is the form again with the field's error (422)."""
    filled, spec = run_form.read(form)
    if spec is None:
        return _run_page(request, user, filled, str(form.get("case") or "paper_b1"), 422)
    key = str(form.get("idempotency_key") or "") or None
    job, _new = jobs.submit_simulation(db, tenant_id=user.tenant.id, spec=spec, idempotency_key=key)
    return RedirectResponse(f"/ui/jobs/{job.id}", status_code=303)


@router.get("/jobs", response_class=HTMLResponse)
def jobs_page(
    request: Request,
    user: CurrentUser,
    session: ReadSession,
    status: Status | None = None,
    cursor: QueryText = None,
) -> Response:
    """The tenant's jobs, newest first: name, inputs, status and progress (polled)."""
    items, next_cursor = jobs.list_jobs(
        session, tenant_id=user.tenant.id, status=status, limit=50, cursor=cursor
    )
    return page(
        request,
        "jobs.html",
        user=user,
        jobs=[JobOut.of(j) for j in items],
        settings={j.id: run_form.solver_note(spec_of(j)) for j in items},
        next_cursor=next_cursor,
        status=status,
    )


@router.get("/jobs/progress")
def jobs_progress(
    user: CurrentUser,
    session: ReadSession,
    ids: Annotated[str, Query(max_length=PROGRESS_IDS_MAX * 40)] = "",
) -> JSONResponse:
    """``{"items": [job as GET /v1/jobs/{id} answers it]}`` for the listed ids (the page's
    poll); an id the tenant does not have is left out."""
    out = []
    for job_id in [i for i in ids.split(",") if i][:PROGRESS_IDS_MAX]:
        job = _own_job(session, user.tenant.id, job_id)
        if job is not None:
            out.append(JobOut.of(job).model_dump(mode="json"))
    return JSONResponse({"items": out})


def _own_job(session: Session, tenant_id: int, job_id: str) -> Any:
    from ..problems import Problem

    try:
        return jobs.get_job(session, tenant_id=tenant_id, job_id=job_id[:64])
    except Problem:
        return None


def result_context(session: Session, tenant_id: int, job_id: str) -> dict[str, Any]:
    """Everything the result page and the report show of a job (its result once succeeded)."""
    job = jobs.get_job(session, tenant_id=tenant_id, job_id=job_id)
    context: dict[str, Any] = {"job": JobOut.of(job), "spec": spec_of(job)}
    if job.status != SUCCEEDED:
        return context
    summary = jobs.get_result(session, tenant_id=tenant_id, job_id=job.id)
    hist = jobs.get_histories(session, tenant_id=tenant_id, job_id=job.id, shot=1, channels=None)
    context.update(
        summary=summary,
        plots=curves.result_plots(hist, summary.get("stages")),
        headline=result_view.headline(summary),
        verdict=result_view.verdict(summary),
        chain=result_view.attenuation_chain(summary),
        energy=result_view.energy_ledger(summary),
        paper=result_view.paper_rows(summary),
        stages=summary.get("stages") or {},
    )
    return context


@router.get("/jobs/{job_id}", response_class=HTMLResponse)
def job_page(request: Request, job_id: PathId, user: CurrentUser, session: ReadSession) -> Response:
    """The job's status while it runs (polled), then its result."""
    context = result_context(session, user.tenant.id, job_id)
    return page(request, "result.html", user=user, **context)


@router.get("/jobs/{job_id}/report", response_class=HTMLResponse)
def report_page(
    request: Request, job_id: PathId, user: CurrentUser, session: ReadSession
) -> Response:
    """The run report: inputs, headline numbers, curves, verdict and caveat, provenance; one
    page for the printer (print CSS)."""
    context = result_context(session, user.tenant.id, job_id)
    return page(request, "report.html", user=user, **context)
