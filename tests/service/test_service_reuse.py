"""A stored result is reused only within the tenant that made it: another tenant submitting the
same spec gets a solve of its own, not an answer in milliseconds that tells it someone ran that
configuration. In-process, the solve replaced by a stand-in. SQLite and PostgreSQL."""

from __future__ import annotations

import secrets
from types import SimpleNamespace
from typing import Any

import pytest
from svc_helpers import SHORT_SPEC

from service.db import Database
from service.engine import kinds, simulation
from service.engine.models import Result
from service.settings import Settings
from service.tenants.service import create_api_key


def context(db: Database, settings: Settings, tenant_id: int) -> kinds.JobContext:
    return kinds.JobContext(
        job_id="j",
        tenant_id=tenant_id,
        kind=simulation.KIND,
        payload={"spec": SHORT_SPEC},
        step=0,
        attempts=1,
        db=db,
        settings=settings.model_copy(update={"reuse_results": True}),
        progress=lambda _f, _s: None,
        cancelled=lambda: False,
    )


def test_results_are_reused_only_within_a_tenant(
    db: Database, settings: Settings, monkeypatch: pytest.MonkeyPatch
) -> None:
    import solver

    solves: list[Any] = []

    def fake_simulate(spec: Any, **_kw: Any) -> Any:
        solves.append(spec)
        return SimpleNamespace(summary={"fake": True}, histories=[])

    monkeypatch.setattr(solver, "simulate", fake_simulate)
    tenants = []
    for _ in range(2):
        with db.session(write=True) as session:
            t, _key = create_api_key(session, tenant_name=f"t-{secrets.token_hex(3)}")
            tenants.append(t.id)
    first = simulation.run(context(db, settings, tenants[0]))
    assert isinstance(first, kinds.Succeeded) and len(solves) == 1
    with db.session(write=True) as session:
        session.add(Result(kind=simulation.KIND, summary=first.summary, cache_key=first.cache_key))
        session.commit()
    again = simulation.run(context(db, settings, tenants[0]))
    assert isinstance(again, kinds.Reused) and len(solves) == 1
    other = simulation.run(context(db, settings, tenants[1]))
    assert isinstance(other, kinds.Succeeded) and len(solves) == 2
    assert other.cache_key != first.cache_key
