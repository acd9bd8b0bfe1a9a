"""/ui/studies: a study's page (revisions, the error history labelled by each revision's
effects), a study started from a comparison, a diagnosis of the latest revision, and the
recommended effect added as the next revision. Thin: each calls ``studies.service`` or
``comparisons.service`` with the session's tenant."""

from __future__ import annotations

import json
from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from pydantic import ValidationError

from ..comparisons import service as comparisons
from ..comparisons.schemas import ComparisonIn
from ..deps import DatabaseDep, ReadSession
from ..fields import PathId, QueryText
from ..jobs import service as jobs
from ..jobs.schemas import spec_of
from ..problems import Problem, validation_errors
from ..studies import service as studies
from ..studies.schemas import RevisionIn, StudyIn
from . import curves
from .forms import PostedForm
from .render import UiRoute, error_page, page
from .routes_compare import recommendation
from .session import CurrentUser

router = APIRouter(prefix="/ui", route_class=UiRoute, include_in_schema=False)


def effects_label(effects: list[dict[str, Any]]) -> str:
    """A revision's effects as a short label: ``armor_body_gap(gap_mm=2)``; none: the base."""
    if not effects:
        return "no effects"
    parts = []
    for e in effects:
        params = ", ".join(f"{k}={v:.3g}" for k, v in (e.get("params") or {}).items())
        name = e.get("name", e.get("effect"))  # a revision's effect, or a ranking's item
        parts.append(f"{name}({params})" if params else str(name))
    return " + ".join(parts)


def _invalid(request: Request, exc: ValidationError) -> Response:
    fields = validation_errors([dict(e) for e in exc.errors()])
    detail = "; ".join(f"{e['field']}: {e['message']}" for e in fields)
    return error_page(request, 422, "Some values are not valid", detail, errors=fields)


@router.get("/studies", response_class=HTMLResponse)
def studies_page(request: Request, user: CurrentUser, session: ReadSession) -> Response:
    items, _ = studies.list_studies(session, tenant_id=user.tenant.id, limit=100, cursor=None)
    return page(request, "studies.html", user=user, studies=items)


@router.post("/studies", response_class=HTMLResponse)
def create_study(
    request: Request, user: CurrentUser, db: DatabaseDep, form: PostedForm
) -> Response:
    """A study of a comparison's measurement whose revision 0 is the compared run's spec; the
    study page then offers the comparison's diagnosis as its next revision."""
    comparison_id = str(form.get("comparison_id") or "")
    with db.session() as session:
        c = comparisons.describe(session, tenant_id=user.tenant.id, comparison_id=comparison_id)
        if c.model_job_id is None:
            raise Problem(409, f"comparison {c.id} has no finished model run yet", slug="not-ready")
        spec = spec_of(jobs.get_job(session, tenant_id=user.tenant.id, job_id=c.model_job_id))
    if spec is None:
        raise Problem(409, f"run {c.model_job_id} has no spec", slug="not-ready")
    try:
        body = StudyIn.model_validate(
            {
                "measurement_id": c.measurement_id,
                "spec": spec,
                "channels": c.options.get("channels"),
                "name": str(form.get("name") or "") or None,
            }
        )
    except ValidationError as exc:
        return _invalid(request, exc)
    study = studies.create(db, tenant_id=user.tenant.id, body=body)
    suffix = f"?diagnosis={c.id}" if c.diagnosis else ""
    return RedirectResponse(f"/ui/studies/{study.id}{suffix}", status_code=303)


@router.get("/studies/{study_id}", response_class=HTMLResponse)
def study_page(
    request: Request,
    study_id: PathId,
    user: CurrentUser,
    session: ReadSession,
    diagnosis: QueryText = None,
) -> Response:
    """Revisions, scores and the error history; with ``diagnosis`` (a comparison id), its
    ranking and a button that adds the recommended effect as the next revision."""
    study = studies.describe(session, tenant_id=user.tenant.id, study_id=study_id)
    # the plot's ticks name each revision's effects; the table beside it gives their values
    labels = {
        r.n: f"{r.n}: " + (" + ".join(str(e.get("name")) for e in r.effects) or "no effects")
        for r in study.revisions
    }
    diag = None
    if diagnosis:
        diag = comparisons.describe(session, tenant_id=user.tenant.id, comparison_id=diagnosis)
        if diag.measurement_id != study.measurement_id:
            raise Problem(
                422,
                f"diagnosis: comparison {diag.id} is not of this study's measurement",
                slug="validation-error",
                errors=[{"field": "diagnosis", "message": "not of this study's measurement"}],
            )
    recommended = recommendation(diag.diagnosis) if diag else None
    already = recommended is not None and any(
        {"name": recommended["effect"], "params": recommended["params"]}
        in [{"name": e.get("name"), "params": e.get("params")} for e in r.effects]
        for r in study.revisions
    )
    return page(
        request,
        "study.html",
        user=user,
        study=study,
        labels=labels,
        history_plot=curves.error_history_plot(study.error_history, labels)
        if study.error_history.rows
        else None,
        diag=diag,
        recommended=recommended,
        already=already,
        effects_label=effects_label,
    )


@router.post("/studies/{study_id}/revisions", response_class=HTMLResponse)
def add_revision(
    request: Request, study_id: PathId, user: CurrentUser, db: DatabaseDep, form: PostedForm
) -> Response:
    """The next revision: revision 0's spec with the given effect (name and parameters)."""
    try:
        params = json.loads(str(form.get("params") or "{}"))
    except ValueError:
        params = None
    if not isinstance(params, dict):
        return error_page(
            request,
            422,
            "Some values are not valid",
            "params: not a JSON object of numbers",
            errors=[{"field": "params", "message": "not a JSON object of numbers"}],
        )
    name = str(form.get("effect") or "")
    try:
        body = RevisionIn.model_validate(
            {
                "effects": [{"name": name, "params": params}],
                "note": str(form.get("note") or "") or f"add {name}",
            }
        )
    except ValidationError as exc:
        return _invalid(request, exc)
    studies.add_revision(db, tenant_id=user.tenant.id, study_id=study_id, body=body)
    back = str(form.get("diagnosis") or "")
    suffix = f"?diagnosis={back}" if back else ""
    return RedirectResponse(f"/ui/studies/{study_id}{suffix}", status_code=303)


@router.post("/studies/{study_id}/diagnose", response_class=HTMLResponse)
def diagnose_latest(
    request: Request, study_id: PathId, user: CurrentUser, db: DatabaseDep, form: PostedForm
) -> Response:
    """A diagnosing comparison of the latest scored revision's run with the study's
    measurement; the study page shows its ranking when it is done."""
    with db.session() as session:
        study = studies.describe(session, tenant_id=user.tenant.id, study_id=study_id)
        scored = [r for r in study.revisions if r.score is not None]
        if not scored:
            raise Problem(409, f"study {study_id} has no scored revision yet", slug="not-ready")
        latest = comparisons.describe(
            session, tenant_id=user.tenant.id, comparison_id=scored[-1].comparison_id
        )
    try:
        body = ComparisonIn.model_validate(
            {
                "measurement_id": study.measurement_id,
                "job_id": latest.model_job_id,
                "channels": study.options.get("channels"),
                "diagnose": True,
            }
        )
    except ValidationError as exc:
        return _invalid(request, exc)
    c = comparisons.submit(db, tenant_id=user.tenant.id, body=body)
    return RedirectResponse(f"/ui/studies/{study_id}?diagnosis={c.id}", status_code=303)
