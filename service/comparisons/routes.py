"""/v1/comparisons: thin routes over ``comparisons.service`` (sync defs: the thread pool)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Header, Request, Response

from .. import idempotency
from ..auth import CurrentTenant
from ..deps import DatabaseDep, ReadSession
from ..fields import PathId, QueryText
from ..pages import Limit, Page
from . import service
from .schemas import ComparisonIn, ComparisonOut

router = APIRouter(prefix="/v1/comparisons", tags=["comparisons"])


@router.post("", status_code=202, response_model=ComparisonOut)
def submit_comparison(
    body: ComparisonIn,
    tenant: CurrentTenant,
    db: DatabaseDep,
    request: Request,
    response: Response,
    idempotency_key: Annotated[str | None, Header()] = None,
) -> ComparisonOut:
    """Queue a comparison of a model (``spec``, run as a child job, or ``job_id``, a succeeded
    run) with a measurement; poll the ``Location`` for its status and report."""
    idem = idempotency.claim(
        tenant.id, request.url.path, idempotency_key, body.model_dump(mode="json")
    )
    c = service.submit(db, tenant_id=tenant.id, body=body, idem=idem)
    response.headers["Location"] = f"/v1/comparisons/{c.id}"
    return c


@router.get("", response_model=Page[ComparisonOut])
def list_comparisons(
    tenant: CurrentTenant, session: ReadSession, limit: Limit = 50, cursor: str | None = None
) -> Page[ComparisonOut]:
    """The tenant's comparisons (a study's revisions' too), newest first, each as
    ``GET /v1/comparisons/{id}`` answers it; pass ``next_cursor`` back as ``cursor`` for more."""
    items, next_cursor = service.list_comparisons(
        session, tenant_id=tenant.id, limit=limit, cursor=cursor
    )
    return Page[ComparisonOut](items=items, next_cursor=next_cursor)


@router.get("/{comparison_id}", response_model=ComparisonOut)
def get_comparison(
    comparison_id: PathId, tenant: CurrentTenant, session: ReadSession
) -> ComparisonOut:
    """Status, and once succeeded: ``metrics`` per channel (with per-window metrics),
    ``failures`` and ``diagnosis`` (API.md)."""
    return service.describe(session, tenant_id=tenant.id, comparison_id=comparison_id)


@router.get(
    "/{comparison_id}/plot.png",
    response_class=Response,
    responses={200: {"content": {"image/png": {}}}},
)
def get_plot(
    comparison_id: PathId, tenant: CurrentTenant, session: ReadSession, channel: QueryText = None
) -> Response:
    """PNG of one channel (default: the first compared): model vs test with the repeats'
    spread, the residual with the noise band, and the flagged windows; 409 while not done."""
    png = service.plot(session, tenant_id=tenant.id, comparison_id=comparison_id, channel=channel)
    return Response(png, media_type="image/png")


@router.delete("/{comparison_id}", status_code=204, response_class=Response)
def delete_comparison(comparison_id: PathId, tenant: CurrentTenant, db: DatabaseDep) -> Response:
    """Delete the comparison, cancelling its job if still queued or running (the job and its
    result stay in /v1/jobs); 409 for a study's revision (deleted with its study)."""
    service.delete(db, tenant_id=tenant.id, comparison_id=comparison_id)
    return Response(status_code=204)
