"""What a job's handler returns (or raises): the queue stores these, the worker routes them.

``Succeeded`` carries the result to store, ``Reused`` points at an existing result with the same
cache key, ``Spawn`` queues child jobs and parks the job until they end. ``PermanentFailure``
fails a job at once; ``JobCancelled`` says the handler stopped because it was told to.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from solver.result import Histories


@dataclass
class Succeeded:
    """A finished job: its summary (the result JSON) and optional per-shot histories."""

    summary: dict[str, Any]
    histories: Sequence[Histories] = ()
    cache_key: str | None = None
    spec_sha256: str | None = None
    solver_version: str | None = None
    plugin_versions: dict[str, str] = field(default_factory=dict)
    wall_s: float = 0.0


@dataclass
class Reused:
    """The job's answer is an existing result (same cache key)."""

    result_id: int


@dataclass
class ChildJob:
    kind: str
    payload: dict[str, Any]
    spec_sha256: str | None = None


@dataclass
class Spawn:
    """Queue ``children`` and continue at ``next_step`` once every child has ended."""

    children: list[ChildJob]
    next_step: int
    stage: str = "waiting for child jobs"


Outcome = Succeeded | Reused | Spawn


class PermanentFailure(Exception):
    """A deterministic failure: the job fails at once, without retries."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason
        self.detail = detail


class JobCancelled(Exception):
    """Raised by a handler that saw ``ctx.cancelled()`` answer True."""
