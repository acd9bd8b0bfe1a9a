"""The ``babt`` command line: keys, bad input (one line, status 2), solver commands handed over."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from svc_helpers import ROOT, worker_env

from service.cli import build_parser
from service.db import Database
from service.settings import Settings
from service.tenants.service import tenant_for_key


def babt(*argv: str, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "service.cli", *argv],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_keys_create_makes_a_working_hashed_key(settings: Settings) -> None:
    env = worker_env(settings.database_url)
    first = babt("keys", "create", "--tenant", "lab-7", env=env)
    second = babt("keys", "create", "--tenant", "lab-7", env=env)
    assert first.returncode == second.returncode == 0, first.stderr
    key1, key2 = first.stdout.split()[-1], second.stdout.split()[-1]
    assert key1 != key2 and key1.startswith("babt_")
    db = Database(settings)
    try:
        with db.session() as s:
            t1, t2 = tenant_for_key(s, key=key1), tenant_for_key(s, key=key2)
            assert t1 is not None and t2 is not None and t1.id == t2.id and t1.name == "lab-7"
            stored = s.execute(__import__("sqlalchemy").text("SELECT key_sha256 FROM api_keys"))
            assert key1 not in {row[0] for row in stored}
    finally:
        db.dispose()


@pytest.mark.parametrize(
    "argv",
    [
        ["serve", "--port", "0"],
        ["serve", "--workers", "-1"],
        ["worker", "--concurrency", "x"],
        ["keys", "create"],
        ["frobnicate"],
        [],
    ],
)
def test_bad_arguments_exit_2_with_one_line(argv: list[str], tmp_path: Path) -> None:
    out = babt(*argv, env=worker_env(f"sqlite:///{tmp_path / 'x.db'}"))
    assert out.returncode == 2
    assert len(out.stderr.strip().splitlines()) == 1 and out.stderr.startswith("babt")
    assert not (tmp_path / "x.db").exists()


def test_bad_database_url_is_one_line(tmp_path: Path) -> None:
    out = babt("worker", env=worker_env("nosuchdb://x"))
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr


def test_parser_knows_every_command() -> None:
    parser = build_parser()
    assert parser.parse_args(["serve", "--host", "0.0.0.0", "--workers", "0"]).workers == 0
    assert parser.parse_args(["worker", "--concurrency", "3"]).concurrency == 3
    assert parser.parse_args(["keys", "create", "--tenant", "a"]).tenant == "a"


def test_solver_commands_are_handed_to_solver_cli(tmp_path: Path) -> None:
    out = babt("effects", env=worker_env(f"sqlite:///{tmp_path / 'x.db'}"))
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().startswith(("[", "{"))
    bad = babt("run", str(tmp_path / "missing.json"), env=worker_env("sqlite://"))
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
