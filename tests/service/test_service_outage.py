"""The database going away (a TCP proxy between service and PostgreSQL is cut): the API answers
503 problem+json, /healthz stays up, and the API and a worker recover when it returns."""

from __future__ import annotations

import json
import warnings
from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy.engine import make_url
from svc_helpers import WorkerProcess, auth, wait_for
from svc_tcp_proxy import TcpProxy

from service.db import Database
from service.engine import queue
from service.settings import Settings
from service.tenants.service import create_api_key

ROOT = Path(__file__).resolve().parents[2]
PAPER_B1 = json.loads((ROOT / "examples" / "paper_b1.json").read_text())

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]


@pytest.fixture
def proxied_url(database_url: str) -> Iterator[tuple[str, TcpProxy]]:
    url = make_url(database_url)
    if url.get_backend_name() != "postgresql":
        pytest.skip("an outage needs a server to lose; SQLite is a local file")
    proxy = TcpProxy(url.host or "127.0.0.1", url.port or 5432)
    yield url.set(host="127.0.0.1", port=proxy.port).render_as_string(hide_password=False), proxy
    proxy.close()


def test_database_outage_is_503_and_the_service_recovers(
    proxied_url: tuple[str, TcpProxy], tmp_path: Path
) -> None:
    from fastapi.testclient import TestClient

    from service.app import create_app

    url, proxy = proxied_url
    settings = Settings(database_url=url, db_connect_timeout_s=2)
    db = Database(settings)
    with db.session(write=True) as s:
        tenant, key = create_api_key(s, tenant_name="outage")
    worker = WorkerProcess(url, 1, tmp_path / "worker.log", BABT_DB_CONNECT_TIMEOUT_S="2")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        client = TestClient(create_app(settings, db))
    try:
        h = auth(key)
        job_id = client.post("/v1/jobs", json=PAPER_B1, headers=h).json()["id"]
        assert client.get(f"/v1/jobs/{job_id}", headers=h).status_code == 200

        proxy.cut()
        for method, path, body in [
            ("GET", f"/v1/jobs/{job_id}", None),
            ("POST", "/v1/jobs", PAPER_B1),
            ("GET", "/v1/jobs", None),
            ("GET", "/readyz", None),
        ]:
            r = client.request(method, path, headers=h, json=body)
            assert r.status_code == 503, (path, r.text)
            assert r.headers["content-type"].startswith("application/problem+json")
            assert r.json()["type"] == "/problems/database-unavailable"
            assert r.headers["retry-after"]
        assert client.get("/healthz").status_code == 200

        proxy.restore()
        r = wait_for(
            lambda: (r := client.get(f"/v1/jobs/{job_id}", headers=h)).status_code == 200 and r,
            20,
            "the API to recover",
        )
        assert r.json()["id"] == job_id
        assert client.get("/readyz").status_code == 200
        # The worker lived through the outage and takes new work.
        with db.write() as conn:
            sleep_id = queue.insert_job(
                conn, tenant_id=tenant.id, kind="test.sleep", payload={"seconds": 0.0}
            )
        wait_for(
            lambda: client.get(f"/v1/jobs/{sleep_id}", headers=h).json()["status"] == "succeeded",
            30,
            "the worker to recover",
        )
    finally:
        worker.stop()
        client.close()
        db.dispose()
