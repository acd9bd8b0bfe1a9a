"""Pages of a list route: the tenant's rows newest first, ``limit`` at a time, and an opaque
cursor (the last id seen) for the next page.

Every listed resource has a UUIDv7 id (``engine.queue.new_job_id``), so ordering by id is
ordering by creation; the routes answer ``{"items": [...], "next_cursor"}``.
"""

from __future__ import annotations

import base64
import binascii
import uuid
from typing import Annotated, Any, Generic, TypeVar

import sqlalchemy as sa
from fastapi import Query
from pydantic import BaseModel
from sqlalchemy.orm import Session

from .problems import Problem

MAX_PAGE = 200
Limit = Annotated[int, Query(ge=1, le=MAX_PAGE)]
"""The ``limit`` query parameter of every list route (default 50)."""
T = TypeVar("T")


class Page(BaseModel, Generic[T]):
    """What a list route answers: a page of items and the cursor of the next (None: the last)."""

    items: list[T]
    next_cursor: str | None


def page(
    session: Session, query: sa.Select[Any], id_column: Any, *, limit: int, cursor: str | None
) -> tuple[list[Any], str | None]:
    """The rows of ``query`` (one entity per row) after ``cursor``, newest first, at most
    ``limit`` of them, and the cursor of the next page (None on the last)."""
    if cursor:
        query = query.where(id_column < decode_cursor(cursor))
    rows = list(session.scalars(query.order_by(id_column.desc()).limit(limit + 1)))
    more = len(rows) > limit
    rows = rows[:limit]
    return rows, (encode_cursor(rows[-1].id) if more else None)


def encode_cursor(last_id: str) -> str:
    return base64.urlsafe_b64encode(last_id.encode()).decode().rstrip("=")


def decode_cursor(cursor: str) -> str:
    """The id a cursor holds; a 422 naming ``cursor`` when it is not one."""
    try:
        padded = cursor + "=" * (-len(cursor) % 4)
        return str(uuid.UUID(base64.b64decode(padded, altchars=b"-_", validate=True).decode()))
    except (binascii.Error, UnicodeDecodeError, ValueError):
        raise Problem(
            422,
            "cursor: not a cursor from a previous page",
            slug="validation-error",
            errors=[{"field": "cursor", "message": "not a cursor from a previous page"}],
        ) from None
