"""What ``Client`` and ``AsyncClient`` share: settings, headers, the retry decision, waiting."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

from .retry import RetryPolicy

T = TypeVar("T")
Progress = Callable[[Any], None]
"""Called with each state seen while waiting (a ``Job``, ``Comparison`` or ``Study``)."""

DEFAULT_URL = "http://127.0.0.1:8000"
DEFAULT_TIMEOUT_S = 30.0


def client_headers(api_key: str | None) -> dict[str, str]:
    headers = {"User-Agent": f"babt-client/{_version()}", "Accept": "application/json"}
    if api_key:
        headers["Authorization"] = f"Bearer {api_key}"
    return headers


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("babt")
    except PackageNotFoundError:
        return "unknown"


@dataclass(frozen=True)
class PollSchedule:
    """Waiting polls every ``first_s``, growing by ``factor`` to ``max_s`` (a long solve is not
    polled ten times a second against the key's rate limit)."""

    first_s: float = 0.2
    factor: float = 1.5
    max_s: float = 2.0

    def next(self, current: float) -> float:
        return min(current * self.factor, self.max_s)


def request_kwargs(call: Any) -> dict[str, Any]:
    kwargs: dict[str, Any] = {"params": call.params, "headers": call.headers}
    if call.files is not None:
        kwargs.update(files=call.files, data=call.data)
    elif call.json is not None:
        kwargs["json"] = call.json
    return kwargs


def make_policy(retries: int | RetryPolicy | None) -> RetryPolicy:
    if isinstance(retries, RetryPolicy):
        return retries
    return RetryPolicy() if retries is None else RetryPolicy(retries=retries)
