"""Job kinds that exercise the queue without the solver (loaded by workers in the tests through
``BABT_KIND_MODULES=babt_test_kinds``).

``test.sleep`` sleeps in short chunks, checking ``cancelled()`` and reporting progress, and
appends one line per start and end to ``payload["log"]`` so the tests can check that no job ran
twice at once. ``payload["fail"]``: ``"permanent"`` or ``"transient"``. ``test.fanout`` spawns
``payload["n"]`` sleep children and, continued, sums what they report.
"""

from __future__ import annotations

import json
import os
import time

from service.engine import kinds


def _log(path: str | None, **record: object) -> None:
    if not path:
        return
    line = json.dumps(record) + "\n"
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, line.encode())
    finally:
        os.close(fd)


def sleep_job(ctx: kinds.JobContext) -> kinds.Outcome:
    seconds = float(ctx.payload.get("seconds", 0.0))
    log = ctx.payload.get("log")
    _log(log, event="start", job=ctx.job_id, attempt=ctx.attempts, pid=os.getpid(), t=time.time())
    t0 = time.monotonic()
    while (elapsed := time.monotonic() - t0) < seconds:
        if ctx.cancelled():
            _log(log, event="stopped", job=ctx.job_id, attempt=ctx.attempts, t=time.time())
            raise kinds.JobCancelled
        ctx.progress(elapsed / seconds, "sleeping")
        time.sleep(min(0.02, seconds - elapsed))
    fail = ctx.payload.get("fail")
    if fail == "permanent":
        raise kinds.PermanentFailure("test_failure", "asked to fail")
    if fail == "transient":
        raise RuntimeError("asked to fail this attempt")
    _log(log, event="end", job=ctx.job_id, attempt=ctx.attempts, pid=os.getpid(), t=time.time())
    return kinds.Succeeded(
        summary={"slept_s": seconds, "attempt": ctx.attempts, "value": ctx.payload.get("value", 0)}
    )


def fanout_job(ctx: kinds.JobContext) -> kinds.Outcome:
    if ctx.step == 0:
        n = int(ctx.payload["n"])
        children = [
            kinds.ChildJob(
                "test.sleep", {"seconds": 0.05, "value": k, "log": ctx.payload.get("log")}
            )
            for k in range(n)
        ]
        return kinds.Spawn(children, next_step=1)
    results = ctx.children()
    values = [
        ctx.result_summary(c["result_id"])["value"] for c in results if c["status"] == "succeeded"
    ]
    return kinds.Succeeded(
        summary={"children": len(results), "succeeded": len(values), "sum": sum(values)}
    )


kinds.register("test.sleep", sleep_job)
kinds.register("test.fanout", fanout_job)
