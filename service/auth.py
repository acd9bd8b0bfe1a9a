"""API keys: ``Authorization: Bearer <key>``; each key belongs to one tenant.

A key found in the database is remembered in this process for ``CACHE_SECONDS`` (it saves a
query on every request); an unknown key is always looked up, so a new key works at once. A key
revoked in the database stops working within that time.

Each request with a valid key takes a token from the key's bucket (``limits.RateLimiter`` on
``app.state.rate_limiter``, ``BABT_RATE_LIMIT_PER_S`` and ``BABT_RATE_LIMIT_BURST``); an empty
bucket is a 429 problem+json with ``Retry-After`` in whole seconds.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, Header, Request
from sqlalchemy.orm import Session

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
    request: Request, session: ReadSession, authorization: Annotated[str | None, Header()] = None
) -> TenantRef:
    """The tenant of the presented key; 401 problem+json without a valid one, 429 when the
    key's requests exceed the rate limit."""
    digest, ref = _authenticate(session, authorization)
    limiter = getattr(request.app.state, "rate_limiter", None)
    if limiter is None:
        return ref
    wait_s = limiter.take(digest)
    if wait_s > 0:
        retry_s = max(1, math.ceil(wait_s))
        raise Problem(
            429,
            f"more than {limiter.burst} requests at once or {limiter.rate_per_s:g} per second "
            f"with this API key; retry in {retry_s} s",
            slug="rate-limited",
            title="Too many requests",
            headers={"Retry-After": str(retry_s)},
        )
    return ref


def key_holder(
    session: ReadSession, authorization: Annotated[str | None, Header()] = None
) -> TenantRef:
    """The tenant of the presented key, as ``current_tenant`` but taking no token."""
    return _authenticate(session, authorization)[1]


def _authenticate(session: Session, authorization: str | None) -> tuple[str, TenantRef]:
    """(the key's digest, its tenant); 401 problem+json without a valid key."""
    scheme, _, key = (authorization or "").partition(" ")
    if scheme.lower() != "bearer" or not key.strip():
        raise Problem(
            401, "send 'Authorization: Bearer <API key>'", slug="unauthorized", headers=_CHALLENGE
        )
    digest = hash_key(key.strip())
    now = time.monotonic()
    hit = _cache.get(digest)
    if hit is not None and hit[0] > now:
        return digest, hit[1]
    tenant = tenant_for_key(session, key=key.strip())
    if tenant is None:
        raise Problem(401, "unknown or revoked API key", slug="unauthorized", headers=_CHALLENGE)
    ref = TenantRef(tenant.id, tenant.name)
    with _cache_lock:
        if len(_cache) >= _CACHE_MAX:
            _cache.clear()
        _cache[digest] = (now + CACHE_SECONDS, ref)
    return digest, ref


CurrentTenant = Annotated[TenantRef, Depends(current_tenant)]
