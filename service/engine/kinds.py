"""Job kinds: a registry of handler functions and the context a handler gets.

A kind is a name and one function ``handler(ctx) -> Succeeded | Reused | Spawn``. A handler that
needs other jobs returns ``Spawn``: the children are queued, this job waits without holding a
worker, and when the last child ends the job is queued again with ``ctx.step`` advanced, so a
continuation reads its children's results through ``ctx.children()``. No worker ever blocks on
another job. Raise ``PermanentFailure`` (or let ``solver.errors.SolverError`` out) for a
deterministic failure (no retry); any other exception is retried up to ``BABT_MAX_ATTEMPTS``.
The outcomes live in ``outcomes`` and are re-exported here, so a kind module needs only this one.

New kinds (comparison, diagnosis, study revision) call ``register`` from their own module and
add that module to ``BUILTIN_KIND_MODULES``; tests and plugins list theirs in
``BABT_KIND_MODULES``.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from . import results
from .outcomes import ChildJob, JobCancelled, Outcome, PermanentFailure, Reused, Spawn, Succeeded

if TYPE_CHECKING:
    from ..db import Database
    from ..settings import Settings

__all__ = [
    "BUILTIN_KIND_MODULES",
    "ChildJob",
    "Handler",
    "JobCancelled",
    "JobContext",
    "JobKind",
    "Outcome",
    "PermanentFailure",
    "Reused",
    "Spawn",
    "Succeeded",
    "get",
    "load",
    "names",
    "register",
]

BUILTIN_KIND_MODULES = (
    "service.engine.simulation",
    "service.comparisons.kind",
    "service.sweeps.kind",
)


@dataclass
class JobContext:
    """What a handler sees of its job; ``progress`` and ``cancelled`` are safe to call often."""

    job_id: str
    tenant_id: int
    kind: str
    payload: dict[str, Any]
    step: int
    attempts: int
    db: Database
    settings: Settings
    progress: Callable[[float, str], None]
    cancelled: Callable[[], bool]

    def children(self) -> list[dict[str, Any]]:
        """Child jobs, oldest first: ``{"id", "kind", "status", "result_id", "error"}``."""
        return results.children_of(self.db, self.job_id)

    def result_summary(self, result_id: int) -> dict[str, Any]:
        return results.result_summary(self.db, result_id)


Handler = Callable[[JobContext], Outcome]


@dataclass(frozen=True)
class JobKind:
    name: str
    handler: Handler


_REGISTRY: dict[str, JobKind] = {}


def register(name: str, handler: Handler) -> None:
    """Register (or replace) the handler of a kind."""
    _REGISTRY[name] = JobKind(name, handler)


def get(name: str) -> JobKind:
    return _REGISTRY[name]


def names() -> list[str]:
    return sorted(_REGISTRY)


def load(extra_modules: str | Sequence[str] = ()) -> list[str]:
    """Import the built-in kind modules and ``extra_modules`` (comma-separated or a list)."""
    if isinstance(extra_modules, str):
        extra_modules = [m.strip() for m in extra_modules.split(",") if m.strip()]
    for module in (*BUILTIN_KIND_MODULES, *extra_modules):
        importlib.import_module(module)
    return names()
