"""A sweep's table: per design its inputs, its solve's status and the chosen outputs.

Once the sweep's job has succeeded, the outputs come from its result (``sweeps.kind`` kept
them); before, from each succeeded child's summary. An output computed from the spec alone
(``/armor``, ``/envelope``) that the stored result lacks is taken from the sweep's solves.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from typing import Any

import sqlalchemy as sa
from sqlalchemy.orm import Session

from ..engine.models import CANCELLED, FAILED, SUCCEEDED, TERMINAL, WAITING, Job, Result
from .models import Sweep
from .paths import read_pointer

_CHUNK = 200


def shown_status(status: str) -> str:
    return "running" if status == WAITING else status


@dataclass
class Child:
    id: str
    status: str
    result_id: int | None
    error: dict[str, Any] | None


@dataclass
class State:
    """The sweep's job and its children (solve k is ``children[k]``; none before spawning)."""

    job: Job
    children: list[Child]

    def solve_status(self, k: int) -> tuple[str, str | None, dict[str, Any] | None]:
        """(status, job id, error) of solve k."""
        if len(self.children) > k:
            c = self.children[k]
            return shown_status(c.status), c.id, c.error
        if self.job.status in (FAILED, CANCELLED):  # ended before its children were queued
            return self.job.status, None, None
        return "queued", None, None


def state(session: Session, sweep: Sweep) -> State:
    job = session.get_one(Job, sweep.job_id)
    rows = session.execute(
        sa.select(Job.id, Job.status, Job.result_id, Job.error)
        .where(Job.parent_id == job.id)
        .order_by(Job.id)
    ).all()
    return State(job, [Child(r.id, r.status, r.result_id, r.error) for r in rows])


def states(session: Session, sweeps: list[Sweep]) -> dict[str, State]:
    """``state`` of each sweep, in two queries (for a page of the list)."""
    if not sweeps:
        return {}
    jobs = {
        j.id: j
        for j in session.scalars(sa.select(Job).where(Job.id.in_([s.job_id for s in sweeps])))
    }
    children: dict[str, list[Child]] = {j: [] for j in jobs}
    rows = session.execute(
        sa.select(Job.parent_id, Job.id, Job.status, Job.result_id, Job.error)
        .where(Job.parent_id.in_(list(jobs)))
        .order_by(Job.id)
    ).all()
    for r in rows:
        children[r.parent_id].append(Child(r.id, r.status, r.result_id, r.error))
    return {s.id: State(jobs[s.job_id], children[s.job_id]) for s in sweeps}


def counts(sweep: Sweep, st: State) -> tuple[int, int]:
    """(designs done, designs failed): a design is done when its solve has ended."""
    ended = [st.solve_status(k)[0] for k in range(len(sweep.solves))]
    done = failed = 0
    for row in sweep.designs:
        status = ended[row["solve"]]
        done += status in TERMINAL
        failed += status == FAILED
    return done, failed


def solve_values(session: Session, sweep: Sweep, st: State) -> list[list[Any] | None]:
    """Per solve the values of the sweep's outputs (None while it has not succeeded)."""
    outputs = list(sweep.outputs)
    values: list[list[Any] | None] = [None] * len(sweep.solves)
    if st.job.status == SUCCEEDED and st.job.result_id is not None:
        stored = session.get_one(Result, st.job.result_id).summary
        values = list(stored.get("values") or values)
    else:
        done = {c.result_id: k for k, c in enumerate(st.children)
                if c.status == SUCCEEDED and c.result_id is not None}  # fmt: skip
        ids = list(done)
        for start in range(0, len(ids), _CHUNK):
            chunk = ids[start : start + _CHUNK]
            for rid, summary in session.execute(
                sa.select(Result.id, Result.summary).where(Result.id.in_(chunk))
            ).all():
                values[done[rid]] = [read_pointer(summary, p) for p in outputs]
    for k, solve in enumerate(sweep.solves):
        row = values[k]
        if row is None:
            continue
        derived = solve.get("derived") or {}
        values[k] = [derived.get(p) if v is None and p in derived else v
                     for p, v in zip(outputs, row, strict=True)]  # fmt: skip
    return values


def rows(session: Session, sweep: Sweep, st: State) -> list[dict[str, Any]]:
    """One row per design: ``{"design", "inputs", "outputs", "status", "job_id", "error"}``."""
    values = solve_values(session, sweep, st)
    out = []
    for d, design in enumerate(sweep.designs):
        k = design["solve"]
        status, job_id, error = st.solve_status(k)
        row_values = values[k]
        outputs = {p: (None if row_values is None else row_values[j])
                   for j, p in enumerate(sweep.outputs)}  # fmt: skip
        out.append(
            {
                "design": d,
                "inputs": design["inputs"],
                "outputs": outputs,
                "status": status,
                "job_id": job_id,
                "error": error,
            }
        )
    return out


def columns(sweep: Sweep) -> list[str]:
    return ["design", *(a["path"] for a in sweep.axes), *sweep.outputs]


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return value
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int):
        return str(value)
    return json.dumps(value)


def to_csv(sweep: Sweep, table: list[dict[str, Any]]) -> str:
    """FORMATS.md "Sweep table CSV": design, the axes, the outputs, the design's status."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow([*columns(sweep), "status"])
    for row in table:
        writer.writerow(
            [
                row["design"],
                *(_cell(row["inputs"].get(a["path"])) for a in sweep.axes),
                *(_cell(row["outputs"].get(p)) for p in sweep.outputs),
                row["status"],
            ]
        )
    return out.getvalue()


def is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)
