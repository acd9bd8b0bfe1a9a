"""The API process's limits: a token bucket per API key (429 with Retry-After), measurement
uploads read at once (503 with Retry-After), and an uploaded CSV read from its spooled file in
a fraction of its size (the reader's answers: tests/validation/test_io_csv.py)."""

from __future__ import annotations

import io
import secrets
import threading
import tracemalloc
import warnings
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
import sqlalchemy as sa
from fastapi.testclient import TestClient
from svc_helpers import TINY_CSV, auth, problem

from service.app import create_app
from service.db import Database
from service.limits import RateLimiter, UploadSlots
from service.measurements import upload
from service.measurements.models import Measurement
from service.settings import Settings
from service.tenants.service import create_api_key


@pytest.fixture
def make_client(db: Database, settings: Settings) -> Iterator[Any]:
    """A TestClient over an app with some settings changed."""
    opened: list[TestClient] = []

    def make(**changes: Any) -> TestClient:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            c = TestClient(create_app(settings.model_copy(update=changes), db))
            c.__enter__()
        opened.append(c)
        return c

    yield make
    for c in opened:
        c.__exit__(None, None, None)


def new_key(db: Database, tenant: str | None = None) -> str:
    with db.session(write=True) as session:
        _, key = create_api_key(session, tenant_name=tenant or f"t-{secrets.token_hex(3)}")
    return key


def measurements_stored(db: Database) -> int:
    with db.read() as conn:
        return int(conn.execute(sa.select(sa.func.count()).select_from(Measurement)).scalar_one())


# --- rate limit -----------------------------------------------------------------------------


def test_a_key_past_its_burst_gets_429_with_retry_after(make_client: Any, db: Database) -> None:
    client = make_client(rate_limit_burst=3, rate_limit_per_s=0.25)
    h = auth(new_key(db))
    assert [client.get("/v1/jobs", headers=h).status_code for _ in range(3)] == [200] * 3
    r = client.get("/v1/jobs", headers=h)
    body = problem(r, 429)
    assert body["type"] == "/problems/rate-limited"
    assert body["title"] == "Too many requests"
    assert r.headers["Retry-After"] == "4"  # one token at 0.25/s
    assert "API key" in body["detail"]
    # every route behind a key takes from the same bucket, and a refused request stores nothing
    problem(client.post("/v1/measurements", files={"file": ("m.csv", TINY_CSV)}, headers=h), 429)
    assert measurements_stored(db) == 0


def test_each_key_has_its_own_bucket(make_client: Any, db: Database) -> None:
    client = make_client(rate_limit_burst=2, rate_limit_per_s=0.1)
    first, other_tenant = auth(new_key(db)), auth(new_key(db))
    same_tenant = auth(new_key(db, "shared"))
    second_of_same = auth(new_key(db, "shared"))
    for h in (first, same_tenant):
        assert [client.get("/v1/jobs", headers=h).status_code for _ in range(2)] == [200, 200]
        problem(client.get("/v1/jobs", headers=h), 429)
    assert client.get("/v1/jobs", headers=other_tenant).status_code == 200
    assert client.get("/v1/jobs", headers=second_of_same).status_code == 200


def test_operations_routes_are_not_limited(make_client: Any, db: Database) -> None:
    client = make_client(rate_limit_burst=1, rate_limit_per_s=0.1)
    h = auth(new_key(db))
    assert client.get("/v1/jobs", headers=h).status_code == 200
    problem(client.get("/v1/jobs", headers=h), 429)
    for path in ("/healthz", "/readyz", "/metrics", "/openapi.json"):
        assert [client.get(path, headers=h).status_code for _ in range(5)] == [200] * 5, path
    # a request without a valid key is a 401, never a 429
    problem(client.get("/v1/jobs", headers=auth("babt_nope")), 401)


def test_zero_turns_the_limit_off(make_client: Any, db: Database) -> None:
    for changes in ({"rate_limit_per_s": 0.0}, {"rate_limit_burst": 0}):
        client = make_client(**{"rate_limit_burst": 2, "rate_limit_per_s": 0.1, **changes})
        h = auth(new_key(db))
        assert {client.get("/v1/jobs", headers=h).status_code for _ in range(6)} == {200}


def test_the_default_limit_leaves_room_for_a_busy_client(client: Any, db: Database) -> None:
    h = auth(new_key(db))
    codes = {client.get("/v1/jobs", headers=h).status_code for _ in range(100)}
    assert codes == {200}


def test_bucket_refills_at_its_rate_up_to_the_burst() -> None:
    now = [100.0]
    limiter = RateLimiter(rate_per_s=2.0, burst=3, clock=lambda: now[0])
    assert [limiter.take("a") for _ in range(3)] == [0.0, 0.0, 0.0]
    assert limiter.take("a") == pytest.approx(0.5)
    now[0] += 0.5  # one token back
    assert limiter.take("a") == 0.0
    assert limiter.take("a") == pytest.approx(0.5)
    now[0] += 60.0  # refilled to the burst, not beyond
    assert [limiter.take("a") for _ in range(4)][-1] == pytest.approx(0.5)
    assert limiter.take("b") == 0.0


