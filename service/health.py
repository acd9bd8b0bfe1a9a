"""Operations routes: /healthz (the process), /readyz (database and schema), /metrics."""

from __future__ import annotations

from fastapi import APIRouter, Request, Response
from prometheus_client import CONTENT_TYPE_LATEST, CollectorRegistry, generate_latest

from .deps import DatabaseDep
from .migrate import current_revision, head_revision
from .problems import Problem

router = APIRouter(tags=["operations"])


@router.get("/healthz")
def healthz() -> dict[str, str]:
    return {"status": "ok"}


@router.get("/readyz")
def readyz(db: DatabaseDep) -> dict[str, str]:
    """Ready when the database answers and its schema is at this code's head migration."""
    with db.read() as conn:
        current = current_revision(conn)
    head = head_revision()
    if current != head:
        raise Problem(
            503,
            f"database schema is {current!r}, this code needs {head!r}",
            slug="schema-not-at-head",
        )
    return {"status": "ready", "schema": head}


@router.get("/metrics")
def metrics(request: Request) -> Response:
    registry: CollectorRegistry = request.app.state.metrics_registry
    return Response(generate_latest(registry), media_type=CONTENT_TYPE_LATEST)
