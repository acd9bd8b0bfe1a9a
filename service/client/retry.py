"""When and how long the client waits before sending a request again.

Retried: 429 (rate limited) and 503 (database unavailable, too many uploads) answers, and
requests that got no answer (``httpx.TransportError``: refused, reset, timed out). The wait is
exponential with full jitter, ``uniform(0, min(cap, base * 2**attempt))``, or the server's
``Retry-After`` (seconds or an HTTP date) when it sends one, plus up to 10 % jitter so that
clients told the same second do not return together. Every POST the client sends carries an
``Idempotency-Key``, so a retried create answers the resource the first attempt made.
"""

from __future__ import annotations

import email.utils
import random
import time
from dataclasses import dataclass, field

import httpx

RETRY_STATUSES = frozenset({429, 503})


@dataclass(frozen=True)
class RetryPolicy:
    """``retries`` further attempts after the first; waits from ``base_s`` doubling to ``cap_s``."""

    retries: int = 5
    base_s: float = 0.25
    cap_s: float = 30.0
    rng: random.Random = field(default_factory=random.Random, compare=False, repr=False)

    def should_retry(self, attempt: int, response: httpx.Response | None) -> bool:
        """After attempt number ``attempt`` (0 the first): a retryable answer or no answer."""
        if attempt >= self.retries:
            return False
        return response is None or response.status_code in RETRY_STATUSES

    def delay_s(self, attempt: int, response: httpx.Response | None) -> float:
        """Seconds to wait before attempt ``attempt + 1``."""
        told = retry_after_s(response) if response is not None else None
        if told is not None:
            return min(told, self.cap_s) * (1.0 + 0.1 * self.rng.random())
        return self.rng.uniform(0.0, min(self.cap_s, self.base_s * 2.0**attempt))


def retry_after_s(response: httpx.Response) -> float | None:
    """The ``Retry-After`` header in seconds (delta-seconds or an HTTP date), else None."""
    value = response.headers.get("retry-after")
    if not value:
        return None
    value = value.strip()
    try:
        return max(float(value), 0.0)
    except ValueError:
        pass
    try:
        when = email.utils.parsedate_to_datetime(value)
    except (TypeError, ValueError):
        return None
    return max(when.timestamp() - time.time(), 0.0)
