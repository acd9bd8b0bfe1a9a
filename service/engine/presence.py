"""Worker presence for ``/readyz``: each worker process keeps one row of ``workers`` current.

A worker writes its row when it starts (``warming_up``: loading kinds, compiling or loading the
solver's kernels), again when it can claim (``ready``), and every third of a lease in between,
from a thread of its own so that a long warm-up or solve does not stop it. It deletes the row
when it stops; its supervisor deletes the row of a worker it saw die. A row not refreshed for a
lease is a worker that is gone, and is ignored. Plain rows in the job database: it works across
processes and hosts, on SQLite and PostgreSQL alike.
"""

from __future__ import annotations

import logging
import threading
from datetime import timedelta
from typing import Any, cast

import sqlalchemy as sa
import sqlalchemy.exc as sa_exc
from sqlalchemy.engine import Connection

from ..db import Database, utcnow
from .models import WorkerPresence

log = logging.getLogger(__name__)
WORKERS = cast(sa.Table, WorkerPresence.__table__)
WARMING_UP = "warming_up"
READY = "ready"
NONE = "none"
_DB_ERRORS = (sa_exc.OperationalError, sa_exc.InterfaceError, sa_exc.TimeoutError)


def report(db: Database, worker_id: str, *, supervisor: str, state: str) -> None:
    """Record that this worker is alive and in ``state`` (its own row: no other writer)."""
    now = utcnow()
    with db.write() as conn:
        changed = conn.execute(
            WORKERS.update().where(WORKERS.c.id == worker_id).values(state=state, heartbeat_at=now)
        ).rowcount
        if not changed:
            conn.execute(
                WORKERS.insert().values(
                    id=worker_id,
                    supervisor=supervisor,
                    state=state,
                    started_at=now,
                    heartbeat_at=now,
                )
            )


def forget(db: Database, worker_id: str) -> None:
    with db.write() as conn:
        conn.execute(WORKERS.delete().where(WORKERS.c.id == worker_id))


def summary(conn: Connection, *, fresh_seconds: float, supervisor: str | None) -> dict[str, Any]:
    """``{"state", "ready", "warming_up"}`` of the live workers (of one supervisor, if given):
    ``state`` is ``ready`` when one of them can claim, ``warming_up`` when some are starting
    and none is ready, ``none`` when there are none."""
    query = (
        sa.select(WORKERS.c.state, sa.func.count())
        .where(WORKERS.c.heartbeat_at >= utcnow() - timedelta(seconds=fresh_seconds))
        .group_by(WORKERS.c.state)
    )
    if supervisor is not None:
        query = query.where(WORKERS.c.supervisor == supervisor)
    counts = {state: int(n) for state, n in conn.execute(query).all()}
    ready, warming = counts.get(READY, 0), counts.get(WARMING_UP, 0)
    state = READY if ready else WARMING_UP if warming else NONE
    return {"state": state, "ready": ready, "warming_up": warming}


class Reporter:
    """The thread that keeps one worker's row current; ``set`` changes the state at once."""

    def __init__(self, db: Database, worker_id: str, *, supervisor: str, interval_s: float) -> None:
        self.db, self.worker_id, self.supervisor = db, worker_id, supervisor
        self.interval_s = interval_s
        self.state = WARMING_UP
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="presence", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def set(self, state: str) -> None:
        self.state = state
        self._wake.set()

    def stop(self) -> None:
        """Stop reporting and delete the row (best effort: a stale row is ignored anyway)."""
        self._stop.set()
        self._wake.set()
        self._thread.join(10)
        try:
            forget(self.db, self.worker_id)
        except _DB_ERRORS as exc:
            log.warning("could not remove worker %s from workers (%s)", self.worker_id, exc)

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                report(self.db, self.worker_id, supervisor=self.supervisor, state=self.state)
            except _DB_ERRORS as exc:
                log.warning("worker state not recorded (%s)", str(exc).splitlines()[0])
            self._wake.wait(self.interval_s)
            self._wake.clear()
