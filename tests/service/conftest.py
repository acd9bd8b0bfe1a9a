"""Fixtures for the service tests: each test runs on SQLite and on PostgreSQL.

PostgreSQL: ``BABT_TEST_POSTGRES_URL`` names a database to use (``.ci/run`` creates a fresh one
per run); without it a fresh database is made on 127.0.0.1:5432 and dropped at the end. When the
server cannot be reached the PostgreSQL tests are skipped, and the run says so loudly.
"""

from __future__ import annotations

import os
import secrets
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import sqlalchemy as sa
from sqlalchemy.engine import make_url
from svc_helpers import FAST, WorkerProcess

from service.db import Database
from service.migrate import upgrade_to_head
from service.settings import Settings
from service.tenants.service import create_api_key

DEFAULT_PG = "postgresql+psycopg://postgres@127.0.0.1:5432/postgres"
TABLES = ("histories", "jobs", "results", "api_keys", "tenants")

_pg_state: dict[str, Any] = {}


def _pg_probe() -> tuple[str | None, str | None]:
    """(url of the test database, reason it is unavailable)."""
    if "url" in _pg_state or "reason" in _pg_state:
        return _pg_state.get("url"), _pg_state.get("reason")
    given = os.environ.get("BABT_TEST_POSTGRES_URL")
    base = make_url(given or DEFAULT_PG)
    try:
        admin = sa.create_engine(
            base.set(database="postgres"),
            isolation_level="AUTOCOMMIT",
            connect_args={"connect_timeout": 3},
        )
        with admin.connect() as conn:
            if given:
                url = base
            else:
                name = f"babt_test_{os.getpid()}_{secrets.token_hex(3)}"
                conn.exec_driver_sql(f'CREATE DATABASE "{name}"')
                _pg_state["created"] = name
                url = base.set(database=name)
        _pg_state["admin"] = admin
        _pg_state["url"] = url.render_as_string(hide_password=False)
    except Exception as exc:  # server not reachable: skip loudly
        _pg_state["reason"] = f"PostgreSQL at {base.host}:{base.port} unreachable: {exc}"
    return _pg_state.get("url"), _pg_state.get("reason")


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    admin = _pg_state.get("admin")
    name = _pg_state.get("created")
    if admin is not None and name:
        with admin.connect() as conn:
            conn.exec_driver_sql(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')
    if admin is not None:
        admin.dispose()


def pytest_terminal_summary(terminalreporter: Any) -> None:
    reason = _pg_state.get("reason")
    if reason:
        terminalreporter.write_sep("!", "POSTGRESQL SERVICE TESTS WERE SKIPPED", red=True)
        terminalreporter.write_line(reason, red=True)
    elif "url" in _pg_state:
        terminalreporter.write_line(f"service tests ran on SQLite and on {_pg_state['url']}")


def admin_engine() -> sa.Engine:
    return _pg_state["admin"]


@pytest.fixture(params=["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)])
def database_url(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[str]:
    """A database at the head migration, empty, for one test."""
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path / 'babt.db'}"
        return
    url, reason = _pg_probe()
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
def start_workers(database_url: str, tmp_path: Path) -> Iterator[Callable[..., WorkerProcess]]:
    started: list[WorkerProcess] = []

    def start(concurrency: int = 1, **env: str) -> WorkerProcess:
        w = WorkerProcess(database_url, concurrency, tmp_path / f"workers{len(started)}.log", **env)
        started.append(w)
        return w

    yield start
    for w in started:
        w.stop()
