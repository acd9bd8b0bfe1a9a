"""The result store's reads: stored results by cache key, their summaries, a job's children."""

from __future__ import annotations

import hashlib
import json
from typing import Any, cast

import sqlalchemy as sa

from ..db import Database
from .models import Job, Result

JOBS = cast(sa.Table, Job.__table__)
RESULTS = cast(sa.Table, Result.__table__)


def children_of(db: Database, job_id: str) -> list[dict[str, Any]]:
    with db.read() as conn:
        rows = conn.execute(
            sa.select(JOBS.c.id, JOBS.c.kind, JOBS.c.status, JOBS.c.result_id, JOBS.c.error)
            .where(JOBS.c.parent_id == job_id)
            .order_by(JOBS.c.id)
        ).all()
    return [dict(r._mapping) for r in rows]


def result_summary(db: Database, result_id: int) -> dict[str, Any]:
    with db.read() as conn:
        return conn.execute(
            sa.select(RESULTS.c.summary).where(RESULTS.c.id == result_id)
        ).scalar_one()


def find_result(db: Database, cache_key: str) -> int | None:
    """An existing result with this cache key, if any."""
    with db.read() as conn:
        return conn.execute(
            sa.select(RESULTS.c.id)
            .where(RESULTS.c.cache_key == cache_key)
            .order_by(RESULTS.c.id)
            .limit(1)
        ).scalar()


def cache_key(spec_sha256: str, solver_version: str, plugin_versions: dict[str, str]) -> str:
    """Spec hash plus solver and plugin versions: equal keys may share one result."""
    text = json.dumps([spec_sha256, solver_version, sorted(plugin_versions.items())])
    return hashlib.sha256(text.encode()).hexdigest()
