"""API keys: ``Authorization: Bearer <key>``; each key belongs to one tenant."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, Header

from .deps import ReadSession
from .problems import Problem
from .tenants.service import tenant_for_key

_CHALLENGE = {"WWW-Authenticate": 'Bearer realm="babt"'}


@dataclass(frozen=True)
class TenantRef:
    id: int
    name: str


def current_tenant(
    session: ReadSession, authorization: Annotated[str | None, Header()] = None
) -> TenantRef:
    """The tenant of the presented key; 401 problem+json without a valid one."""
    scheme, _, key = (authorization or "").partition(" ")
    if scheme.lower() != "bearer" or not key.strip():
        raise Problem(
            401, "send 'Authorization: Bearer <API key>'", slug="unauthorized", headers=_CHALLENGE
        )
    tenant = tenant_for_key(session, key=key.strip())
    if tenant is None:
        raise Problem(401, "unknown or revoked API key", slug="unauthorized", headers=_CHALLENGE)
    return TenantRef(tenant.id, tenant.name)


CurrentTenant = Annotated[TenantRef, Depends(current_tenant)]
