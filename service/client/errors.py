"""Exceptions of the client: every non-2xx answer is a ``BabtError`` carrying its problem+json.

The API answers errors as RFC 9457 problem details (``type``, ``title``, ``status``, ``detail``
and, for a rejected body, ``errors: [{"field", "message"}]``); each status has its subclass so
that callers can catch what they handle (``except ValidationFailed``) and read the rest.
"""

from __future__ import annotations

from typing import Any

import httpx


class BabtError(Exception):
    """A non-2xx answer of the service, with the fields of its problem+json."""

    def __init__(
        self,
        status: int,
        *,
        type: str = "about:blank",
        title: str = "",
        detail: str = "",
        errors: list[dict[str, Any]] | None = None,
        problem: dict[str, Any] | None = None,
        method: str = "",
        url: str = "",
    ) -> None:
        self.status = status
        self.type = type
        self.title = title
        self.detail = detail
        self.errors = errors or []
        self.problem = problem or {}
        self.method = method
        self.url = url
        where = f"{method} {url}: " if method else ""
        super().__init__(f"{where}{status} {title}: {detail}".rstrip(": "))


class BadRequest(BabtError):
    """400: a body that is not JSON, and the like."""


class Unauthorized(BabtError):
    """401: no key, or a key that is not (or no longer) valid."""


class NotFound(BabtError):
    """404: no such resource for this tenant."""


class Conflict(BabtError):
    """409: not in a state for this (a result asked of a job that has not succeeded, a
    measurement still in use)."""


class ValidationFailed(BabtError):
    """422: the request broke a rule; ``errors`` names each field."""


class RateLimited(BabtError):
    """429 after the retries ran out."""


class ServiceUnavailable(BabtError):
    """503 after the retries ran out (database down, too many uploads at once)."""


class ServerError(BabtError):
    """Another 5xx."""


class ConnectionFailed(BabtError):
    """No answer at all (connection refused, reset or timed out) after the retries ran out."""


class WaitTimeout(TimeoutError):
    """``wait`` gave up before the job (or comparison, study) ended; ``last`` is what it saw."""

    def __init__(self, what: str, timeout_s: float, last: Any) -> None:
        super().__init__(f"{what} had not ended after {timeout_s:g} s")
        self.last = last


_BY_STATUS: dict[int, type[BabtError]] = {
    400: BadRequest,
    401: Unauthorized,
    404: NotFound,
    409: Conflict,
    422: ValidationFailed,
    429: RateLimited,
    503: ServiceUnavailable,
}


def error_for(response: httpx.Response) -> BabtError:
    """The exception for a non-2xx ``response``, its problem+json read when it has one."""
    try:
        body = response.json()
    except ValueError:
        body = None
    problem: dict[str, Any] = body if isinstance(body, dict) else {}
    status = response.status_code
    cls = _BY_STATUS.get(status) or (ServerError if status >= 500 else BabtError)
    errors = problem.get("errors")
    return cls(
        status,
        type=str(problem.get("type", "about:blank")),
        title=str(problem.get("title", response.reason_phrase)),
        detail=str(problem.get("detail", "" if problem else response.text[:500])),
        errors=errors if isinstance(errors, list) else [],
        problem=problem,
        method=response.request.method,
        url=str(response.request.url),
    )


def connection_failed(exc: httpx.TransportError, method: str, url: str) -> ConnectionFailed:
    return ConnectionFailed(
        0,
        type="/problems/connection-failed",
        title="Connection failed",
        detail=f"{type(exc).__name__}: {exc}",
        method=method,
        url=url,
    )
