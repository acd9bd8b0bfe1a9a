"""Helpers for the service tests: auth headers, worker subprocesses, waiting."""

from __future__ import annotations

import json
import os
import secrets
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import sqlalchemy as sa
from sqlalchemy.engine import make_url

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent

# Short leases so that expiry and take-over happen within a test.
FAST = {
    "BABT_LEASE_SECONDS": "1.0",
    "BABT_HEARTBEAT_SECONDS": "0.2",
    "BABT_POLL_SECONDS": "0.05",
    "BABT_STOP_GRACE_SECONDS": "5",
    "BABT_WARM_UP": "false",
    "BABT_KIND_MODULES": "babt_test_kinds",
    "BABT_REUSE_RESULTS": "false",
}


DEFAULT_PG = "postgresql+psycopg://postgres@127.0.0.1:5432/postgres"
pg_state: dict[str, Any] = {}


def pg_probe() -> tuple[str | None, str | None]:
    """(url of the test database, reason it is unavailable)."""
    if "url" in pg_state or "reason" in pg_state:
        return pg_state.get("url"), pg_state.get("reason")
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
                pg_state["created"] = name
                url = base.set(database=name)
        pg_state["admin"] = admin
        pg_state["url"] = url.render_as_string(hide_password=False)
    except Exception as exc:  # server not reachable: skip loudly
        pg_state["reason"] = f"PostgreSQL at {base.host}:{base.port} unreachable: {exc}"
    return pg_state.get("url"), pg_state.get("reason")


def extra_pg_database(suffix: str) -> str:
    """A further fresh database on the test server (dropped at the end); skips without one."""
    url, reason = pg_probe()
    if url is None:
        pytest.skip(reason or "PostgreSQL unavailable")
    base = make_url(url)
    name = f"{base.database}_{suffix}_{secrets.token_hex(2)}"
    with pg_state["admin"].connect() as conn:
        conn.exec_driver_sql(f'CREATE DATABASE "{name}"')
    pg_state.setdefault("extra", []).append(name)
    return base.set(database=name).render_as_string(hide_password=False)


def pg_cleanup() -> None:
    """Drop the databases the tests made and close the admin engine."""
    admin = pg_state.get("admin")
    if admin is None:
        return
    names = [pg_state.get("created"), *pg_state.get("extra", [])]
    with admin.connect() as conn:
        for name in filter(None, names):
            conn.exec_driver_sql(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')
    admin.dispose()


# the paper's case cut short and coarse, for tests about plumbing, and a tiny measurement CSV
SHORT_SPEC: dict[str, Any] = json.loads((ROOT / "examples" / "paper_b1.json").read_text())
SHORT_SPEC["solver"].update(t_end_us=200, mesh_scale=2)
TINY_CSV = "time_s,bfd [mm]\n" + "\n".join(f"{k * 1e-6:e},{k * 0.1:e}" for k in range(50)) + "\n"


def problem(r: Any, status: int) -> dict[str, Any]:
    """The body of a problem+json answer with ``status``."""
    assert r.status_code == status, r.text
    assert r.headers["content-type"].startswith("application/problem+json")
    return r.json()


def auth(key: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {key}"}


def worker_env(database_url: str, **extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("BABT_")}
    env.update(FAST)
    env.update(extra)
    env["DATABASE_URL"] = database_url
    env["PYTHONPATH"] = os.pathsep.join([str(HERE), str(ROOT), env.get("PYTHONPATH", "")])
    env.setdefault("BABT_LOG_LEVEL", "WARNING")
    return env


class WorkerProcess:
    """``babt worker --concurrency N`` in a subprocess (the supervisor and its children)."""

    def __init__(self, database_url: str, concurrency: int, log: Path, **env: str) -> None:
        self.log_path = log
        self._log = open(log, "ab")  # noqa: SIM115
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "service.cli", "worker", "--concurrency", str(concurrency)],
            cwd=ROOT,
            env=worker_env(database_url, **env),
            stdout=self._log,
            stderr=subprocess.STDOUT,
        )

    def stop(self, timeout: float = 30.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)
        self._log.close()
        return self.proc.returncode

    def output(self) -> str:
        return self.log_path.read_text(errors="replace")


def wait_for(predicate: Callable[[], Any], timeout: float, what: str, every: float = 0.05) -> Any:
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(every)
