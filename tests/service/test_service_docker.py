"""docker/: the compose file and Dockerfile are checked as text against the CLI, the settings
and the package layout: services, commands, environment, health checks, scaling, the packages
copied. Where a Docker engine answers, the image is also built and its installed migrations
checked (otherwise that test is skipped)."""

from __future__ import annotations

import fnmatch
import re
import shlex
import shutil
import subprocess
import tomllib

import pytest
import yaml
from sqlalchemy.engine import make_url
from svc_helpers import ROOT

from service.cli import build_parser
from service.migrate import head_revision
from service.settings import Settings

COMPOSE = yaml.safe_load((ROOT / "docker" / "compose.yml").read_text())
DOCKERFILE = (ROOT / "docker" / "Dockerfile").read_text()
SETTING_NAMES = {f"BABT_{name.upper()}" for name in Settings.model_fields} | {"DATABASE_URL"}


def test_compose_has_postgres_api_and_a_scalable_worker() -> None:
    services = COMPOSE["services"]
    assert set(services) == {"db", "api", "worker"}
    assert services["db"]["image"].startswith("postgres:")
    for name, svc in services.items():
        assert svc["healthcheck"]["test"], name
    for name in ("api", "worker"):
        svc = services[name]
        assert svc["depends_on"]["db"]["condition"] == "service_healthy"
        assert svc["build"]["dockerfile"] == "docker/Dockerfile"
    worker = services["worker"]
    # --scale worker=N needs no fixed name and no host port.
    assert "container_name" not in worker and "ports" not in worker


def test_compose_commands_parse_with_the_cli() -> None:
    parser = build_parser()
    api = services_command("api")
    assert api[0] == "babt"
    args = parser.parse_args(api[1:])
    assert args.command == "serve" and args.workers == 0 and args.host == "0.0.0.0"
    ports = COMPOSE["services"]["api"]["ports"]
    assert any(p.endswith(f":{args.port}") for p in ports)
    assert f"127.0.0.1:{args.port}/readyz" in " ".join(
        COMPOSE["services"]["api"]["healthcheck"]["test"]
    )
    worker = parser.parse_args(services_command("worker")[1:])
    assert worker.command == "worker" and worker.concurrency >= 1


def services_command(name: str) -> list[str]:
    cmd = COMPOSE["services"][name]["command"]
    return cmd if isinstance(cmd, list) else shlex.split(cmd)


def test_compose_environment_is_what_the_service_reads() -> None:
    services = COMPOSE["services"]
    db_env = services["db"]["environment"]
    for name in ("api", "worker"):
        env = services[name]["environment"]
        unknown = {k for k in env if k.startswith("BABT_")} - SETTING_NAMES
        assert not unknown, (name, unknown)
        url = make_url(env["DATABASE_URL"])
        assert url.drivername == "postgresql+psycopg" and url.host == "db"
        assert url.username == db_env["POSTGRES_USER"] and url.database == db_env["POSTGRES_DB"]
        assert url.password == db_env["POSTGRES_PASSWORD"]
        settings = Settings(
            **{k.removeprefix("BABT_").lower(): v for k, v in env.items() if k.startswith("BABT_")}
        )
        assert settings.heartbeat_seconds < settings.lease_seconds
    worker = services["worker"]
    alive = worker["environment"]["BABT_WORKER_ALIVE_FILE"]
    assert alive in " ".join(worker["healthcheck"]["test"])
    grace = float(worker["environment"]["BABT_STOP_GRACE_SECONDS"])
    assert _seconds(worker["stop_grace_period"]) > grace


def _seconds(text: str) -> float:
    m = re.fullmatch(r"(\d+)(s|m)", text)
    assert m, text
    return float(m.group(1)) * (60 if m.group(2) == "m" else 1)


def test_dockerfile_is_slim_non_root_with_a_numba_cache() -> None:
    assert re.search(r"^FROM python:3\.1[1-9]-slim", DOCKERFILE, re.M)
    users = re.findall(r"^USER (\S+)", DOCKERFILE, re.M)
    assert users and users[-1] not in ("root", "0")
    assert re.search(r"NUMBA_CACHE_DIR=/\S+", DOCKERFILE)
    assert "HEALTHCHECK" in DOCKERFILE
    cmd = re.search(r"^CMD (\[.*\])$", DOCKERFILE, re.M)
    assert cmd
    argv = yaml.safe_load(cmd.group(1))
    assert argv[0] == "babt" and build_parser().parse_args(argv[1:]).command == "serve"
    for path in re.findall(r"^COPY (\S+) ", DOCKERFILE, re.M):
        assert (ROOT / path).exists(), path


def _copied() -> set[str]:
    return {p for line in re.findall(r"^COPY (.+)$", DOCKERFILE, re.M) for p in line.split()[:-1]}


def test_dockerfile_copies_every_package_setuptools_installs() -> None:
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    patterns = setuptools["packages"]["find"]["include"]
    packages = {
        d.name
        for d in ROOT.iterdir()
        if (d / "__init__.py").is_file() and any(fnmatch.fnmatch(d.name, p) for p in patterns)
    }
    assert {"solver", "service", "migrations"} <= packages
    assert packages <= _copied(), packages - _copied()
    assert {"pyproject.toml", "README.md"} <= _copied()


def _docker_engine() -> bool:
    if shutil.which("docker") is None:
        return False
    return subprocess.run(["docker", "info"], capture_output=True, timeout=30).returncode == 0


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_the_image_builds_and_carries_the_migrations() -> None:
    if not _docker_engine():
        pytest.skip("no Docker engine answers here (docker info fails)")
    tag = "babt:test-layout"
    build = ["docker", "build", "-f", "docker/Dockerfile", "-t", tag, "."]
    out = subprocess.run(build, cwd=ROOT, capture_output=True, text=True, timeout=1700)
    assert out.returncode == 0, out.stderr[-4000:]
    check = (
        "from service.migrate import head_revision, script_directory; "
        "print(head_revision(), script_directory().dir)"
    )
    out = subprocess.run(
        ["docker", "run", "--rm", "-w", "/tmp", tag, "python", "-c", check],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    head, where = out.stdout.split()
    assert head == head_revision() and "site-packages/migrations" in where
