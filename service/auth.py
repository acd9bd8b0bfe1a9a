"""API keys: ``Authorization: Bearer <key>``; each key belongs to one tenant.

A key found in the database is remembered in this process for ``CACHE_SECONDS`` (it saves a
query on every request); an unknown key is always looked up, so a new key works at once. A key
revoked in the database stops working within that time.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, Header

from .deps import ReadSession
from .problems import Problem
from .tenants.service import hash_key, tenant_for_key

_CHALLENGE = {"WWW-Authenticate": 'Bearer realm="babt"'}
CACHE_SECONDS = 5.0
_CACHE_MAX = 10_000
_cache: dict[str, tuple[float, TenantRef]] = {}
_cache_lock = threading.Lock()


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
    digest = hash_key(key.strip())
    now = time.monotonic()
    hit = _cache.get(digest)
    if hit is not None and hit[0] > now:
        return hit[1]
    tenant = tenant_for_key(session, key=key.strip())
    if tenant is None:
        raise Problem(401, "unknown or revoked API key", slug="unauthorized", headers=_CHALLENGE)
    ref = TenantRef(tenant.id, tenant.name)
    with _cache_lock:
        if len(_cache) >= _CACHE_MAX:
            _cache.clear()
        _cache[digest] = (now + CACHE_SECONDS, ref)
    return ref


CurrentTenant = Annotated[TenantRef, Depends(current_tenant)]
