"""API keys from the command line: list, revoke, rotate, check; a revoked key gets a 401, and
``make run``'s key check (exit 0 for a valid saved key, 1 otherwise)."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

from svc_helpers import auth, problem, worker_env
from test_service_cli import babt

from service import auth as auth_module
from service.settings import Settings


def _key(out: Any) -> str:
    assert out.returncode == 0, out.stderr
    return str(out.stdout.split()[-1])


def _client(settings: Settings) -> Any:
    from fastapi.testclient import TestClient

    from service.app import create_app

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        return TestClient(create_app(settings))


def test_list_revoke_and_rotate_keys(settings: Settings, tmp_path: Path) -> None:
    env = worker_env(settings.database_url)
    k1 = _key(babt("keys", "create", "--tenant", "lab-a", env=env))
    k2 = _key(babt("keys", "create", "--tenant", "lab-b", env=env))
    listing = babt("keys", "list", env=env)
    assert listing.returncode == 0, listing.stderr
    lines = listing.stdout.strip().splitlines()
    assert lines[0].split() == ["id", "tenant", "prefix", "created", "revoked"]
    rows = [line.split() for line in lines[1:]]
    assert [(r[0], r[1], r[2], r[4]) for r in rows] == [
        ("1", "lab-a", k1[:12], "-"),
        ("2", "lab-b", k2[:12], "-"),
    ]
    assert k1 not in listing.stdout and k2 not in listing.stdout  # prefixes only

    with _client(settings) as client:
        assert client.get("/v1/jobs", headers=auth(k1)).status_code == 200
        out = babt("keys", "revoke", "1", env=env)
        assert out.returncode == 0 and "revoked" in out.stdout, out.stderr
        auth_module._cache.clear()  # the API process remembers a good key for a few seconds
        body = problem(client.get("/v1/jobs", headers=auth(k1)), 401)
        assert body["type"] == "/problems/unauthorized"
        assert client.get("/v1/jobs", headers=auth(k2)).status_code == 200

        # rotate: a new key works, the tenant's old one is revoked
        k3 = _key(babt("keys", "rotate", "--tenant", "lab-b", env=env))
        auth_module._cache.clear()
        assert client.get("/v1/jobs", headers=auth(k3)).status_code == 200
        problem(client.get("/v1/jobs", headers=auth(k2)), 401)

    rows = [line.split() for line in babt("keys", "list", env=env).stdout.splitlines()[1:]]
    assert [(r[0], r[1], r[4] != "-") for r in rows] == [
        ("1", "lab-a", True),
        ("2", "lab-b", True),
        ("3", "lab-b", False),
    ]
    # by prefix, again (already revoked: still status 0), and unknown ids (status 2, one line)
    again = babt("keys", "revoke", k1[:12], env=env)
    assert again.returncode == 0 and "already revoked" in again.stdout
    for argv in (["revoke", "99"], ["rotate", "--tenant", "nobody"]):
        bad = babt("keys", *argv, env=env)
        assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1, bad.stderr


def test_keys_check_says_whether_the_saved_key_is_still_valid(
    settings: Settings, tmp_path: Path
) -> None:
    env = worker_env(settings.database_url)
    saved = tmp_path / ".babt_key"
    assert babt("keys", "check", "--file", str(saved), env=env).returncode == 1  # no file
    saved.write_text(_key(babt("keys", "create", "--tenant", "local", env=env)) + "\n")
    ok = babt("keys", "check", "--file", str(saved), "--tenant", "local", env=env)
    assert ok.returncode == 0, ok.stderr
    other = babt("keys", "check", "--file", str(saved), "--tenant", "elsewhere", env=env)
    assert other.returncode == 1
    assert babt("keys", "rotate", "--tenant", "local", env=env).returncode == 0
    assert babt("keys", "check", "--file", str(saved), env=env).returncode == 1  # revoked
    saved.write_text("babt_not-a-key\n")
    assert babt("keys", "check", "--file", str(saved), env=env).returncode == 1


def test_make_run_reuses_a_valid_saved_key() -> None:
    """The Makefile's run target asks ``keys check`` before it creates a key."""
    from svc_helpers import ROOT

    run = (ROOT / "Makefile").read_text().split("\nrun:", 1)[1].split("\n\n", 1)[0]
    check = run.index("keys check --file .babt_key")
    assert check < run.index("keys create") < run.index("babt serve")
