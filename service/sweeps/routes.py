"""/v1/sweeps: thin routes over ``sweeps.service`` (sync defs: the thread pool)."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Header, Query, Request, Response
from fastapi.responses import PlainTextResponse
from pydantic import AfterValidator, BaseModel, ConfigDict

from .. import idempotency
from ..auth import CurrentTenant
from ..deps import DatabaseDep, ReadSession
from ..fields import PathId, QueryText, no_nul
from ..pages import Limit, Page
from ..problems import PROBLEM_JSON, Problem
from . import service
from .schemas import ParetoOut, SensitivityOut, SweepIn, SweepOut, SweepSummary

router = APIRouter(prefix="/v1/sweeps", tags=["sweeps"])
PointerList = Annotated[str | None, Query(max_length=4000), AfterValidator(no_nul)]
"""A comma-separated list of result pointers and axis paths (``max:`` before one maximised)."""
TABLE_FORMATS = ("json", "csv")
_PROBLEM = {PROBLEM_JSON: {"schema": {"$ref": "#/components/schemas/Problem"}}}
NOT_READY: dict[int | str, dict[str, Any]] = {
    409: {
        "description": "No design has succeeded yet (`/problems/result-not-ready`).",
        "content": _PROBLEM,
    }
}
PNG: dict[int | str, dict[str, Any]] = {200: {"content": {"image/png": {}}}, **NOT_READY}
TABLE: dict[int | str, dict[str, Any]] = {
    200: {"content": {"text/csv": {"schema": {"type": "string"}}}},
    406: {
        "description": "A `format` other than json or csv (`/problems/not-acceptable`).",
        "content": _PROBLEM,
    },
}
SENSITIVITY: dict[int | str, dict[str, Any]] = {
    409: {
        "description": "Not a sobol design (`/problems/not-a-sobol-design`), designs that have "
        "not ended (`/problems/result-not-ready`), or designs without a number for the output "
        "(`/problems/incomplete-design`, `designs`).",
        "content": _PROBLEM,
    }
}


@router.post("", status_code=202, response_model=SweepOut)
def create_sweep(
    body: SweepIn,
    tenant: CurrentTenant,
    db: DatabaseDep,
    request: Request,
    response: Response,
    idempotency_key: Annotated[str | None, Header()] = None,
) -> SweepOut:
    """Check every design of the sweep, store it and queue its job (one child simulation per
    distinct design); a bad axis, design or design spec is a 422 naming it, nothing stored."""
    idem = idempotency.claim(
        tenant.id, request.url.path, idempotency_key, body.model_dump(mode="json")
    )
    sweep = service.submit(db, tenant_id=tenant.id, body=body, idem=idem)
    response.headers["Location"] = f"/v1/sweeps/{sweep.id}"
    return sweep


@router.get("", response_model=Page[SweepSummary])
def list_sweeps(
    tenant: CurrentTenant, session: ReadSession, limit: Limit = 50, cursor: str | None = None
) -> Page[SweepSummary]:
    """The tenant's sweeps, newest first, without their tables; pass ``next_cursor`` back as
    ``cursor`` for more."""
    items, next_cursor = service.list_sweeps(
        session, tenant_id=tenant.id, limit=limit, cursor=cursor
    )
    return Page[SweepSummary](items=items, next_cursor=next_cursor)


@router.get("/{sweep_id}", response_model=SweepOut, responses=TABLE)
def get_sweep(
    sweep_id: PathId, tenant: CurrentTenant, session: ReadSession, format: QueryText = "json"
) -> Any:
    """Status, progress and the table (inputs and outputs per design) as JSON, or as the
    sweep table CSV of FORMATS.md; 406 for another format."""
    if format not in TABLE_FORMATS:
        raise Problem(
            406,
            f"format: '{format}' is not one of {', '.join(TABLE_FORMATS)}",
            slug="not-acceptable",
            errors=[{"field": "format", "message": f"one of {', '.join(TABLE_FORMATS)}"}],
        )
    if format == "csv":
        return PlainTextResponse(
            service.csv_table(session, tenant_id=tenant.id, sweep_id=sweep_id),
            media_type="text/csv",
            headers={"Content-Disposition": f'attachment; filename="{sweep_id}.sweep.csv"'},
        )
    return service.describe(session, tenant_id=tenant.id, sweep_id=sweep_id)


@router.get("/{sweep_id}/pareto", response_model=ParetoOut, responses=NOT_READY)
def get_pareto(
    sweep_id: PathId, tenant: CurrentTenant, session: ReadSession, objectives: PointerList = None
) -> Any:
    """The non-dominated designs on the objectives (each minimised; ``max:`` maximised)."""
    return service.pareto(session, tenant_id=tenant.id, sweep_id=sweep_id, objectives=objectives)


@router.get("/{sweep_id}/sensitivity", response_model=SensitivityOut, responses=SENSITIVITY)
def get_sensitivity(
    sweep_id: PathId, tenant: CurrentTenant, session: ReadSession, output: PointerList = None
) -> Any:
    """SALib's Sobol' first-order and total indices of one output, with their confidence
    intervals; a ``sobol`` design only (else 409), once every design has ended."""
    return service.sensitivity(session, tenant_id=tenant.id, sweep_id=sweep_id, output=output)


@router.get("/{sweep_id}/plots/scatter.png", response_class=Response, responses=PNG)
def get_scatter_png(
    sweep_id: PathId, tenant: CurrentTenant, session: ReadSession, outputs: PointerList = None
) -> Response:
    """Each output (default: the numeric ones, at most 6) against each numeric axis."""
    png = service.scatter_png(session, tenant_id=tenant.id, sweep_id=sweep_id, outputs=outputs)
    return Response(png, media_type="image/png")


@router.get("/{sweep_id}/plots/pareto.png", response_class=Response, responses=PNG)
def get_pareto_png(
    sweep_id: PathId, tenant: CurrentTenant, session: ReadSession, objectives: PointerList = None
) -> Response:
    """The designs on the first two objectives with the non-dominated set marked."""
    png = service.pareto_png(session, tenant_id=tenant.id, sweep_id=sweep_id, objectives=objectives)
    return Response(png, media_type="image/png")


class CancelIn(BaseModel):
    """The body of a cancel: an empty JSON object (or none, with a JSON Content-Type)."""

    model_config = ConfigDict(extra="forbid")


@router.post("/{sweep_id}/cancel", response_model=SweepOut)
def cancel_sweep(
    sweep_id: PathId, tenant: CurrentTenant, db: DatabaseDep, body: CancelIn | None = None
) -> SweepOut:
    """Cancel the sweep's job and its children still queued or running (body ``{}``)."""
    return service.cancel(db, tenant_id=tenant.id, sweep_id=sweep_id)


@router.delete("/{sweep_id}", status_code=204, response_class=Response)
def delete_sweep(sweep_id: PathId, tenant: CurrentTenant, db: DatabaseDep) -> Response:
    """Delete the sweep, cancelling its job and children if still active (the jobs and their
    results stay in /v1/jobs)."""
    service.delete(db, tenant_id=tenant.id, sweep_id=sweep_id)
    return Response(status_code=204)
