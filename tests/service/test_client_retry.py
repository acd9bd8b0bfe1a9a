"""The client's retries and errors without a service: ``httpx.MockTransport`` answers 429, 503
and lost connections, and the client must wait as told, keep its ``Idempotency-Key`` across
attempts, and raise ``BabtError`` subclasses carrying the problem+json."""

from __future__ import annotations

import asyncio
import random
import socket
from typing import Any

import httpx
import pytest

from service.client import (
    AsyncClient,
    Client,
    ConnectionFailed,
    RateLimited,
    RetryPolicy,
    ServiceUnavailable,
    ValidationFailed,
)
from service.client.retry import retry_after_s

JOB = {
    "id": "0190aaaa-0000-7000-8000-000000000001",
    "kind": "simulation",
    "name": None,
    "inputs": None,
    "status": "queued",
    "progress": 0.0,
    "stage": None,
    "created_at": "2026-01-01T00:00:00Z",
    "started_at": None,
    "finished_at": None,
    "attempts": 0,
    "run": 0,
    "error": None,
    "spec_sha256": None,
    "parent_id": None,
}
SPEC = {"projectile": {"velocity_m_s": 800}}


def problem(status: int, slug: str, **extra: Any) -> dict[str, Any]:
    return {"type": f"/problems/{slug}", "title": slug, "status": status, "detail": slug, **extra}


class Script:
    """Answers in order; records each request."""

    def __init__(self, *answers: Any) -> None:
        self.answers = list(answers)
        self.requests: list[httpx.Request] = []

    def __call__(self, request: httpx.Request) -> httpx.Response:
        self.requests.append(request)
        answer = self.answers.pop(0)
        if isinstance(answer, Exception):
            raise answer
        return answer


def sync_client(script: Script, sleeps: list[float], **kw: Any) -> Client:
    http = httpx.Client(base_url="http://babt.test", transport=httpx.MockTransport(script))
    policy = kw.pop("retries", RetryPolicy(retries=4, base_s=0.5, rng=random.Random(1)))
    return Client(api_key="k", http=http, retries=policy, sleep=sleeps.append, **kw)


def test_429_waits_retry_after_then_succeeds_with_the_same_idempotency_key() -> None:
    limited = httpx.Response(429, json=problem(429, "rate-limited"), headers={"Retry-After": "3"})
    script = Script(limited, limited, httpx.Response(202, json=JOB))
    sleeps: list[float] = []
    job = sync_client(script, sleeps).submit(SPEC)
    assert job.id == JOB["id"]
    assert len(script.requests) == 3
    keys = {r.headers["idempotency-key"] for r in script.requests}
    assert len(keys) == 1 and next(iter(keys)).startswith("babt-client-")
    assert all(r.headers["authorization"] == "Bearer k" for r in script.requests)
    # Retry-After honoured, with at most 10 % jitter on top
    assert len(sleeps) == 2 and all(3.0 <= s <= 3.3 for s in sleeps)


def test_503_and_lost_connections_back_off_exponentially_with_jitter() -> None:
    down = httpx.Response(503, json=problem(503, "database-unavailable"))
    lost = httpx.ConnectError("connection refused")
    script = Script(lost, down, lost, httpx.Response(200, json=JOB))
    sleeps: list[float] = []
    job = sync_client(script, sleeps).job(JOB["id"])
    assert job.status == "queued"
    assert len(sleeps) == 3
    for attempt, s in enumerate(sleeps):  # full jitter under base * 2**attempt
        assert 0.0 <= s <= 0.5 * 2**attempt
    assert len(set(sleeps)) == 3


def test_retries_run_out_into_the_problem() -> None:
    limited = httpx.Response(429, json=problem(429, "rate-limited"), headers={"Retry-After": "1"})
    script = Script(*[limited] * 3)
    sleeps: list[float] = []
    client = sync_client(script, sleeps, retries=RetryPolicy(retries=2))
    with pytest.raises(RateLimited) as caught:
        client.job("x")
    assert caught.value.status == 429 and caught.value.type == "/problems/rate-limited"
    assert len(script.requests) == 3 and len(sleeps) == 2

    script = Script(*[httpx.ConnectError("refused")] * 3)
    with pytest.raises(ConnectionFailed):
        sync_client(script, [], retries=RetryPolicy(retries=2)).job("x")

    script = Script(httpx.Response(503, json=problem(503, "too-many-uploads")))
    with pytest.raises(ServiceUnavailable):
        sync_client(script, [], retries=RetryPolicy(retries=0)).job("x")


def test_a_422_is_not_retried_and_carries_the_fields() -> None:
    errors = [{"field": "projectile.velocity_m_s", "message": "at most 2000"}]
    script = Script(httpx.Response(422, json=problem(422, "validation-error", errors=errors)))
    with pytest.raises(ValidationFailed) as caught:
        sync_client(script, []).submit(SPEC)
    assert len(script.requests) == 1
    exc = caught.value
    assert (exc.status, exc.type, exc.errors) == (422, "/problems/validation-error", errors)
    assert "POST" in str(exc) and "/v1/jobs" in str(exc)


def test_retry_after_as_an_http_date() -> None:
    r = httpx.Response(429, headers={"Retry-After": "Wed, 21 Oct 2015 07:28:00 GMT"})
    assert retry_after_s(r) == 0.0  # in the past: at once
    assert retry_after_s(httpx.Response(429, headers={"Retry-After": "soon"})) is None
    assert retry_after_s(httpx.Response(429)) is None


def test_async_client_retries_the_same_way() -> None:
    limited = httpx.Response(429, json=problem(429, "rate-limited"), headers={"Retry-After": "2"})
    script = Script(limited, httpx.ReadTimeout("lost"), httpx.Response(202, json=JOB))
    sleeps: list[float] = []

    async def record(s: float) -> None:
        sleeps.append(s)

    async def go() -> str:
        http = httpx.AsyncClient(base_url="http://babt.test", transport=httpx.MockTransport(script))
        policy = RetryPolicy(retries=3, base_s=0.5, rng=random.Random(2))
        async with AsyncClient(api_key="k", http=http, retries=policy, sleep=record) as babt:
            job = await babt.submit(SPEC, idempotency_key="mine")
        await http.aclose()
        return job.id

    assert asyncio.run(go()) == JOB["id"]
    assert [r.headers["idempotency-key"] for r in script.requests] == ["mine"] * 3
    assert 2.0 <= sleeps[0] <= 2.2 and 0.0 <= sleeps[1] <= 1.0


def test_babt_submit_without_a_key_or_a_service(
    tmp_path: Any, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from service.cli import main

    spec = tmp_path / "spec.json"
    spec.write_text('{"projectile": {"velocity_m_s": 800}}')
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("BABT_API_KEY", raising=False)
    assert main(["submit", str(spec)]) == 2
    assert "no API key" in capsys.readouterr().err
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    assert main(["submit", str(spec), "--key", "k", "--url", f"http://127.0.0.1:{port}"]) == 2
    err = capsys.readouterr().err
    assert f"no answer from http://127.0.0.1:{port}" in err and "ConnectError" in err
