"""The ``sweep`` job kind: one child ``simulation`` per distinct design, then the table.

Step 0 returns ``Spawn`` with the payload's solves as children, in order (the k-th child
answers solve k; the simulation kind reuses a stored result of the tenant with the same spec
hash). Step 1, queued when the last child has ended, reads each succeeded child's summary and
keeps only the sweep's outputs, so the sweep's table is read from one small result. A child
that failed or was cancelled leaves its row's outputs null; the sweep still succeeds.
"""

from __future__ import annotations

from typing import Any

from ..engine import kinds
from .paths import read_pointer

KIND = "sweep"


def run(ctx: kinds.JobContext) -> kinds.Outcome:
    p = ctx.payload
    solves: list[dict[str, Any]] = p["solves"]
    if ctx.step == 0:
        children = [
            kinds.ChildJob("simulation", {"spec": s["spec"]}, spec_sha256=s["spec_sha256"])
            for s in solves
        ]
        return kinds.Spawn(children, next_step=1, stage=f"solving {len(children)} designs")
    ended = ctx.children()
    if len(ended) != len(solves):
        raise kinds.PermanentFailure(
            "sweep_children", f"{len(ended)} child jobs for {len(solves)} solves"
        )
    outputs: list[str] = p["outputs"]
    values: list[list[Any] | None] = []
    for k, child in enumerate(ended):
        if child["status"] != "succeeded" or child["result_id"] is None:
            values.append(None)
            continue
        summary = ctx.result_summary(int(child["result_id"]))
        values.append([read_pointer(summary, ptr) for ptr in outputs])
        ctx.progress((k + 1) / len(ended), "reading the designs' results")
    succeeded = sum(v is not None for v in values)
    return kinds.Succeeded(
        summary={
            "sweep_id": p.get("sweep_id"),
            "outputs": outputs,
            "values": values,
            "solves": len(solves),
            "solves_succeeded": succeeded,
        }
    )


kinds.register(KIND, run)
