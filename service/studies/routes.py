"""/v1/studies: thin routes over ``studies.service`` (sync defs: the thread pool)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Header, Request, Response

from .. import idempotency
from ..auth import CurrentTenant
from ..deps import DatabaseDep, ReadSession
from ..fields import PathCount, PathId
from ..pages import Limit, Page
from . import service
from .schemas import PaperStudyIn, RevisionIn, RevisionOut, StudyIn, StudyOut, StudySummary

router = APIRouter(prefix="/v1/studies", tags=["studies"])


@router.post("", status_code=201, response_model=StudyOut)
def create_study(
    body: StudyIn,
    tenant: CurrentTenant,
    db: DatabaseDep,
    request: Request,
    response: Response,
    idempotency_key: Annotated[str | None, Header()] = None,
) -> StudyOut:
    """A study of one measurement; revision 0 (the spec as given) is queued to run and score."""
    idem = idempotency.claim(
        tenant.id, request.url.path, idempotency_key, body.model_dump(mode="json")
    )
    study = service.create(db, tenant_id=tenant.id, body=body, idem=idem)
    response.headers["Location"] = f"/v1/studies/{study.id}"
    return study


@router.post("/paper", status_code=201, response_model=StudyOut)
def create_paper_study(
    body: PaperStudyIn,
    tenant: CurrentTenant,
    db: DatabaseDep,
    request: Request,
    response: Response,
    idempotency_key: Annotated[str | None, Header()] = None,
) -> StudyOut:
    """The paper as a study: its table (paper_targets.json) stored as a scalar measurement and
    its three set-ups' shipped specs as revision 0, queued to run and score."""
    idem = idempotency.claim(
        tenant.id, request.url.path, idempotency_key, body.model_dump(mode="json")
    )
    study = service.create_paper_study(db, tenant_id=tenant.id, body=body, idem=idem)
    response.headers["Location"] = f"/v1/studies/{study.id}"
    return study


@router.get("", response_model=Page[StudySummary])
def list_studies(
    tenant: CurrentTenant, session: ReadSession, limit: Limit = 50, cursor: str | None = None
) -> Page[StudySummary]:
    """The tenant's studies, newest first, each without its revisions (``n_revisions`` counts
    them); pass ``next_cursor`` back as ``cursor`` for more."""
    items, next_cursor = service.list_studies(
        session, tenant_id=tenant.id, limit=limit, cursor=cursor
    )
    return Page[StudySummary](items=items, next_cursor=next_cursor)


@router.get("/{study_id}", response_model=StudyOut)
def get_study(study_id: PathId, tenant: CurrentTenant, session: ReadSession) -> StudyOut:
    """Every revision with its status, metrics and score, and the error history table."""
    return service.describe(session, tenant_id=tenant.id, study_id=study_id)


@router.delete("/{study_id}", status_code=204, response_class=Response)
def delete_study(study_id: PathId, tenant: CurrentTenant, db: DatabaseDep) -> Response:
    """Delete the study, its revisions and their comparisons (a revision still running is
    cancelled; its job and result stay in /v1/jobs)."""
    service.delete(db, tenant_id=tenant.id, study_id=study_id)
    return Response(status_code=204)


@router.post("/{study_id}/revisions", status_code=202, response_model=RevisionOut)
def add_revision(
    study_id: PathId,
    body: RevisionIn,
    tenant: CurrentTenant,
    db: DatabaseDep,
    request: Request,
    response: Response,
    idempotency_key: Annotated[str | None, Header()] = None,
) -> RevisionOut:
    """Queue the next revision: revision 0's spec with ``spec_patch`` merged (RFC 7386) and
    ``effects`` added; a merged spec that breaks a rule is a 422 naming the field."""
    idem = idempotency.claim(
        tenant.id, request.url.path, idempotency_key, body.model_dump(mode="json")
    )
    rev = service.add_revision(db, tenant_id=tenant.id, study_id=study_id, body=body, idem=idem)
    response.headers["Location"] = f"/v1/studies/{study_id}/revisions/{rev.n}"
    return rev


@router.get("/{study_id}/revisions/{n}", response_model=RevisionOut)
def get_revision(
    study_id: PathId, n: PathCount, tenant: CurrentTenant, session: ReadSession
) -> RevisionOut:
    return service.describe_revision(session, tenant_id=tenant.id, study_id=study_id, n=n)


@router.get(
    "/{study_id}/error-history.png",
    response_class=Response,
    responses={200: {"content": {"image/png": {}}}},
)
def get_error_history_png(
    study_id: PathId, tenant: CurrentTenant, session: ReadSession
) -> Response:
    """PNG of NRMSE per channel against revision number; 409 until a revision is scored."""
    png = service.error_history_png(session, tenant_id=tenant.id, study_id=study_id)
    return Response(png, media_type="image/png")
