"""End to end with the real solver: ``babt serve --workers 1`` in a subprocess, the paper's case
(examples/paper_b1.json) over HTTP, its result, histories, result reuse, cancel of a running
solve, and the README's curl sequence. SQLite and PostgreSQL."""

from __future__ import annotations

import importlib.util
import io
import json
import os
import re
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from svc_helpers import ROOT, extra_pg_database, wait_for, worker_env

pytestmark = [
    pytest.mark.slow,
    pytest.mark.timeout(600),
    pytest.mark.skipif(
        importlib.util.find_spec("solver.model") is None, reason="solver.model is not there yet"
    ),
]
PAPER_B1 = json.loads((ROOT / "examples" / "paper_b1.json").read_text())


class Server:
    def __init__(self, url: str, key: str, database_url: str, proc: subprocess.Popen) -> None:
        self.url, self.key, self.database_url, self.proc = url, key, database_url, proc
        self.http = httpx.Client(
            base_url=url, headers={"Authorization": f"Bearer {key}"}, timeout=30
        )

    def submit(self, spec: dict[str, Any]) -> str:
        r = self.http.post("/v1/jobs", json=spec)
        assert r.status_code == 202, r.text
        return r.headers["location"]

    def wait(self, location: str, timeout: float = 300) -> dict[str, Any]:
        def ended() -> dict[str, Any] | None:
            job = self.http.get(location).json()
            return job if job["status"] not in ("queued", "running") else None

        return wait_for(ended, timeout, f"{location} to end", every=0.2)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(
    scope="module", params=["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)]
)
def server(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[Server]:
    tmp = tmp_path_factory.mktemp("e2e")
    if request.param == "sqlite":
        database_url = f"sqlite:///{tmp / 'babt.db'}"
    else:
        database_url = extra_pg_database("e2e")
    env = worker_env(
        database_url,
        BABT_WARM_UP="true",
        BABT_REUSE_RESULTS="true",
        BABT_LEASE_SECONDS="10",
        BABT_HEARTBEAT_SECONDS="0.5",
        BABT_LOG_LEVEL="INFO",
    )
    babt = [sys.executable, "-m", "service.cli"]
    out = subprocess.run(
        [*babt, "keys", "create", "--tenant", "e2e"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    key = out.stdout.split()[-1]
    port = _free_port()
    log = open(tmp / "serve.log", "wb")  # noqa: SIM115
    proc = subprocess.Popen(
        [*babt, "serve", "--host", "127.0.0.1", "--port", str(port), "--workers", "1"],
        cwd=ROOT,
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    url = f"http://127.0.0.1:{port}"

    def ready() -> bool:
        try:
            return httpx.get(f"{url}/readyz", timeout=2).status_code == 200
        except httpx.HTTPError:
            assert proc.poll() is None, (tmp / "serve.log").read_text()
            return False

    wait_for(ready, 180, "babt serve to be ready", every=0.2)
    srv = Server(url, key, database_url, proc)
    yield srv
    srv.http.close()
    proc.terminate()
    try:
        assert proc.wait(60) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
        log.close()


def test_paper_b1_over_http(server: Server) -> None:
    location = server.submit(PAPER_B1)
    job = server.wait(location)
    assert job["status"] == "succeeded", job
    assert job["progress"] == 1.0 and job["attempts"] == 1 and job["started_at"]
    result = server.http.get(f"{location}/result").json()
    for pointer in ("bfd/peak_mm", "vc_local/vc_max_m_s", "provenance/solver_version"):
        node: Any = result
        for part in pointer.split("/"):
            node = node[part]
        assert node is not None, pointer
    assert result["bfd"]["peak_mm"] > 0
    assert result["provenance"]["spec_sha256"] == job["spec_sha256"]

    csv = server.http.get(f"{location}/histories", params={"format": "csv"}).text
    from solver.validation.io.io_csv import read_measurement_csv

    parsed = read_measurement_csv(io.StringIO(csv))
    assert "bfd" in parsed and "right_lung.pressure" in parsed  # FORMATS.md round trip
    npz = server.http.get(f"{location}/histories", params={"format": "npz", "channels": "bfd"})
    arrays = np.load(io.BytesIO(npz.content))
    js = server.http.get(f"{location}/histories", params={"channels": "bfd"}).json()
    assert np.nanmax(arrays["bfd"]) * 1e3 == pytest.approx(result["bfd"]["peak_mm"], rel=1e-6)
    assert len(js["channels"]["bfd"]["values"]) == len(arrays["bfd"]) == len(arrays["time_s"])
    metrics = httpx.get(f"{server.url}/metrics").text
    assert re.search(r"babt_solve_seconds_count [1-9]", metrics)


def test_five_shot_sequence_over_http(server: Server) -> None:
    """Issue 7: five shot summaries, the group table and per-shot histories through the API."""
    spec = json.loads((ROOT / "examples" / "paper_b1_five_shots.json").read_text())
    spec["solver"]["t_end_us"] = 400
    location = server.submit(spec)
    job = server.wait(location)
    assert job["status"] == "succeeded", job
    result = server.http.get(f"{location}/result").json()
    assert len(result["shots"]) == 5
    group = result["group"]
    assert len(group["right_lung_max_pa"]) == len(group["right_lung_first_peak_pa"]) == 5
    peaks = []
    for k in range(1, 6):
        js = server.http.get(
            f"{location}/histories", params={"shot": k, "channels": "right_lung.pressure"}
        ).json()
        peaks.append(
            max(v for v in js["channels"]["right_lung.pressure"]["values"] if v is not None)
        )
    assert peaks == pytest.approx(group["right_lung_max_pa"], rel=1e-9)
    assert server.http.get(f"{location}/histories", params={"shot": 6}).status_code == 404


def test_the_same_physics_reuses_the_result(server: Server) -> None:
    first = server.wait(server.submit(PAPER_B1))
    renamed = server.wait(server.submit({**PAPER_B1, "name": "the same case, renamed"}))
    assert first["status"] == renamed["status"] == "succeeded"
    assert first["spec_sha256"] == renamed["spec_sha256"]
    a = server.http.get(f"/v1/jobs/{first['id']}/result").json()
    b = server.http.get(f"/v1/jobs/{renamed['id']}/result").json()
    # one stored result, identical provenance and wall time; each job's own name and inputs
    assert a.pop("job") == {"id": first["id"], "name": PAPER_B1["name"], "inputs": first["inputs"]}
    assert b.pop("job")["name"] == "the same case, renamed"
    assert a == b


def test_cancel_a_running_solve(server: Server) -> None:
    spec = {**PAPER_B1, "projectile": {**PAPER_B1["projectile"], "velocity_m_s": 850.0}}
    spec["solver"] = {**PAPER_B1["solver"], "t_end_us": 5000}
    location = server.submit(spec)
    wait_for(
        lambda: server.http.get(location).json()["status"] == "running", 120, "the solve to start"
    )
    r = server.http.delete(location)
    assert r.status_code == 200 and r.json()["status"] == "cancelled"
    # The worker stops that solve and runs the next job.
    nxt = {**PAPER_B1, "projectile": {**PAPER_B1["projectile"], "velocity_m_s": 700.0}}
    assert server.wait(server.submit(nxt))["status"] == "succeeded"
    assert server.http.get(location).json()["status"] == "cancelled"
    assert server.http.get(f"{location}/result").status_code == 409


def test_readme_curl_sequence(server: Server, tmp_path: Path) -> None:
    readme = (ROOT / "README.md").read_text()
    block = re.search(r"<!-- curl-sequence -->\s*```bash\n(.*?)```", readme, re.S)
    assert block, "README has no curl sequence"
    (tmp_path / "examples").mkdir()
    (tmp_path / "examples" / "paper_b1.json").write_text(json.dumps(PAPER_B1))
    (tmp_path / ".babt_key").write_text(server.key + "\n")
    port = server.url.rsplit(":", 1)[1]
    env = {**os.environ, "PORT": port}
    out = subprocess.run(
        ["bash", "-euo", "pipefail", "-c", block.group(1)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    assert '"status":"succeeded"' in out.stdout
    result = json.loads(out.stdout[out.stdout.index("\n{\n") + 1 :])
    assert result["bfd"]["peak_mm"] > 0
