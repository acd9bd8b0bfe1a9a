"""Helpers for the service tests: auth headers, worker subprocesses, waiting."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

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
