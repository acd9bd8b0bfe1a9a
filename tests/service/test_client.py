"""``service.client`` against the real service.

In-process (the app and its database through FastAPI's test client, no workers): a 422 raises
``ValidationFailed`` with the problem's fields, a submit whose answer is lost is retried under
its idempotency key and makes one job, and the other problems map to their classes.

Through ``babt serve --workers 1`` in a subprocess on a free port (slow: worker processes and
real solves of a short, coarse spec): submit, wait with a progress callback, the typed result,
histories as pandas and numpy, the async client, and ``babt submit --wait``. SQLite and
PostgreSQL.
"""

from __future__ import annotations

import asyncio
import json
import math
import os
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from svc_helpers import ROOT, SHORT_SPEC, extra_pg_database, wait_for, worker_env

from service.client import (
    AsyncClient,
    Client,
    Conflict,
    Job,
    NotFound,
    ResultSummary,
    Unauthorized,
    ValidationFailed,
    WaitTimeout,
)

# in-process: the app on the test database


class LoseFirstAnswer(httpx.BaseTransport):
    """Sends every request to the app, but loses the answer to the first POST (as a dropped
    connection would after the server had acted on it)."""

    def __init__(self, inner: httpx.BaseTransport) -> None:
        self.inner = inner
        self.posts = 0

    def handle_request(self, request: httpx.Request) -> httpx.Response:
        answer = self.inner.handle_request(request)
        answer.read()
        if request.method == "POST":
            self.posts += 1
            if self.posts == 1:
                raise httpx.ReadTimeout("the answer was lost", request=request)
        return httpx.Response(answer.status_code, headers=answer.headers, content=answer.content)


def test_a_retried_submit_makes_one_job(client: Any, tenant: tuple[int, str]) -> None:
    lossy = LoseFirstAnswer(client._transport)
    http = httpx.Client(base_url=str(client.base_url), transport=lossy)
    with Client(api_key=tenant[1], http=http, sleep=lambda _s: None) as babt:
        job = babt.submit(SHORT_SPEC, name="retried once")
        assert lossy.posts == 2  # the first answer was lost; the retry answered the same job
        assert job.status == "queued" and job.name == "retried once"
        page = babt.jobs(name="retried once")
        assert [j.id for j in page.items] == [job.id]
        again = babt.submit(SHORT_SPEC, name="retried once")  # a new key: a new job
        assert again.id != job.id
    http.close()


def test_a_422_raises_with_the_problems_fields(client: Any, tenant: tuple[int, str]) -> None:
    bad = json.loads(json.dumps(SHORT_SPEC))
    bad["projectile"]["velocity_m_s"] = 5000
    bad["solver"]["t_end_us"] = "long"
    with Client(api_key=tenant[1], http=client) as babt:
        with pytest.raises(ValidationFailed) as caught:
            babt.submit(bad)
    exc = caught.value
    assert exc.status == 422 and exc.type == "/problems/validation-error"
    fields = {e["field"] for e in exc.errors}
    assert {"projectile.velocity_m_s", "solver.t_end_us"} <= fields
    assert exc.problem["errors"] == exc.errors


def test_problems_map_to_their_classes(client: Any, tenant: tuple[int, str]) -> None:
    with Client(api_key=tenant[1], http=client) as babt:
        job = babt.submit(SHORT_SPEC)
        with pytest.raises(Conflict) as conflict:
            babt.result(job)  # queued: no result yet
        assert conflict.value.status == 409
        with pytest.raises(NotFound):
            babt.job("0190aaaa-0000-7000-8000-000000000001")
        with pytest.raises(WaitTimeout) as timeout:
            babt.wait(job, timeout=0.3)  # no worker: it stays queued
        assert isinstance(timeout.value.last, Job) and timeout.value.last.status == "queued"
        assert babt.cancel(job).status == "cancelled"
        assert babt.wait(job).status == "cancelled"
    with Client(api_key="not-a-key", http=client) as babt, pytest.raises(Unauthorized):
        babt.job(job)


