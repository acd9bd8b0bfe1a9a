"""Limits of one API process: request bodies, requests per API key, uploads read at once.

``BodyLimit`` is pure ASGI middleware: 413 problem+json before the body is parsed. A declared
``Content-Length`` over the limit is refused at once; a chunked body is counted as it arrives
and cut off when it passes the limit. Routes that take uploads get their own limit by path
prefix (``limits``), the rest the default (1 MiB: a spec is a few kB).

``RateLimiter`` holds a token bucket per API key (``auth.current_tenant`` takes a token per
request); ``UploadSlots`` counts the measurement uploads being read. Both live in this process
(``app.state``): with several API processes each has its own.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from .problems import problem_response


class BodyTooLarge(StarletteHTTPException):
    """Raised from ``receive`` (an HTTPException so that FastAPI's body reader passes it on)."""

    def __init__(self, limit: int) -> None:
        super().__init__(413, f"the request body is larger than {limit} bytes")


class BodyLimit:
    def __init__(
        self, app: ASGIApp, *, default_bytes: int, limits: dict[str, int] | None = None
    ) -> None:
        self.app = app
        self.default_bytes = default_bytes
        self.limits = sorted((limits or {}).items(), key=lambda kv: -len(kv[0]))

    def limit_for(self, path: str) -> int:
        for prefix, limit in self.limits:
            if path.startswith(prefix):
                return limit
        return self.default_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        limit = self.limit_for(scope["path"])
        declared = _content_length(scope)
        if declared is not None and declared > limit:
            await self._refuse(scope, receive, send, limit)
            return
        received = 0
        started = False

        async def counting_receive() -> Message:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > limit:
                    raise BodyTooLarge(limit)
            return message

        async def tracking_send(message: Message) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, counting_receive, tracking_send)
        except BodyTooLarge:
            if not started:
                await self._refuse(scope, receive, send, limit)

    async def _refuse(self, scope: Scope, receive: Receive, send: Send, limit: int) -> None:
        response = problem_response(
            413,
            f"the request body is larger than {limit} bytes",
            instance=scope["path"],
            slug="body-too-large",
            headers={"Connection": "close"},
        )
        await response(scope, receive, send)


def _content_length(scope: Scope) -> int | None:
    headers: Any = scope.get("headers", [])
    for name, value in headers:
        if name == b"content-length":
            try:
                return int(value)
            except ValueError:
                return None
    return None


class RateLimiter:
    """Token buckets by key: ``burst`` tokens each, refilled at ``rate_per_s``; a request takes
    one. A rate or burst of 0 turns the limit off."""

    MAX_KEYS = 10_000

    def __init__(
        self, rate_per_s: float, burst: int, clock: Callable[[], float] = time.monotonic
    ) -> None:
        self.rate_per_s = rate_per_s
        self.burst = burst
        self.enabled = rate_per_s > 0 and burst > 0
        self._clock = clock
        self._buckets: dict[str, tuple[float, float]] = {}  # key: (tokens, when counted)
        self._lock = threading.Lock()

    def take(self, key: str) -> float:
        """0 when ``key`` may go ahead (its token taken), else the seconds until it may."""
        if not self.enabled:
            return 0.0
        now = self._clock()
        with self._lock:
            tokens, then = self._buckets.get(key, (float(self.burst), now))
            tokens = min(float(self.burst), tokens + (now - then) * self.rate_per_s)
            if tokens >= 1.0:
                if key not in self._buckets and len(self._buckets) >= self.MAX_KEYS:
                    self._forget_full(now)
                self._buckets[key] = (tokens - 1.0, now)
                return 0.0
            self._buckets[key] = (tokens, now)
            return (1.0 - tokens) / self.rate_per_s

    def _forget_full(self, now: float) -> None:
        """Drop the buckets that have refilled (the same as no bucket); all, if none has."""
        full = [
            k
            for k, (tokens, then) in self._buckets.items()
            if tokens + (now - then) * self.rate_per_s >= self.burst
        ]
        for k in full or list(self._buckets):
            del self._buckets[k]


class UploadSlots:
    """At most ``limit`` uploads read at once (0: no limit); ``acquire`` never waits."""

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.in_use = 0
        self._lock = threading.Lock()

    def acquire(self) -> bool:
        with self._lock:
            if self.limit and self.in_use >= self.limit:
                return False
            self.in_use += 1
            return True

    def release(self) -> None:
        with self._lock:
            self.in_use = max(self.in_use - 1, 0)
