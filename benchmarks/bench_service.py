"""Service benchmarks (prints figures; asserts nothing).

1. Job submissions per second over HTTP: ``babt serve --workers 0`` and a client with several
   threads posting the paper's spec (each a new job: validation, hash, insert, 202).
2. End-to-end overhead of HTTP + queue + storage against calling the solver directly with the
   same number of processes: the same M solves (distinct velocities, so no result reuse) once
   through a spawn pool calling ``solver.simulate`` and once submitted to ``babt serve
   --workers P`` and polled until all have ended. Both warm their kernels first. Also the
   per-job queue and storage time from the database: (finished - started) - solve wall time.

On SQLite (a fresh file) and PostgreSQL (a fresh database on 127.0.0.1:5432, when reachable).
The machine has 2 shared cores, and the client, the API and the workers share them: figures
move by 10-20 % between runs.

    .venv/bin/python benchmarks/bench_service.py [--submissions 1000] [--jobs 8] [--processes 2]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import secrets
import socket
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import httpx
import sqlalchemy as sa

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the solver, also in the spawned processes (they get sys.path)
PAPER_B1 = json.loads((ROOT / "examples" / "paper_b1.json").read_text())
PG_ADMIN = "postgresql+psycopg://postgres@127.0.0.1:5432/postgres"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Serve:
    """``babt serve`` in a subprocess, with a key for a fresh tenant."""

    def __init__(self, database_url: str, workers: int, log: Path) -> None:
        self.env = {k: v for k, v in os.environ.items() if not k.startswith("BABT_")}
        self.env.update(
            DATABASE_URL=database_url, BABT_REUSE_RESULTS="false", BABT_LOG_LEVEL="WARNING"
        )
        self.env["BABT_RATE_LIMIT_PER_S"] = "0"  # one key posts as fast as it can
        babt = [sys.executable, "-m", "service.cli"]
        out = subprocess.run(
            [*babt, "keys", "create", "--tenant", "bench"],
            cwd=ROOT,
            env=self.env,
            capture_output=True,
            text=True,
            check=True,
        )
        self.key = out.stdout.split()[-1]
        self.port = _free_port()
        self._log = open(log, "wb")  # noqa: SIM115
        self.proc = subprocess.Popen(
            [*babt, "serve", "--port", str(self.port), "--workers", str(workers)],
            cwd=ROOT,
            env=self.env,
            stdout=self._log,
            stderr=subprocess.STDOUT,
        )
        self.url = f"http://127.0.0.1:{self.port}"
        deadline = time.monotonic() + 120
        while True:
            try:
                if httpx.get(f"{self.url}/readyz", timeout=2).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            if time.monotonic() > deadline or self.proc.poll() is not None:
                raise SystemExit(f"babt serve did not start; see {log}")
            time.sleep(0.2)
        self.headers = {"Authorization": f"Bearer {self.key}"}

    def stop(self) -> None:
        self.proc.terminate()
        self.proc.wait(60)
        self._log.close()


def bench_submissions(database_url: str, n: int, threads: int, tmp: Path) -> float:
    srv = Serve(database_url, 0, tmp / "serve-submit.log")
    try:
        body = json.dumps(PAPER_B1).encode()
        headers = {**srv.headers, "Content-Type": "application/json"}
        clients = [httpx.Client(base_url=srv.url, headers=headers) for _ in range(threads)]

        def post(k: int) -> int:
            return clients[k % threads].post("/v1/jobs", content=body).status_code

        with ThreadPoolExecutor(threads) as pool:
            list(pool.map(post, range(min(50, n))))  # warm the connections and the app
            t0 = time.perf_counter()
            codes = list(pool.map(post, range(n)))
            elapsed = time.perf_counter() - t0
        for c in clients:
            c.close()
        assert all(c == 202 for c in codes), set(codes)
        return n / elapsed
    finally:
        srv.stop()


def _specs(m: int) -> list[dict[str, Any]]:
    return [
        {**PAPER_B1, "projectile": {**PAPER_B1["projectile"], "velocity_m_s": 860.0 + k}}
        for k in range(m)
    ]


def _direct_init() -> None:
    os.environ["NUMBA_NUM_THREADS"] = "1"
    import solver

    solver.warm_up()


def _direct_solve(spec: dict[str, Any]) -> float:
    import solver
    from solver.spec import parse_spec

    t0 = time.perf_counter()
    solver.simulate(parse_spec(spec))
    return time.perf_counter() - t0


def bench_direct(m: int, processes: int) -> tuple[float, float]:
    """(wall time of M solves on a spawn pool, mean solve time)."""
    ctx = mp.get_context("spawn")
    with ctx.Pool(processes, initializer=_direct_init) as pool:
        pool.map(_direct_solve, _specs(processes), chunksize=1)  # every process warm
        t0 = time.perf_counter()
        times = pool.map(_direct_solve, _specs(m), chunksize=1)
        return time.perf_counter() - t0, sum(times) / len(times)


def bench_service_e2e(database_url: str, m: int, processes: int, tmp: Path) -> dict[str, float]:
    srv = Serve(database_url, processes, tmp / "serve-e2e.log")
    try:
        with httpx.Client(base_url=srv.url, headers=srv.headers, timeout=30) as http:
            warm = [http.post("/v1/jobs", json=s).headers["location"] for s in _specs(processes)]
            _wait_all(http, warm, timeout=600)  # every worker warm and polling
            specs = [{**s, "name": f"bench {k}"} for k, s in enumerate(_specs(m))]
            for s in specs:  # distinct physics from the warm-up jobs
                s["projectile"] = {
                    **s["projectile"],
                    "velocity_m_s": s["projectile"]["velocity_m_s"] + 0.5,
                }
            t0 = time.perf_counter()
            locations = [http.post("/v1/jobs", json=s).headers["location"] for s in specs]
            _wait_all(http, locations, timeout=1200)
            elapsed = time.perf_counter() - t0
        ids = [loc.rsplit("/", 1)[1] for loc in locations]
        from service.engine.models import Job, Result

        engine = sa.create_engine(database_url)
        with engine.connect() as conn:
            rows = conn.execute(
                sa.select(Job.started_at, Job.finished_at, Result.wall_s)
                .join(Result, Result.id == Job.result_id)
                .where(Job.id.in_(ids))
            ).all()
        engine.dispose()
        queue_s = [(r.finished_at - r.started_at).total_seconds() - r.wall_s for r in rows]
        solve_s = [r.wall_s for r in rows]
        return {
            "elapsed_s": elapsed,
            "mean_queue_storage_s": sum(queue_s) / len(queue_s),
            "mean_solve_s": sum(solve_s) / len(solve_s),
        }
    finally:
        srv.stop()


def _wait_all(http: httpx.Client, locations: list[str], timeout: float) -> None:
    """Poll the job list (one request per 0.1 s, light on the shared cores) until all end."""
    deadline = time.monotonic() + timeout
    pending = {loc.rsplit("/", 1)[1] for loc in locations}
    while pending:
        for job in http.get("/v1/jobs", params={"limit": 200}).json()["items"]:
            if job["id"] in pending and job["status"] not in ("queued", "running"):
                if job["status"] != "succeeded":
                    raise SystemExit(f"job {job['id']} {job['status']}: {job['error']}")
                pending.discard(job["id"])
        if time.monotonic() > deadline:
            raise SystemExit(f"{len(pending)} jobs still pending")
        time.sleep(0.1)


class FreshDatabases:
    """Fresh databases per benchmark part (a part must not see another's queued jobs)."""

    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self.created: list[str] = []
        self.admin: sa.Engine | None = None

    def pg_available(self) -> bool:
        try:
            self.admin = sa.create_engine(
                PG_ADMIN, isolation_level="AUTOCOMMIT", connect_args={"connect_timeout": 3}
            )
            with self.admin.connect():
                return True
        except Exception as exc:
            print(f"PostgreSQL skipped: {str(exc).splitlines()[0]}")
            return False

    def new(self, backend: str) -> str:
        name = f"babt_bench_{secrets.token_hex(3)}"
        if backend == "sqlite":
            return f"sqlite:///{self.tmp / (name + '.db')}"
        assert self.admin is not None
        with self.admin.connect() as conn:
            conn.exec_driver_sql(f'CREATE DATABASE "{name}"')
        self.created.append(name)
        return f"postgresql+psycopg://postgres@127.0.0.1:5432/{name}"

    def drop_all(self) -> None:
        if self.admin is None:
            return
        with self.admin.connect() as conn:
            for name in self.created:
                conn.exec_driver_sql(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')
        self.admin.dispose()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--submissions", type=int, default=1000)
    parser.add_argument("--threads", type=int, default=8)
    parser.add_argument("--jobs", type=int, default=8)
    parser.add_argument("--processes", type=int, default=2)
    parser.add_argument("--backends", default="sqlite,postgres")
    parser.add_argument("--parts", default="submit,e2e", help="submit, e2e or both")
    args = parser.parse_args()
    print(f"machine: {os.cpu_count()} cores (shared); figures vary 10-20 % run to run")
    parts = args.parts.split(",")
    with tempfile.TemporaryDirectory() as d:
        dbs = FreshDatabases(Path(d))
        backends = [b for b in args.backends.split(",") if b != "postgres" or dbs.pg_available()]
        try:
            for backend in backends:
                if "submit" in parts:
                    rate = bench_submissions(
                        dbs.new(backend), args.submissions, args.threads, Path(d)
                    )
                    print(
                        f"[{backend}] submissions over HTTP: {rate:.0f} jobs/s "
                        f"({args.submissions} POSTs, {args.threads} client threads)"
                    )
                if "e2e" not in parts:
                    continue
                # Direct right before, so both see the same load on the shared machine.
                direct_s, direct_solve = bench_direct(args.jobs, args.processes)
                print(
                    f"[{backend}] direct: {args.jobs} paper_b1 solves on {args.processes} spawn "
                    f"processes: {direct_s:.2f} s (mean solve {direct_solve:.2f} s)"
                )
                e2e = bench_service_e2e(dbs.new(backend), args.jobs, args.processes, Path(d))
                overhead = 100 * (e2e["elapsed_s"] - direct_s) / direct_s
                per_job = 100 * e2e["mean_queue_storage_s"] / e2e["mean_solve_s"]
                print(
                    f"[{backend}] service: {args.jobs} solves on {args.processes} workers: "
                    f"{e2e['elapsed_s']:.2f} s, end-to-end overhead {overhead:+.1f} % "
                    f"vs direct; queue+storage per job {1000 * e2e['mean_queue_storage_s']:.0f} "
                    f"ms = {per_job:.1f} % of its solve ({e2e['mean_solve_s']:.2f} s)"
                )
        finally:
            dbs.drop_all()


if __name__ == "__main__":
    main()
