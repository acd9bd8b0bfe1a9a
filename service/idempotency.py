"""``Idempotency-Key`` on the POSTs that create a measurement, comparison, study or revision.

The key is the tenant's, per route (``scope``: the request path): the same key with the same
body answers the resource the first request made; with another body it is a 422. The key row
is written in the transaction that creates the resource, so a crash leaves neither or both.
``POST /v1/jobs`` keeps its key on the job row (``jobs.service``), with the same rules.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from datetime import datetime
from typing import Any, cast

import rfc8785
import sqlalchemy as sa
from sqlalchemy.engine import Connection
from sqlalchemy.orm import Mapped, mapped_column

from .db import Base, Database, utcnow
from .fields import check_text
from .problems import Problem

MAX_KEY = 200


class IdempotencyKey(Base):
    __tablename__ = "idempotency_keys"
    __table_args__ = (sa.UniqueConstraint("tenant_id", "scope", "key"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    tenant_id: Mapped[int] = mapped_column(sa.ForeignKey("tenants.id"))
    scope: Mapped[str] = mapped_column(sa.String(255))
    key: Mapped[str] = mapped_column(sa.String(MAX_KEY))
    request_sha256: Mapped[str] = mapped_column(sa.String(64))
    resource_id: Mapped[str] = mapped_column(sa.String(64))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


KEYS = cast(sa.Table, IdempotencyKey.__table__)


@dataclass(frozen=True)
class Claim:
    """One request's key: who, where, and the hash of what it asked for."""

    tenant_id: int
    scope: str
    key: str
    request_sha256: str


def check_key(key: str) -> str:
    """The header's value, or a 422 naming it."""
    check_text("Idempotency-Key", key)
    if not 1 <= len(key) <= MAX_KEY:
        message = f"must be 1 to {MAX_KEY} characters"
        raise Problem(
            422,
            f"Idempotency-Key: {message}",
            slug="validation-error",
            errors=[{"field": "Idempotency-Key", "message": message}],
        )
    return key


def request_sha256(body: Any) -> str:
    """The hash of a JSON-able body (RFC 8785 canonical form), or of raw bytes. A body that
    RFC 8785 cannot write (an integer beyond 2**53 or a lone surrogate in a free-form member
    such as a revision's ``spec_patch``) is hashed as sorted JSON behind a prefix that no
    RFC 8785 text starts with, so that the request is answered as it is without a key (its
    own validation decides)."""
    if isinstance(body, bytes):
        data = body
    else:
        try:
            data = rfc8785.dumps(body)
        except (rfc8785.CanonicalizationError, UnicodeError):
            data = b"\x00" + json.dumps(body, sort_keys=True, separators=(",", ":")).encode()
    return hashlib.sha256(data).hexdigest()


def claim(tenant_id: int, scope: str, key: str | None, body: Any) -> Claim | None:
    """The request's claim, None without a key."""
    if key is None:
        return None
    return Claim(tenant_id, scope, check_key(key), request_sha256(body))


def replay(db: Database, c: Claim | None) -> str | None:
    """The id of the resource made under this key, None when the key is new; 422 when the key
    was used with another body."""
    if c is None:
        return None
    with db.read() as conn:
        row = conn.execute(
            sa.select(KEYS.c.request_sha256, KEYS.c.resource_id).where(
                KEYS.c.tenant_id == c.tenant_id, KEYS.c.scope == c.scope, KEYS.c.key == c.key
            )
        ).first()
    if row is None:
        return None
    if row.request_sha256 != c.request_sha256:
        raise Problem(
            422,
            "this Idempotency-Key was used with another body",
            slug="idempotency-key-reused",
        )
    return str(row.resource_id)


def record(conn: Connection, c: Claim | None, resource_id: str) -> None:
    """Write the key in the caller's (creating) transaction; a concurrent request with the same
    key makes it raise IntegrityError (answer that one with ``replay``)."""
    if c is None:
        return
    conn.execute(
        KEYS.insert().values(
            tenant_id=c.tenant_id,
            scope=c.scope,
            key=c.key,
            request_sha256=c.request_sha256,
            resource_id=resource_id,
            created_at=utcnow(),
        )
    )
