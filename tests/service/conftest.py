"""Fixtures for the service tests: each test runs on SQLite and on PostgreSQL.

The PostgreSQL runs are also marked ``slow``: the fast loop (``pytest -m "not slow"``) runs the
service tests on SQLite only, ``make test`` on both.

PostgreSQL: ``BABT_TEST_POSTGRES_URL`` names a database to use (``.ci/run`` creates a fresh one
per run); without it a fresh database is made on 127.0.0.1:5432 and dropped at the end. When the
server cannot be reached the PostgreSQL tests are skipped, and the run says so loudly.
"""

from __future__ import annotations

import secrets
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from svc_helpers import (
    FAST,
    SHORT_SPEC,
    TINY_CSV,
    WorkerProcess,
    auth,
    pg_cleanup,
    pg_probe,
    pg_state,
)

from service.db import Database
from service.migrate import upgrade_to_head
from service.settings import Settings
from service.tenants.service import create_api_key

TABLES = ("histories", "jobs", "results", "api_keys", "tenants", "workers")


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    pg_cleanup()


def pytest_terminal_summary(terminalreporter: Any) -> None:
    reason = pg_state.get("reason")
    if reason:
        terminalreporter.write_sep("!", "POSTGRESQL SERVICE TESTS WERE SKIPPED", red=True)
        terminalreporter.write_line(reason, red=True)
    elif "url" in pg_state:
        terminalreporter.write_line(f"service tests ran on SQLite and on {pg_state['url']}")


@pytest.fixture(
    params=["sqlite", pytest.param("postgres", marks=[pytest.mark.postgres, pytest.mark.slow])]
)
def database_url(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[str]:
    """A database at the head migration, empty, for one test."""
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path / 'babt.db'}"
        return
    url, reason = pg_probe()
    if url is None:
        pytest.skip(reason or "PostgreSQL unavailable")
    db = Database(Settings(database_url=url))
    upgrade_to_head(db)
    with db.engine.begin() as conn:
        conn.exec_driver_sql(f"TRUNCATE {', '.join(TABLES)} RESTART IDENTITY CASCADE")
    db.dispose()
    yield url


@pytest.fixture
def settings(database_url: str) -> Settings:
    return Settings(
        database_url=database_url,
        **{k.removeprefix("BABT_").lower(): v for k, v in FAST.items()},
    )


@pytest.fixture
def db(settings: Settings) -> Iterator[Database]:
    database = Database(settings)
    upgrade_to_head(database)
    yield database
    database.dispose()


@pytest.fixture
def tenant(db: Database) -> tuple[int, str]:
    """(tenant id, API key) of a fresh tenant."""
    with db.session(write=True) as session:
        t, key = create_api_key(session, tenant_name=f"t-{secrets.token_hex(3)}")
    return t.id, key


@pytest.fixture
def client(db: Database, settings: Settings) -> Iterator[Any]:
    from fastapi.testclient import TestClient

    from service.app import create_app

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        with TestClient(create_app(settings, db)) as c:
            yield c


@pytest.fixture
def ids(client: Any, tenant: tuple[int, str]) -> dict[str, str]:
    """A stored measurement and a study on it, for routes that need existing resources."""
    h = auth(tenant[1])
    r = client.post("/v1/measurements", files={"file": ("m.csv", TINY_CSV)}, headers=h)
    assert r.status_code == 201, r.text
    m = r.json()["id"]
    r = client.post("/v1/studies", json={"measurement_id": m, "spec": SHORT_SPEC}, headers=h)
    assert r.status_code == 201, r.text
    return {"measurement": m, "study": r.json()["id"]}


@pytest.fixture
def start_workers(database_url: str, tmp_path: Path) -> Iterator[Callable[..., WorkerProcess]]:
    started: list[WorkerProcess] = []

    def start(concurrency: int = 1, **env: str) -> WorkerProcess:
        w = WorkerProcess(database_url, concurrency, tmp_path / f"workers{len(started)}.log", **env)
        started.append(w)
        return w

    yield start
    for w in started:
        w.stop()
