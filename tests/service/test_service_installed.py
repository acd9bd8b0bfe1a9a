"""The installed package: a non-editable install of what the Dockerfile copies, run from
site-packages with the working directory outside the repository, serves and migrates a new
SQLite database to the head revision (so the migrations ship inside the package)."""

from __future__ import annotations

import json
import os
import re
import shutil
import socket
import sqlite3
import subprocess
import sys
import sysconfig
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest
from svc_helpers import ROOT

from service.migrate import head_revision

DOCKERFILE = (ROOT / "docker" / "Dockerfile").read_text()


def _copied_paths() -> list[str]:
    """The sources of the Dockerfile's COPY lines (the image's build context)."""
    paths = []
    for line in re.findall(r"^COPY (.+)$", DOCKERFILE, re.M):
        paths += line.split()[:-1]
    return paths


def _clean_env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "BABT_", "PIP_"))}
    env.pop("DATABASE_URL", None)
    return {**env, "PIP_DISABLE_PIP_VERSION_CHECK": "1", **extra}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _install(tmp: Path) -> Path:
    """A venv in ``tmp`` with babt installed from a copy of the build context; its python.

    The venv has no packages of its own beyond babt: one ``.pth`` line puts this venv's
    site-packages after its own (a plain path, so the editable install's finder there is not
    run), which gives it the dependencies and the build backend without a network.
    """
    src = tmp / "src"
    for name in _copied_paths():
        source = ROOT / name
        if source.is_dir():
            ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
            shutil.copytree(source, src / name, ignore=ignore)
        else:
            src.mkdir(exist_ok=True)
            shutil.copy2(source, src / name)
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", venv], check=True)
    python = venv / "bin" / "python"
    purelib = subprocess.run(
        [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
        env=_clean_env(),
    ).stdout.strip()
    Path(purelib, "babt_test_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    pip = [sys.executable, "-m", "pip", "--python", str(python), "install", "--quiet"]
    pip += ["--no-deps", "--no-build-isolation", "--no-index", "--no-cache-dir", str(src)]
    out = subprocess.run(pip, capture_output=True, text=True, env=_clean_env(), timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    shutil.rmtree(src)  # nothing left to run from but site-packages
    return python


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_installed_babt_serve_migrates_a_new_database(tmp_path: Path) -> None:
    python = _install(tmp_path)
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    where = subprocess.run(
        [
            python,
            "-c",
            "import json, migrations, service, solver; "
            "print(json.dumps([m.__file__ for m in (migrations, service, solver)]))",
        ],
        cwd=run_dir,
        check=True,
        capture_output=True,
        text=True,
        env=_clean_env(),
    )
    site = Path(
        subprocess.run(
            [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            check=True,
            capture_output=True,
            text=True,
            env=_clean_env(),
        ).stdout.strip()
    )
    for path in map(Path, json.loads(where.stdout)):
        assert path.is_relative_to(site) and not path.is_relative_to(ROOT), path
    assert (site / "migrations" / "script.py.mako").is_file()
    assert sorted(p.name for p in (site / "migrations" / "versions").glob("0*.py"))

    db_path = tmp_path / "installed.db"
    port = _free_port()
    proc = subprocess.Popen(
        [python.parent / "babt", "serve", "--host", "127.0.0.1", "--port", str(port)]
        + ["--workers", "0"],
        cwd=run_dir,
        env=_clean_env(DATABASE_URL=f"sqlite:///{db_path}"),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        ready = None
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline and proc.poll() is None:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/readyz", timeout=2) as r:
                    ready = json.loads(r.read())
                    break
            except (urllib.error.URLError, ConnectionError):
                time.sleep(0.5)
        assert ready is not None, proc.stdout.read() if proc.poll() is not None else "timeout"
        assert ready == {
            "status": "ready",
            "schema": head_revision(),
            "workers": {"state": "none", "ready": 0, "warming_up": 0, "started_here": 0},
        }
        # the landing page (package data) and the docs' assets (fastapi-offline's) are there
        for page, expected in (("/", "make run"), ("/docs", "/docs/assets/swagger-ui.css")):
            with urllib.request.urlopen(f"http://127.0.0.1:{port}{page}", timeout=10) as r:
                assert expected in r.read().decode(), page
        asset = f"http://127.0.0.1:{port}/docs/assets/swagger-ui-bundle.js"
        with urllib.request.urlopen(asset, timeout=10) as r:
            assert r.status == 200 and len(r.read()) > 100_000
        with sqlite3.connect(db_path) as conn:
            (version,) = conn.execute("SELECT version_num FROM alembic_version").fetchone()
        assert version == head_revision()
    finally:
        proc.terminate()
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)
    assert not list(run_dir.iterdir()), "the installed babt wrote into its working directory"
