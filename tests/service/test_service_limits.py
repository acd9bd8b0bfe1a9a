"""The API process's limits: a token bucket per API key (429 with Retry-After), measurement
uploads read at once (503 with Retry-After), and the streamed CSV reader of uploads, which
answers as the solver's reader does and holds a fraction of the file in memory."""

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
from solver.validation import MeasurementError
from solver.validation.io.io_csv import read_measurement_csv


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


# --- the streamed CSV reader ------------------------------------------------------------------

GOOD = {
    "plain": "time_s,bfd [mm]\n0,1\n1e-6,2\n2e-6,3\n",
    "repeats, directives, missing cells": (
        "# a comment\n# cfc bfd 1000\n# sigma bfd 0.05\n"
        "time_s,bfd#1 [mm],bfd#2 [mm],plate.back_velocity [mm/ms]\n"
        "0,1,,5\n\n1e-6, 2 ,2.5,6\n2e-6,3,3.5,\n3e-6,4,4.5,8\n"
    ),
    "BOM and CRLF": "\ufefftime_s,bfd [mm]\r\n0,1\r\n1e-6,2\r\n",
    "CR only and a form feed": "time_s,bfd [cm]\r0,1\r1e-6,2\x0c2e-6,3\r",
    "no final newline, ms": "time_s,bfd [m]\n0,0.001\n1e-3,0.002",
}
BAD = {
    "no header": "# only a comment\n\n",
    "bad directive after a bad header": "time_s,bfd [furlong]\n0,1\n# cfc bfd\n",
    "bad header": "time_s,bfd [furlong]\n0,1\n1,2\n",
    "first column": "t,bfd [mm]\n0,1\n1,2\n",
    "one row and a bad cell": "time_s,bfd [mm]\n0,x\n",
    "cell count": "time_s,bfd [mm]\n0,1\n1e-6,2,3\n2e-6,x\n",
    "time missing": "time_s,bfd [mm]\n0,1\n,2\n",
    "not finite": "time_s,bfd [mm]\n0,1\n1e-6,nan\n2e-6,oops\n",
    "time does not increase": "time_s,bfd [mm]\n0,1\n1e-6,2\n2e-6,3\n2e-6,4\n",
    "plain and repeat": "time_s,bfd [mm],bfd#1 [mm]\n0,1,1\n1e-6,2,2\n",
    "repeat twice": "time_s,bfd#1 [mm],bfd#1 [m]\n0,1,1\n1e-6,2,2\n",
    "directive names no column": "# cfc heart.disp 60\ntime_s,bfd [mm]\n0,1\n1e-6,2\n",
    "second cfc": "# cfc bfd 60\n# CFC bfd 60\ntime_s,bfd [mm]\n0,1\n1e-6,2\n",
    "bad sigma": "# sigma bfd -1\ntime_s,bfd [mm]\n0,1\n1e-6,2\n",
    "no samples": "time_s,bfd [mm]\n0,\n1e-6,\n",
}
PAST_READ_AHEAD = b"# padding\n" * 4000  # the text reader decodes 8 kB at a time
LATIN1 = {  # not UTF-8 somewhere: the whole file is read as ISO-8859-1
    "good": "time_s,bfd [mm]\n# caf\xe9\n0,1\n1e-6,2\n".encode("latin-1"),
    "an error before the byte that is not UTF-8": (
        "time_s,bfd [mm]\n0,1\n1e-6,\u00e9\n".encode() + PAST_READ_AHEAD + b"# \xe9\n"
    ),
    "a bad directive before it": (
        "# cfc b\u00e9\ntime_s,bfd [mm]\n0,1\n1e-6,2\n".encode() + PAST_READ_AHEAD + b"\xff"
    ),
}


def _both(data: bytes) -> tuple[Any, Any]:
    """(the solver's answer, the streamed reader's answer): a ChannelSet or the error."""
    answers = []
    for read in (
        lambda: read_measurement_csv(data, name="m.csv"),
        lambda: upload.read_csv(io.BytesIO(data), label="m.csv"),
    ):
        try:
            answers.append(read())
        except MeasurementError as exc:
            answers.append(exc)
    return answers[0], answers[1]


def _same(expected: Any, got: Any) -> None:
    if isinstance(expected, MeasurementError):
        assert isinstance(got, MeasurementError), got
        assert (str(got), got.line, got.field) == (str(expected), expected.line, expected.field)
        return
    assert not isinstance(got, MeasurementError), got
    assert list(got.channels) == list(expected.channels)
    for name, want in expected.channels.items():
        have = got.channels[name]
        assert (have.unit, have.cfc, have.sigma, have.source) == (
            want.unit,
            want.cfc,
            want.sigma,
            want.source,
        )
        np.testing.assert_array_equal(have.time_s, want.time_s)
        np.testing.assert_array_equal(have.values, want.values)
        assert len(have.repeats) == len(want.repeats)
        for a, b in zip(have.repeats, want.repeats, strict=True):
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("block_values", [1, 5, upload.BLOCK_VALUES])
@pytest.mark.parametrize(
    "data",
    [pytest.param(t.encode(), id=k) for k, t in {**GOOD, **BAD}.items()]
    + [pytest.param(b, id=f"latin-1: {k}") for k, b in LATIN1.items()],
)
def test_streamed_reader_answers_as_the_solvers(
    data: bytes, block_values: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(upload, "BLOCK_VALUES", block_values)
    expected, got = _both(data)
    _same(expected, got)


def test_the_cases_reach_every_answer() -> None:
    """The cases above are no parity by accident: each good one reads, each bad one fails
    with its own message."""
    for text in GOOD.values():
        assert not isinstance(_both(text.encode())[0], MeasurementError)
    messages = {str(_both(text.encode())[0]) for text in BAD.values()}
    assert len(messages) == len(BAD)
    latin = _both(LATIN1["an error before the byte that is not UTF-8"])[1]
    assert "'Ã©' is not a finite number" in str(latin)
    assert "got 'bÃ©'" in str(_both(LATIN1["a bad directive before it"])[1])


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
    # blocks of float64 rows, then the channels (their mean of repeats most of it); the
    # solver's reader, holding the text, its lines and their cells, peaks near 11 times the
    # file's size
    assert peak < 3 * len(data), f"{peak / 2**20:.1f} MiB for {len(data) / 2**20:.1f} MiB"
