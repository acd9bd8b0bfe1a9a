"""Operations routes: /healthz (the process), /readyz (database, schema, workers), /metrics."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, Header, Request, Response
from prometheus_client import CONTENT_TYPE_LATEST, CollectorRegistry, generate_latest

from .auth import key_holder
from .deps import DatabaseDep, ReadSession
from .engine import presence
from .migrate import current_revision, head_revision
from .problems import Problem

router = APIRouter(tags=["operations"])


@router.get("/healthz")
def healthz() -> dict[str, str]:
    return {"status": "ok"}


@router.get("/readyz")
def readyz(request: Request, db: DatabaseDep) -> dict[str, Any]:
    """Ready when the database answers, its schema is at this code's head migration and, on a
    host that started workers (``babt serve --workers N``), one of those can claim jobs.

    ``workers`` reports ``state`` (``none``, ``warming_up``, ``ready``) and counts: of this
    host's workers when it started some, else of every live worker in the database (there,
    for information only: an API-only host does not wait for workers elsewhere).
    """
    local: tuple[str, int] | None = getattr(request.app.state, "local_workers", None)
    head = head_revision()
    with db.read() as conn:
        current = current_revision(conn)
        if current != head:
            raise Problem(
                503,
                f"database schema is {current!r}, this code needs {head!r}",
                slug="schema-not-at-head",
            )
        workers = presence.summary(
            conn,
            fresh_seconds=request.app.state.settings.lease_seconds,
            supervisor=local[0] if local else None,
        )
    workers["started_here"] = local[1] if local else 0
    if local and workers["state"] != presence.READY:
        what = "warming up" if workers["state"] == presence.WARMING_UP else "not started yet"
        raise Problem(
            503,
            f"the {local[1]} worker process(es) started here are {what}",
            slug="workers-not-ready",
            schema=head,
            workers=workers,
        )
    return {"status": "ready", "schema": head, "workers": workers}


def metrics_access(
    request: Request, session: ReadSession, authorization: Annotated[str | None, Header()] = None
) -> None:
    """With ``BABT_METRICS_KEY_REQUIRED``, a 401 problem+json without a valid API key, any
    tenant's (the figures are service-wide totals that name no tenant and no resource); a
    scrape takes no token of the key's rate limit."""
    if request.app.state.settings.metrics_key_required:
        key_holder(session, authorization)


@router.get("/metrics", dependencies=[Depends(metrics_access)])
def metrics(request: Request) -> Response:
    registry: CollectorRegistry = request.app.state.metrics_registry
    return Response(generate_latest(registry), media_type=CONTENT_TYPE_LATEST)
