"""Fixtures for the page tests: an app over a fresh SQLite database, tenants with keys, and a
client signed in to the pages. The service tests' helpers (``tests/service/svc_helpers.py``)
and their measurement and study data are reused from there."""

from __future__ import annotations

import secrets
import sys
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

SERVICE_TESTS = Path(__file__).resolve().parents[1] / "service"
if str(SERVICE_TESTS) not in sys.path:
    sys.path.insert(0, str(SERVICE_TESTS))

from svc_helpers import FAST  # noqa: E402

from service.db import Database  # noqa: E402
from service.migrate import upgrade_to_head  # noqa: E402
from service.settings import Settings  # noqa: E402
from service.tenants.service import create_api_key  # noqa: E402


@pytest.fixture
def settings(tmp_path: Path) -> Settings:
    return Settings(
        database_url=f"sqlite:///{tmp_path / 'babt.db'}",
        **{k.removeprefix("BABT_").lower(): v for k, v in FAST.items()},
    )


@pytest.fixture
def db(settings: Settings) -> Iterator[Database]:
    database = Database(settings)
    upgrade_to_head(database)
    yield database
    database.dispose()


@pytest.fixture
def make_tenant(db: Database) -> Callable[[], tuple[int, str]]:
    def make() -> tuple[int, str]:
        with db.session(write=True) as session:
            t, key = create_api_key(session, tenant_name=f"t-{secrets.token_hex(3)}")
        return t.id, key

    return make


@pytest.fixture
def app(db: Database, settings: Settings) -> Any:
    from service.app import create_app

    return create_app(settings, db)


@pytest.fixture
def new_client(app: Any) -> Iterator[Callable[[], Any]]:
    from fastapi.testclient import TestClient

    made: list[Any] = []

    def make() -> Any:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            c = TestClient(app)
            c.__enter__()
        made.append(c)
        return c

    yield make
    for c in made:
        c.__exit__(None, None, None)
