"""Schema management on start: upgrade to the latest migration, refuse a newer schema.

The migrations are the top-level ``migrations`` package, installed beside ``service``; Alembic
finds it by import (``migrations:.``), so an installed ``babt`` upgrades its database from
whatever directory it runs in.

Several processes may start at once against one PostgreSQL (many worker hosts): the upgrade
runs under a transaction-level advisory lock, so one migrates and the others find it done.
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy.engine import Connection, make_url

from .db import Database

SCRIPT_LOCATION = "migrations:."  # the ``migrations`` package, resolved by importlib
_ADVISORY_LOCK_ID = 0x62616274  # "babt"


class SchemaError(RuntimeError):
    """The database's schema is not one this code can use (newer than the code, or unknown)."""


def alembic_config() -> Config:
    """The Alembic configuration the service runs with (alembic.ini is only for authoring)."""
    cfg = Config()
    cfg.set_main_option("script_location", SCRIPT_LOCATION)
    return cfg


def script_directory() -> ScriptDirectory:
    return ScriptDirectory.from_config(alembic_config())


def head_revision() -> str:
    heads = script_directory().get_heads()
    if len(heads) != 1:
        raise SchemaError(f"migrations have {len(heads)} heads; expected one")
    return heads[0]


def current_revision(conn: Connection) -> str | None:
    return MigrationContext.configure(conn).get_current_revision()


def schema_state(conn: Connection) -> str:
    """``head``, ``behind`` (older, upgradable), ``empty`` or ``ahead`` (newer than this code)."""
    current = current_revision(conn)
    if current is None:
        return "empty"
    if current == head_revision():
        return "head"
    script = script_directory()
    try:
        script.get_revision(current)
    except Exception:
        return "ahead"
    return "behind"


def upgrade_to_head(db: Database) -> str:
    """Create the database if new, upgrade it to the head revision and return that revision.

    Raises ``SchemaError`` when the database carries a revision this code does not know.
    """
    ensure_database_exists(db)
    with db.writer.connect() as conn:
        if db.dialect == "postgresql":
            conn.execute(sa.text("SELECT pg_advisory_xact_lock(:k)"), {"k": _ADVISORY_LOCK_ID})
        state = schema_state(conn)
        if state == "ahead":
            raise SchemaError(
                f"database schema {current_revision(conn)!r} is newer than this code "
                f"(head {head_revision()!r}); upgrade babt"
            )
        if state != "head":
            cfg = alembic_config()
            cfg.attributes["connection"] = conn
            command.upgrade(cfg, "head")
        conn.commit()
    return head_revision()


def ensure_database_exists(db: Database) -> None:
    """On PostgreSQL, create the named database when the server has no such database."""
    url = db.engine.url
    if db.dialect != "postgresql" or not url.database:
        return
    try:
        with db.engine.connect():
            return
    except sa.exc.OperationalError as exc:
        if "does not exist" not in str(exc):
            raise
    admin = sa.create_engine(make_url(url).set(database="postgres"), isolation_level="AUTOCOMMIT")
    try:
        with admin.connect() as conn:
            name = url.database.replace('"', '""')
            conn.exec_driver_sql(f'CREATE DATABASE "{name}"')
    except sa.exc.ProgrammingError as exc:  # created meanwhile by another process
        if "already exists" not in str(exc):
            raise
    finally:
        admin.dispose()