def test_bucket_table_stays_bounded() -> None:
    now = [0.0]
    limiter = RateLimiter(rate_per_s=1.0, burst=2, clock=lambda: now[0])
    limiter.MAX_KEYS = 10
    for k in range(10):
        limiter.take(f"k{k}")
    limiter.take("k0")
    limiter.take("k0")  # k0 empty, the others hold a token
    now[0] += 1.0  # the others are full again, k0 holds one token
    limiter.take("new")
    assert set(limiter._buckets) == {"k0", "new"}
    assert limiter.take("k0") == 0.0
    assert limiter.take("k0") == pytest.approx(1.0)  # k0's bucket was kept


# --- uploads read at once -------------------------------------------------------------------


def test_an_upload_over_the_limit_is_503_and_stores_nothing(make_client: Any, db: Database) -> None:
    client = make_client(max_concurrent_uploads=1)
    h = auth(new_key(db))
    slots: UploadSlots = client.app.state.upload_slots
    assert slots.acquire()  # another upload being read
    r = client.post("/v1/measurements", files={"file": ("m.csv", TINY_CSV)}, headers=h)
    body = problem(r, 503)
    assert body["type"] == "/problems/too-many-uploads"
    assert r.headers["Retry-After"] == "2"
    channels = {"channels": [{"name": "bfd", "unit": "mm", "time_s": [0, 1e-6], "values": [0, 1]}]}
    problem(client.post("/v1/measurements", json=channels, headers=h), 503)
    assert measurements_stored(db) == 0
    slots.release()
    r = client.post("/v1/measurements", files={"file": ("m.csv", TINY_CSV)}, headers=h)
    assert r.status_code == 201, r.text
    assert client.post("/v1/measurements", json=channels, headers=h).status_code == 201
    assert slots.in_use == 0


def test_a_refused_or_broken_upload_gives_its_slot_back(make_client: Any, db: Database) -> None:
    client = make_client(max_concurrent_uploads=1)
    h = auth(new_key(db))
    bad = "time_s,bfd [mm]\n0,1\n1e-6,oops\n"
    problem(client.post("/v1/measurements", files={"file": ("bad.csv", bad)}, headers=h), 422)
    problem(client.post("/v1/measurements", files={"nofile": ("m.csv", "x")}, headers=h), 422)
    problem(
        client.post(
            "/v1/measurements", content=b"{", headers={**h, "Content-Type": "application/json"}
        ),
        400,
    )
    problem(
        client.post("/v1/measurements", content=b"x", headers={**h, "Content-Type": "text/csv"}),
        415,
    )
    assert client.app.state.upload_slots.in_use == 0
    r = client.post("/v1/measurements", files={"file": ("m.csv", TINY_CSV)}, headers=h)
    assert r.status_code == 201, r.text


def test_two_uploads_at_once_past_the_limit(
    make_client: Any, db: Database, monkeypatch: pytest.MonkeyPatch
) -> None:
    client = make_client(max_concurrent_uploads=1)
    h = auth(new_key(db))
    parsing, go_on = threading.Event(), threading.Event()
    read = upload.read_measurement_file

    def slow_read(*args: Any, **kwargs: Any) -> Any:
        parsing.set()
        assert go_on.wait(30)
        return read(*args, **kwargs)

    monkeypatch.setattr(upload, "read_measurement_file", slow_read)
    answers: list[Any] = []
    first = threading.Thread(
        target=lambda: answers.append(
            client.post("/v1/measurements", files={"file": ("a.csv", TINY_CSV)}, headers=h)
        )
    )
    first.start()
    try:
        assert parsing.wait(30)
        r = client.post("/v1/measurements", files={"file": ("b.csv", TINY_CSV)}, headers=h)
        assert problem(r, 503)["type"] == "/problems/too-many-uploads"
    finally:
        go_on.set()
        first.join(30)
    assert answers[0].status_code == 201, answers[0].text
    assert measurements_stored(db) == 1


# --- an upload's CSV read from its spooled file ---------------------------------------------


def _big_csv(rows: int) -> bytes:
    k = np.arange(rows)
    table = np.column_stack([k * 1e-7] + [np.sin(k / 1000.0) + j for j in range(3)])
    out = io.BytesIO()
    out.write(b"time_s,bfd#1 [mm],bfd#2 [mm],bfd#3 [mm]\n")
    np.savetxt(out, table, fmt="%.9e", delimiter=",")
    return out.getvalue()


def test_a_large_csv_is_read_in_a_fraction_of_its_size() -> None:
    data = _big_csv(60_000)  # 3.8 MB
    spooled = io.BytesIO(data)
    tracemalloc.start()
    try:
        channels = upload.read_measurement_file(spooled, mapping=None, format=None, name="m.csv")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert channels["bfd"].time_s.size == 60_000
    # blocks of float64 rows, then the channels (their mean of repeats most of it); a reader
    # holding the text, its lines and their cells peaks near 11 times the file's size
    assert peak < 3 * len(data), f"{peak / 2**20:.1f} MiB for {len(data) / 2**20:.1f} MiB"