# the service in a subprocess, with one worker


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Service:
    def __init__(self, url: str, key: str, env: dict[str, str]) -> None:
        self.url, self.key, self.env = url, key, env


@pytest.fixture(
    scope="module",
    params=[
        pytest.param("sqlite", marks=pytest.mark.slow),
        pytest.param("postgres", marks=[pytest.mark.slow, pytest.mark.postgres]),
    ],
)
def service(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[Service]:
    tmp = tmp_path_factory.mktemp("client")
    if request.param == "sqlite":
        database_url = f"sqlite:///{tmp / 'babt.db'}"
    else:
        database_url = extra_pg_database("client")
    env = worker_env(
        database_url, BABT_LEASE_SECONDS="10", BABT_HEARTBEAT_SECONDS="0.2", BABT_LOG_LEVEL="INFO"
    )
    babt = [sys.executable, "-m", "service.cli"]
    out = subprocess.run(
        [*babt, "keys", "create", "--tenant", "client"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    port = _free_port()
    log = open(tmp / "serve.log", "wb")  # noqa: SIM115
    proc = subprocess.Popen(
        [*babt, "serve", "--port", str(port), "--workers", "1"],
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

    try:
        wait_for(ready, 180, "babt serve to be ready", every=0.2)
        yield Service(url, out.stdout.split()[-1], env)
    finally:
        proc.terminate()
        try:
            proc.wait(60)
        finally:
            if proc.poll() is None:
                proc.kill()
            log.close()


@pytest.fixture(scope="module")
def solved(service: Service) -> tuple[Job, list[Job]]:
    """A short solve submitted and waited for, with every state the progress callback saw."""
    seen: list[Job] = []
    with Client(service.url, service.key) as babt:
        job = babt.submit(SHORT_SPEC, name="client short")
        assert job.status == "queued"
        done = babt.wait(job, progress=seen.append, timeout=300)
    return done, seen


def test_submit_and_wait_with_progress(solved: tuple[Job, list[Job]]) -> None:
    job, seen = solved
    assert job.status == "succeeded" and job.name == "client short"
    assert job.progress == 1.0 and job.finished_at is not None
    assert seen[-1] == job and all(s.id == job.id for s in seen)
    assert all(not s.done for s in seen[:-1])  # the callback sees every poll, then the end
    running = [s for s in seen if s.status == "running"]
    assert running, [s.status for s in seen]
    by_run: dict[int, list[float]] = {}
    for s in running:
        by_run.setdefault(s.run, []).append(s.progress)
    assert all(p == sorted(p) for p in by_run.values())  # progress only grows within a run


def test_result_is_typed(service: Service, solved: tuple[Job, list[Job]]) -> None:
    job, _ = solved
    with Client(service.url, service.key) as babt:
        summary = babt.result(job)
        raw = httpx.get(
            f"{service.url}/v1/jobs/{job.id}/result",
            headers={"Authorization": f"Bearer {service.key}"},
        ).json()
    assert isinstance(summary, ResultSummary)
    assert summary.job is not None and summary.job.id == job.id
    assert summary.bfd is not None and summary.bfd.peak_mm == raw["bfd"]["peak_mm"] > 0
    assert summary.vc_local is not None and summary.vc_local.risk is not None
    assert summary.vc_local.risk.p_ais4_plus == raw["vc_local"]["risk"]["p_ais4_plus"]
    assert summary.peaks is not None and summary.peaks["bfd"].unit == "m"
    assert summary.stages is not None and summary.stages["II"].start_us == 8.0
    assert summary.provenance is not None
    assert summary.provenance.spec_sha256 == job.spec_sha256
    assert summary.energy is not None and summary.energy.model_extra is not None
    assert summary.energy.model_extra["kinetic_j"] == raw["energy"]["kinetic_j"]  # extra kept
    assert summary.at("/vc_local/risk/p_ais4_plus") == summary.vc_local.risk.p_ais4_plus
    lung = raw["peaks"]["right_lung.pressure"]
    assert summary.at("/peaks/right_lung.pressure/max") == lung["max"]
    assert summary.at("/bfd/no_such_field") is None


def test_histories_as_pandas_and_numpy(service: Service, solved: tuple[Job, list[Job]]) -> None:
    job, _ = solved
    channels = ["bfd", "right_lung.pressure"]
    with Client(service.url, service.key) as babt:
        frame = babt.histories(job, channels)
        arrays = babt.histories(job, channels, as_="numpy")
        summary = babt.result(job)
    assert list(frame.columns) == channels and frame.index.name == "time_s"
    assert frame.attrs["units"] == {"bfd": "m", "right_lung.pressure": "Pa"}
    assert sorted(arrays) == sorted(["time_s", *channels])
    np.testing.assert_allclose(frame.index.to_numpy(), arrays["time_s"])
    np.testing.assert_allclose(frame["bfd"].to_numpy(), arrays["bfd"], equal_nan=True)
    assert summary.bfd is not None and summary.bfd.peak_mm is not None
    assert math.isclose(float(np.nanmax(arrays["bfd"])) * 1e3, summary.bfd.peak_mm, rel_tol=1e-9)
    assert 150 < len(frame) < 250  # 200 us at 1 us


def test_async_client(service: Service, solved: tuple[Job, list[Job]]) -> None:
    done, _ = solved

    async def go() -> tuple[Job, ResultSummary, Any]:
        async with AsyncClient(service.url, service.key) as babt:
            job = await babt.job(done.id)
            summary = await babt.result(job)
            frame = await babt.histories(job, "bfd")
            with pytest.raises(ValidationFailed):
                await babt.submit({"projectile": {"velocity_m_s": -1}})
            return await babt.wait(job, timeout=5), summary, frame

    job, summary, frame = asyncio.run(go())
    assert job == done
    assert summary.bfd is not None and summary.bfd.peak_mm is not None
    assert math.isclose(float(frame["bfd"].max()) * 1e3, summary.bfd.peak_mm, rel_tol=1e-9)


def test_babt_submit_wait(service: Service, tmp_path: Path) -> None:
    spec = tmp_path / "short.json"
    spec.write_text(json.dumps(SHORT_SPEC))
    env = {k: v for k, v in service.env.items() if k != "BABT_API_KEY"}
    (tmp_path / ".babt_key").write_text(service.key + "\n")  # the key from the working directory
    out = subprocess.run(
        [sys.executable, "-m", "service.cli", "submit", str(spec), "--wait", "--url", service.url],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    job_id = lines[0]
    assert lines[1] == "status succeeded"
    values = dict(line.split(" ", 1) for line in lines[2:])
    assert "100%" in out.stderr  # the progress bar ended full
    with Client(service.url, service.key) as babt:
        summary = babt.result(job_id)
    assert summary.bfd is not None and summary.bfd.peak_mm is not None
    assert math.isclose(float(values["/bfd/peak_mm"]), summary.bfd.peak_mm, rel_tol=1e-5)
    assert float(values["/vc_local/risk/p_ais4_plus"]) == pytest.approx(
        summary.at("/vc_local/risk/p_ais4_plus"), rel=1e-5
    )

    # without --wait: only the id; a spec the service refuses: status 2 naming the field
    (tmp_path / ".babt_key").unlink()
    env["BABT_API_KEY"] = service.key
    quick = subprocess.run(
        [sys.executable, "-m", "service.cli", "submit", str(spec), "--url", service.url],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert quick.returncode == 0 and len(quick.stdout.split()) == 1, quick.stderr
    spec.write_text(json.dumps({**SHORT_SPEC, "projectile": {"velocity_m_s": 5000}}))
    bad = subprocess.run(
        [sys.executable, "-m", "service.cli", "submit", str(spec), "--url", service.url],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert bad.returncode == 2 and "projectile.velocity_m_s" in bad.stderr, bad.stderr
    assert os.environ.get("BABT_API_KEY") != service.key  # the test's own environment untouched


def test_sweep_through_the_client(service: Service) -> None:
    axes = [{"path": "armor.layers[1].thickness_mm", "values": [10.0, 14.0]}]
    outputs = ["/bfd/peak_mm", "/armor/areal_density_kg_m2"]
    seen: list[Any] = []
    with Client(service.url, service.key) as babt:
        sweep = babt.create_sweep(
            SHORT_SPEC, axes=axes, design={"kind": "grid"}, name="client grid", outputs=outputs
        )
        assert sweep.designs_total == 2 and sweep.status in ("queued", "running")
        done = babt.wait_sweep(sweep, progress=seen.append, timeout=300)
        assert done.status == "succeeded" and done.designs_done == 2 and seen[-1] == done
        frame = babt.sweep_table(done)
        csv = babt.sweep_table(done, as_="csv")
        front = babt.pareto(done, outputs)
        scatter = babt.sweep_plot(done, "scatter")
        pareto_png = babt.sweep_plot(done, "pareto", outputs)
        with pytest.raises(Conflict) as not_sobol:
            babt.sensitivity(done, "/bfd/peak_mm")
        assert [s.id for s in babt.sweeps(limit=5)][0] == done.id
    backing = "armor.layers[1].thickness_mm"
    assert list(frame.index) == [0, 1] and list(frame[backing]) == [10.0, 14.0]
    assert (frame["status"] == "succeeded").all()
    for row in done.rows:
        assert frame.loc[row.design, "/bfd/peak_mm"] == row.outputs["/bfd/peak_mm"]
    assert frame["/armor/areal_density_kg_m2"].is_monotonic_increasing  # the thicker backing
    assert 1 <= len(front.front) <= 2 and front.designs_considered == 2
    assert [o.pointer for o in front.objectives] == outputs
    assert csv.count("\n") >= 3 and backing in csv
    assert scatter.startswith(b"\x89PNG") and pareto_png.startswith(b"\x89PNG")
    assert not_sobol.value.type == "/problems/not-a-sobol-design"


def _dominates(a: list[float], b: list[float]) -> bool:
    return all(x <= y for x, y in zip(a, b, strict=True)) and a != b


def test_sweep_backing_example(service: Service, tmp_path: Path) -> None:
    """examples/sweep_backing.py at 4 designs of a short, coarse case: its Pareto set is the
    non-dominated set of the sweep's table, and both plots are written."""
    env = {**service.env, "BABT_API_KEY": service.key}
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "sweep_backing.py"), "--designs", "4",
         "--t-end-us", "200", "--mesh-scale", "2", "--url", service.url,
         "--out", str(tmp_path / "plots")],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    sweep_id = lines[0].split()[1].rstrip(":")
    assert "4 designs" in lines[0]
    header = next(i for i, line in enumerate(lines) if line.split()[:2] == ["design", "backing_mm"])
    rows = lines[header + 1 : next(i for i, line in enumerate(lines) if line.startswith("wrote"))]
    printed = sorted(int(line.split()[0]) for line in rows)
    with Client(service.url, service.key) as babt:
        sweep = babt.sweep(sweep_id)
    assert sweep.status == "succeeded" and sweep.designs_total == 4
    objectives = ["/armor/areal_density_kg_m2", "/bfd/peak_mm", "/vc_local/risk/p_ais4_plus"]
    points = {
        r.design: [float(r.outputs[p]) for p in objectives]
        for r in sweep.rows
        if r.status == "succeeded" and all(r.outputs.get(p) is not None for p in objectives)
    }
    front = sorted(
        d for d, v in points.items() if not any(_dominates(w, v) for w in points.values())
    )
    assert printed == front and front
    for name in ("scatter.png", "pareto.png"):
        assert (tmp_path / "plots" / name).read_bytes().startswith(b"\x89PNG")
