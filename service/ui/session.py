"""Who is signed in to the pages: an API key's id and a CSRF token in a signed session cookie.

Signing in takes an API key (a form) and checks it as the API does (``auth.key_holder``). The
cookie (Starlette's ``SessionMiddleware``, signed with itsdangerous: readable by its holder,
not forgeable) holds only the key's id and a CSRF token, never the key. Every page request
looks the key up again by id (remembered in this process for ``auth.CACHE_SECONDS``, as the
API remembers keys), so a revoked or rotated key ends its sessions within that time, and takes
a token from the key's own rate-limit bucket (``limits.RateLimiter``, keyed by the key's
SHA-256 as the API's requests are), so pages and API calls share one limit.

The cookie's secret is ``BABT_UI_SESSION_SECRET``; when it is not set, each API process makes
a random one when it starts, so sessions end when the process restarts (and several API
processes behind one address need the setting). The cookie is ``HttpOnly``, ``SameSite=Lax``,
scoped to ``/ui``, and ``Secure`` on requests that arrive over https.
"""

from __future__ import annotations

import math
import secrets
import threading
import time
from dataclasses import dataclass
from typing import Annotated, Any

import sqlalchemy as sa
from fastapi import Depends, Request
from pydantic_settings import BaseSettings, SettingsConfigDict
from sqlalchemy.orm import Session
from starlette.middleware.sessions import SessionMiddleware
from starlette.types import ASGIApp, Receive, Scope, Send

from ..auth import CACHE_SECONDS, TenantRef
from ..deps import ReadSession
from ..tenants.models import ApiKey, Tenant

COOKIE = "babt_ui"
SESSION_HOURS = 12
CSRF_FIELD = "csrf_token"
_cache: dict[int, tuple[float, SignedIn | None]] = {}
_cache_lock = threading.Lock()
_CACHE_MAX = 10_000


class UiSettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="BABT_UI_", extra="ignore")

    session_secret: str = ""
    """Signs the pages' session cookie; empty: a random secret per API process."""


@dataclass(frozen=True)
class SignedIn:
    """A page request's key: its id, its tenant, and the digest its rate limit is kept by."""

    key_id: int
    key_sha256: str
    key_prefix: str
    tenant: TenantRef
    csrf: str = ""


class SignInRequired(Exception):
    """No session, or its key is no longer valid: the page answers with the sign-in form."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message


class RateLimited(Exception):
    def __init__(self, retry_s: int) -> None:
        super().__init__(f"retry in {retry_s} s")
        self.retry_s = retry_s


class CsrfRefused(Exception):
    """A POST whose form does not carry the session's CSRF token."""


class SchemeSessions:
    """``SessionMiddleware`` whose cookie is ``Secure`` exactly when the request came over
    https (two instances over the same app; the scheme picks one)."""

    def __init__(self, app: ASGIApp, secret: str) -> None:
        common: dict[str, Any] = {
            "secret_key": secret,
            "session_cookie": COOKIE,
            "max_age": SESSION_HOURS * 3600,
            "path": "/ui",
            "same_site": "lax",
        }
        self.plain = SessionMiddleware(app, https_only=False, **common)
        self.secure = SessionMiddleware(app, https_only=True, **common)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or not scope["path"].startswith("/ui"):
            scope.setdefault("session", {})
            await self.plain.app(scope, receive, send)
            return
        chosen = self.secure if scope.get("scheme") == "https" else self.plain
        await chosen(scope, receive, send)


def session_secret() -> str:
    return UiSettings().session_secret or secrets.token_urlsafe(32)


def key_of(session: Session, key_id: int) -> SignedIn | None:
    """The unrevoked key ``key_id`` with its tenant (None when revoked or unknown), looked up
    at most every ``auth.CACHE_SECONDS`` per key in this process."""
    now = time.monotonic()
    hit = _cache.get(key_id)
    if hit is not None and hit[0] > now:
        return hit[1]
    row = session.execute(
        sa.select(ApiKey.id, ApiKey.key_sha256, ApiKey.prefix, Tenant.id, Tenant.name)
        .join(Tenant, Tenant.id == ApiKey.tenant_id)
        .where(ApiKey.id == key_id, ApiKey.revoked_at.is_(None))
    ).first()
    found = None if row is None else SignedIn(row[0], row[1], row[2], TenantRef(row[3], row[4]))
    with _cache_lock:
        if len(_cache) >= _CACHE_MAX:
            _cache.clear()
        _cache[key_id] = (now + CACHE_SECONDS, found)
    return found


def key_id_for(session: Session, digest: str) -> int | None:
    return session.scalar(sa.select(ApiKey.id).where(ApiKey.key_sha256 == digest))


def start(request: Request, key_id: int) -> None:
    """A fresh session for ``key_id`` (a new CSRF token: none from before signing in holds)."""
    request.session.clear()
    request.session.update({"key_id": key_id, "csrf": secrets.token_urlsafe(24)})


def csrf_token(request: Request) -> str:
    """The session's CSRF token (made when the session has none, e.g. on the sign-in form)."""
    token = request.session.get("csrf")
    if not isinstance(token, str) or not token:
        token = secrets.token_urlsafe(24)
        request.session["csrf"] = token
    return token


def check_csrf(request: Request, sent: Any) -> None:
    expected = request.session.get("csrf")
    if not isinstance(sent, str) or not isinstance(expected, str) or not expected:
        raise CsrfRefused()
    if not secrets.compare_digest(sent.encode(), expected.encode()):
        raise CsrfRefused()


def signed_in(request: Request, session: ReadSession) -> SignedIn:
    """The page's key (re-validated), after taking a token from its rate-limit bucket."""
    key_id = request.session.get("key_id")
    if not isinstance(key_id, int):
        raise SignInRequired("Sign in with an API key to see this page.")
    found = key_of(session, key_id)
    if found is None:
        request.session.clear()
        raise SignInRequired(
            "The API key of this session was revoked or rotated; sign in with a valid key."
        )
    limiter = getattr(request.app.state, "rate_limiter", None)
    if limiter is not None:
        wait_s = limiter.take(found.key_sha256)
        if wait_s > 0:
            raise RateLimited(max(1, math.ceil(wait_s)))
    return SignedIn(
        found.key_id, found.key_sha256, found.key_prefix, found.tenant, csrf_token(request)
    )


CurrentUser = Annotated[SignedIn, Depends(signed_in)]
