"""Schema by Alembic only: the migrations have one head, the migrated schema equals the models,
upgrades are idempotent, a round trip down and up works, and a schema newer than the code is
refused (serve, worker and /readyz). SQLite and PostgreSQL."""

from __future__ import annotations

import subprocess
import sys
import warnings
from importlib.resources import files
from pathlib import Path

import pytest
import sqlalchemy as sa
from alembic import command
from alembic.autogenerate import compare_metadata
from alembic.config import Config
from alembic.migration import MigrationContext
from alembic.script import ScriptDirectory
from svc_helpers import FAST, ROOT, extra_pg_database, worker_env

from service.db import Base, Database
from service.migrate import (
    SchemaError,
    alembic_config,
    head_revision,
    schema_state,
    upgrade_to_head,
)
from service.models import load_all_models
from service.settings import Settings


@pytest.fixture(params=["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)])
def settings(request: pytest.FixtureRequest, tmp_path: Path) -> Settings:
    """A database of its own, not yet migrated (these tests change the schema)."""
    if request.param == "sqlite":
        url = f"sqlite:///{tmp_path / 'scratch.db'}"
    else:
        url = extra_pg_database("mig")
    return Settings(database_url=url, **{k[5:].lower(): v for k, v in FAST.items()})


def test_the_migrations_have_exactly_one_head() -> None:
    script = ScriptDirectory.from_config(alembic_config())
    assert len(script.get_heads()) == 1, script.get_heads()
    files_ = [p for p in Path(script.versions).glob("*.py") if p.name != "__init__.py"]
    assert len(list(script.walk_revisions())) == len(files_)  # every file is on the one line
    # The service finds the top-level package by import, and alembic.ini names the same one.
    package_dir = Path(str(files("migrations")))
    assert Path(script.dir).resolve() == package_dir.resolve() == (ROOT / "migrations").resolve()
    authoring = ScriptDirectory.from_config(Config(str(ROOT / "alembic.ini")))
    assert Path(authoring.dir).resolve() == package_dir.resolve()


def test_migrations_make_exactly_the_models_schema(settings: Settings) -> None:
    db = Database(settings)
    try:
        with db.engine.connect() as conn:
            assert schema_state(conn) in ("empty", "head")
        assert upgrade_to_head(db) == head_revision()
        assert upgrade_to_head(db) == head_revision()  # idempotent
        load_all_models()
        with db.engine.connect() as conn:
            ctx = MigrationContext.configure(conn, opts={"compare_type": True})
            assert compare_metadata(ctx, Base.metadata) == []
            assert schema_state(conn) == "head"
            if db.dialect == "sqlite":
                assert conn.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
                assert conn.exec_driver_sql("PRAGMA busy_timeout").scalar() > 0
    finally:
        db.dispose()


def test_downgrade_and_upgrade_round_trip(settings: Settings) -> None:
    db = Database(settings)
    try:
        upgrade_to_head(db)
        with db.writer.connect() as conn:
            cfg = alembic_config()
            cfg.attributes["connection"] = conn
            command.downgrade(cfg, "base")
            conn.commit()
        with db.engine.connect() as conn:
            assert "jobs" not in sa.inspect(conn).get_table_names()
        upgrade_to_head(db)
        with db.engine.connect() as conn:
            assert "jobs" in sa.inspect(conn).get_table_names()
    finally:
        db.dispose()


@pytest.mark.slow  # starts serve and worker processes
def test_a_newer_schema_is_refused(settings: Settings) -> None:
    from fastapi.testclient import TestClient

    from service.app import create_app

    db = Database(settings)
    try:
        upgrade_to_head(db)
        with db.engine.begin() as conn:
            conn.execute(sa.text("UPDATE alembic_version SET version_num = 'f00d'"))
        try:
            upgrade_to_head(db)
        except SchemaError as exc:
            assert "newer than this code" in str(exc)
        else:
            raise AssertionError("a newer schema was accepted")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            r = TestClient(create_app(settings, db)).get("/readyz")
        assert r.status_code == 503 and r.json()["type"] == "/problems/schema-not-at-head"
        for argv in (["worker"], ["serve", "--workers", "0"], ["keys", "create", "--tenant", "x"]):
            out = subprocess.run(
                [sys.executable, "-m", "service.cli", *argv],
                cwd=ROOT,
                env=worker_env(settings.database_url),
                capture_output=True,
                text=True,
                timeout=60,
            )
            assert out.returncode == 2, (argv, out.stderr)
            assert out.stderr.strip().splitlines()[-1].startswith(f"babt {argv[0]}: database")
    finally:
        db.dispose()
