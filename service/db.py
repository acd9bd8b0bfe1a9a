"""Engine, sessions and transactions for SQLite (WAL) and PostgreSQL.

SQLite: WAL mode, a busy timeout, foreign keys on, and every write transaction opened with
``BEGIN IMMEDIATE`` so that two writers queue on the busy handler instead of one failing with
``SQLITE_BUSY`` when it upgrades a read lock. Reads use a deferred ``BEGIN`` and run beside the
writer. PostgreSQL: psycopg 3, ``READ COMMITTED``, a connect timeout so an outage fails fast.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from typing import Any

import sqlalchemy as sa
from sqlalchemy import event
from sqlalchemy.engine import URL, Connection, Engine, make_url
from sqlalchemy.orm import DeclarativeBase, Session, sessionmaker

from .settings import Settings

_IMMEDIATE = "babt_sqlite_immediate"

NAMING = {
    "ix": "ix_%(table_name)s_%(column_0_N_name)s",
    "uq": "uq_%(table_name)s_%(column_0_N_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}


class Base(DeclarativeBase):
    metadata = sa.MetaData(naming_convention=NAMING)


def utcnow() -> datetime:
    """Naive UTC now: the database stores naive UTC on both dialects."""
    return datetime.now(UTC).replace(tzinfo=None)


def iso_utc(value: datetime | None) -> str | None:
    """A stored naive-UTC time as ISO 8601 with ``Z``."""
    return None if value is None else value.isoformat(timespec="milliseconds") + "Z"


def make_engine(url: str | URL, settings: Settings) -> Engine:
    """An engine for ``url`` with the SQLite or PostgreSQL set-up described above."""
    url = make_url(url)
    if url.get_backend_name() == "sqlite":
        engine = sa.create_engine(
            url, connect_args={"timeout": settings.sqlite_busy_timeout_ms / 1000}
        )
        _setup_sqlite(engine, settings.sqlite_busy_timeout_ms)
        return engine
    connect_args: dict[str, Any] = {}
    if url.get_backend_name() == "postgresql":
        connect_args["connect_timeout"] = settings.db_connect_timeout_s
    return sa.create_engine(
        url,
        pool_pre_ping=True,
        pool_size=10,
        max_overflow=20,
        pool_timeout=settings.db_connect_timeout_s,
        connect_args=connect_args,
    )


def _setup_sqlite(engine: Engine, busy_timeout_ms: int) -> None:
    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_connection: Any, _record: Any) -> None:
        # Take transaction control from the driver: BEGIN is emitted in _on_begin.
        dbapi_connection.isolation_level = None
        cur = dbapi_connection.cursor()
        cur.execute("PRAGMA journal_mode=WAL")
        cur.execute(f"PRAGMA busy_timeout={int(busy_timeout_ms)}")
        cur.execute("PRAGMA foreign_keys=ON")
        cur.execute("PRAGMA synchronous=NORMAL")
        cur.close()

    @event.listens_for(engine, "begin")
    def _on_begin(conn: Connection) -> None:
        immediate = conn.get_execution_options().get(_IMMEDIATE, False)
        conn.exec_driver_sql("BEGIN IMMEDIATE" if immediate else "BEGIN")


class Database:
    """One engine and its session factories; ``write`` transactions take SQLite's write lock."""

    def __init__(self, settings: Settings, url: str | URL | None = None) -> None:
        self.settings = settings
        self.engine = make_engine(url or settings.database_url, settings)
        self.dialect = self.engine.dialect.name
        self.writer = self.engine.execution_options(**{_IMMEDIATE: True})
        self.read_sessions = sessionmaker(self.engine, expire_on_commit=False)
        self.write_sessions = sessionmaker(self.writer, expire_on_commit=False)

    @contextmanager
    def write(self) -> Iterator[Connection]:
        """A Core connection inside a write transaction, committed on success."""
        with self.writer.begin() as conn:
            yield conn

    @contextmanager
    def read(self) -> Iterator[Connection]:
        """A Core connection inside a read transaction."""
        with self.engine.connect() as conn:
            yield conn

    def session(self, *, write: bool = False) -> Session:
        return (self.write_sessions if write else self.read_sessions)()

    def dispose(self) -> None:
        self.engine.dispose()
