"""/ui/compare, /ui/measurements, /ui/comparisons: upload a measurement, compare a run with
it (optionally with a diagnosis) and read the report. Thin: each calls
``measurements.service`` or ``comparisons.service`` with the session's tenant."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from pydantic import ValidationError
from starlette.concurrency import run_in_threadpool
from starlette.datastructures import UploadFile

from ..comparisons import service as comparisons
from ..comparisons.schemas import ComparisonIn
from ..deps import DatabaseDep, ReadSession
from ..engine.models import SUCCEEDED
from ..engine.simulation import KIND as SIMULATION
from ..fields import PathId, QueryText, check_text
from ..jobs import service as jobs
from ..jobs.schemas import JobOut
from ..measurements import service as measurements
from ..measurements import upload
from ..problems import Problem, validation_errors
from . import curves, run_form
from .forms import PostedForm
from .render import UiRoute, error_page, page
from .session import CurrentUser

router = APIRouter(prefix="/ui", route_class=UiRoute, include_in_schema=False)
UPLOAD_PATH = "/ui/measurements"


def _succeeded_runs(session: Any, tenant_id: int) -> list[JobOut]:
    items, _ = jobs.list_jobs(
        session, tenant_id=tenant_id, status="succeeded", limit=100, cursor=None
    )
    return [JobOut.of(j) for j in items if j.kind == SIMULATION]


@router.get("/compare", response_class=HTMLResponse)
def compare_page(
    request: Request,
    user: CurrentUser,
    session: ReadSession,
    measurement: QueryText = None,
    job: QueryText = None,
) -> Response:
    """Upload a measurement (drag and drop), then compare a run with it."""
    found, _ = measurements.list_measurements(
        session, tenant_id=user.tenant.id, limit=100, cursor=None
    )
    listed, _ = comparisons.list_comparisons(
        session, tenant_id=user.tenant.id, limit=20, cursor=None
    )
    return page(
        request,
        "compare.html",
        user=user,
        measurements=found,
        runs=_succeeded_runs(session, user.tenant.id),
        comparisons=listed,
        chosen_measurement=measurement,
        chosen_job=job,
        catalog=run_form.effects_catalog(),
    )


@router.post(UPLOAD_PATH.removeprefix("/ui"), response_class=HTMLResponse)
async def upload_measurement(
    request: Request, user: CurrentUser, db: DatabaseDep, form: PostedForm
) -> Response:
    """Store the uploaded file as ``POST /v1/measurements`` does (a broken one is a page
    naming file, line and field; nothing is stored), within the same upload slots."""
    part = form.get("file")
    if not isinstance(part, UploadFile) or not part.filename:
        return error_page(request, 422, "No file", "Choose or drop a measurement file first.")
    slots = request.app.state.upload_slots
    if not slots.acquire():
        return error_page(
            request,
            503,
            "Busy",
            "This server is reading other uploads; retry in a moment.",
            headers={"Retry-After": "2"},
        )
    try:
        filename = part.filename.rsplit("/", 1)[-1]
        texts = {k: check_text(k, _text(form.get(k))) for k in ("mapping", "name", "format")}
        mapping = measurements.parse_mapping(texts["mapping"])
        file = part.file

        def parse_and_store() -> str:
            _, sha256 = upload.size_and_sha256(file)
            channels = measurements.read_upload(
                file, filename=filename, mapping=mapping, format=texts["format"] or None
            )
            return measurements.store(
                db,
                tenant_id=user.tenant.id,
                channels=channels,
                name=texts["name"] or filename,
                format=channels.format or texts["format"] or "",
                source_filename=filename,
                sha256=sha256,
                mapping=mapping,
            )

        measurement_id = await run_in_threadpool(parse_and_store)
    finally:
        slots.release()
    return RedirectResponse(f"/ui/compare?measurement={measurement_id}", status_code=303)


def _text(value: Any) -> str | None:
    return value if isinstance(value, str) else None


@router.post("/comparisons", response_class=HTMLResponse)
def submit_comparison(
    request: Request, user: CurrentUser, db: DatabaseDep, form: PostedForm
) -> Response:
    """Queue a comparison of a succeeded run with a measurement (with a diagnosis when asked:
    the candidates ticked, or every effect)."""
    candidates = [str(c) for c in form.getlist("candidate")]
    body_in: dict[str, Any] = {
        "measurement_id": str(form.get("measurement_id") or ""),
        "job_id": str(form.get("job_id") or ""),
        "diagnose": form.get("diagnose") == "on",
    }
    if body_in["diagnose"] and candidates:
        body_in["candidates"] = candidates
    try:
        body = ComparisonIn.model_validate(body_in)
    except ValidationError as exc:
        fields = validation_errors([dict(e) for e in exc.errors()])
        return error_page(
            request,
            422,
            "Some values are not valid",
            "; ".join(f"{e['field']}: {e['message']}" for e in fields),
            errors=fields,
        )
    c = comparisons.submit(db, tenant_id=user.tenant.id, body=body)
    return RedirectResponse(f"/ui/comparisons/{c.id}", status_code=303)


def _plots(session: Any, tenant_id: int, report: Any) -> list[dict[str, Any]]:
    """Model against test for every compared channel, the failure windows labelled."""
    if report.status != SUCCEEDED or not report.metrics or report.model_job_id is None:
        return []
    names = list(report.metrics)
    if report.shots:  # a sequence compared as a whole: the report's numbers are the view
        return []
    model = jobs.get_histories(
        session,
        tenant_id=tenant_id,
        job_id=report.model_job_id,
        shot=int(report.options.get("shot", 1)),
        channels=names,
    )
    m = measurements.get_measurement(
        session, tenant_id=tenant_id, measurement_id=report.measurement_id
    )
    measured = measurements.load_channels(session, m)
    stages = {
        k: {"start_us": v[0], "end_us": v[1]} if isinstance(v, list) else v
        for k, v in (report.stage_windows_us or {}).items()
    }
    return [
        curves.comparison_plot(name, model, measured[name], report.failures or [], stages)
        for name in names
        if name in measured and name in model.channels
    ]


def _mean_reduction_pct(item: dict[str, Any]) -> float:
    values = [v for v in (item.get("error_reduction_pct") or {}).values() if v is not None]
    return sum(values) / len(values) if values else 0.0


def recommendation(diagnosis: dict[str, Any] | None) -> dict[str, Any] | None:
    """The effect to add as a study's next revision: among those the diagnosis fitted with
    parameters, a plausible one first, then the one that lowers the error most on average;
    None when none lowers it."""
    ranked = [r for r in (diagnosis or {}).get("ranking") or [] if r.get("params") is not None]
    helpful = [r for r in ranked if r.get("plausible") or _mean_reduction_pct(r) > 0]
    if not helpful:
        return None
    return max(helpful, key=lambda r: (bool(r.get("plausible")), _mean_reduction_pct(r)))


@router.get("/comparisons/{comparison_id}", response_class=HTMLResponse)
def comparison_page(
    request: Request, comparison_id: PathId, user: CurrentUser, session: ReadSession
) -> Response:
    """Status while it runs (polled); then curves with failure windows, the ISO/TS 18571
    metrics table and the diagnosis's ranking with its evidence."""
    report = comparisons.describe(session, tenant_id=user.tenant.id, comparison_id=comparison_id)
    try:
        plots = _plots(session, user.tenant.id, report)
    except Problem:  # the run's histories are gone or unreadable: the numbers still show
        plots = []
    return page(
        request,
        "comparison.html",
        user=user,
        c=report,
        plots=plots,
        recommended=recommendation(report.diagnosis),
    )
