"""Sweep logic behind the routes: check and store the request, read the table, the Pareto set,
the indices and the plots, cancel and delete. The worker side is ``sweeps.kind``.

A sweep is stored in one transaction with its job (kind ``sweep``), whose payload holds one
spec per distinct design; the API process never runs a solve. Every read is the tenant's own.
"""

from __future__ import annotations

from typing import Any, cast

import sqlalchemy as sa
from sqlalchemy.orm import Session

from .. import idempotency, pages
from ..db import Database, iso_utc, utcnow
from ..engine import queue
from ..problems import Problem
from . import analysis, plots
from . import table as table_mod
from .build import Built, build
from .kind import KIND
from .models import Sweep
from .schemas import SweepIn, SweepOut, SweepSummary

SWEEPS = cast(sa.Table, Sweep.__table__)
SCOPE = "/v1/sweeps"
MAX_SCATTER_OUTPUTS = 6


def submit(
    db: Database, *, tenant_id: int, body: SweepIn, idem: idempotency.Claim | None = None
) -> SweepOut:
    """Check every design, then store the sweep and queue its job; with an Idempotency-Key
    already used, the first sweep."""
    done = idempotency.replay(db, idem)
    if done is not None:
        with db.session() as session:
            return describe(session, tenant_id=tenant_id, sweep_id=done)
    built = build(body)
    sweep_id = queue.new_job_id()
    try:
        _insert(db, tenant_id, body, built, sweep_id, idem)
    except sa.exc.IntegrityError:  # the same key at the same time: answer as its replay
        done = idempotency.replay(db, idem)
        if done is None:
            raise
        sweep_id = done
    with db.session() as session:
        return describe(session, tenant_id=tenant_id, sweep_id=sweep_id)


def _insert(
    db: Database,
    tenant_id: int,
    body: SweepIn,
    built: Built,
    sweep_id: str,
    idem: idempotency.Claim | None,
) -> None:
    payload = {
        "sweep_id": sweep_id,
        "outputs": built.outputs,
        "solves": [{"spec": s["spec"], "spec_sha256": s["spec_sha256"]} for s in built.solves],
    }
    with db.write() as conn:
        job_id = queue.insert_job(conn, tenant_id=tenant_id, kind=KIND, payload=payload)
        conn.execute(
            SWEEPS.insert().values(
                id=sweep_id,
                tenant_id=tenant_id,
                job_id=job_id,
                name=body.name,
                spec=built.base,
                axes=built.axes,
                design=built.design,
                effects=built.effects,
                outputs=built.outputs,
                designs=built.designs,
                solves=[
                    {"spec_sha256": s["spec_sha256"], "derived": s["derived"]} for s in built.solves
                ],  # fmt: skip
                n_designs=len(built.designs),
                created_at=utcnow(),
            )
        )
        idempotency.record(conn, idem, sweep_id)


def get_sweep(session: Session, *, tenant_id: int, sweep_id: str) -> Sweep:
    sweep = session.scalar(
        sa.select(Sweep).where(Sweep.id == sweep_id, Sweep.tenant_id == tenant_id)
    )
    if sweep is None:
        raise Problem(404, f"no sweep {sweep_id}", slug="not-found")
    return sweep


def _summary(sweep: Sweep, st: table_mod.State) -> dict[str, Any]:
    done, failed = table_mod.counts(sweep, st)
    total = sweep.n_designs
    return {
        "id": sweep.id,
        "name": sweep.name,
        "status": table_mod.shown_status(st.job.status),
        "progress": done / total if total else 1.0,
        "designs_total": total,
        "designs_done": done,
        "designs_failed": failed,
        "solves": len(sweep.solves),
        "job_id": sweep.job_id,
        "created_at": iso_utc(sweep.created_at),
        "finished_at": iso_utc(st.job.finished_at),
        "error": st.job.error,
        "spec": sweep.spec,
        "axes": sweep.axes,
        "design": sweep.design,
        "effects": sweep.effects,
        "outputs": sweep.outputs,
    }


def table(session: Session, *, tenant_id: int, sweep_id: str) -> tuple[Sweep, list[dict[str, Any]]]:
    sweep = get_sweep(session, tenant_id=tenant_id, sweep_id=sweep_id)
    st = table_mod.state(session, sweep)
    return sweep, table_mod.rows(session, sweep, st)


def describe(session: Session, *, tenant_id: int, sweep_id: str) -> SweepOut:
    sweep = get_sweep(session, tenant_id=tenant_id, sweep_id=sweep_id)
    st = table_mod.state(session, sweep)
    return SweepOut(
        **_summary(sweep, st),
        columns=table_mod.columns(sweep),
        rows=table_mod.rows(session, sweep, st),  # type: ignore[arg-type]
    )


def csv_table(session: Session, *, tenant_id: int, sweep_id: str) -> str:
    sweep, rows = table(session, tenant_id=tenant_id, sweep_id=sweep_id)
    return table_mod.to_csv(sweep, rows)


def pareto(session: Session, *, tenant_id: int, sweep_id: str, objectives: str | None) -> dict:
    sweep, rows = table(session, tenant_id=tenant_id, sweep_id=sweep_id)
    chosen = analysis.parse_objectives(sweep, objectives)
    considered, front = analysis.front(sweep, rows, chosen)
    return {
        "objectives": [{"pointer": n, "sense": s} for n, s in chosen],
        "designs_considered": len(considered),
        "front": front,
    }


def sensitivity(session: Session, *, tenant_id: int, sweep_id: str, output: str | None) -> dict:
    sweep, rows = table(session, tenant_id=tenant_id, sweep_id=sweep_id)
    return analysis.sensitivity(sweep, rows, output)


def scatter_png(session: Session, *, tenant_id: int, sweep_id: str, outputs: str | None) -> bytes:
    from ..fields import field_problem

    sweep, rows = table(session, tenant_id=tenant_id, sweep_id=sweep_id)
    numeric = [p for p in sweep.outputs
               if any(table_mod.is_number(r["outputs"].get(p)) for r in rows)]  # fmt: skip
    if outputs:
        chosen = [p.strip() for p in outputs.split(",") if p.strip()]
        for p in chosen:
            if p not in sweep.outputs:
                raise field_problem(
                    "outputs", f"'{p}' is not an output of the sweep ({', '.join(sweep.outputs)})"
                )
        if len(chosen) > MAX_SCATTER_OUTPUTS:
            raise field_problem("outputs", f"at most {MAX_SCATTER_OUTPUTS} outputs in one plot")
    else:
        chosen = numeric[:MAX_SCATTER_OUTPUTS]
    analysis.require_success(sweep, rows)
    inputs = analysis.numeric_axes(sweep)
    title = f"{sweep.name or 'sweep ' + sweep.id[:8]}: {len(rows)} designs"
    return plots.scatter_matrix(inputs, chosen, rows, title)


def pareto_png(session: Session, *, tenant_id: int, sweep_id: str, objectives: str | None) -> bytes:
    from ..fields import field_problem

    sweep, rows = table(session, tenant_id=tenant_id, sweep_id=sweep_id)
    chosen = analysis.parse_objectives(sweep, objectives)
    if len(chosen) < 2:
        raise field_problem("objectives", "the plot needs two objectives (x and y)")
    considered, front = analysis.front(sweep, rows, chosen)
    (x, x_sense), (y, y_sense) = chosen[0], chosen[1]

    def xy(r: dict[str, Any]) -> tuple[float, float]:
        return float(analysis.objective_value(r, x)), float(analysis.objective_value(r, y))

    title = (
        f"{sweep.name or 'sweep ' + sweep.id[:8]}: {len(front)} of {len(considered)} designs "
        f"non-dominated on {len(chosen)} objectives"
    )
    return plots.pareto_front(
        f"{plots.label(x)}, {x_sense}imised",
        f"{plots.label(y)}, {y_sense}imised",
        [xy(r) for r in considered],
        [xy(r) for r in front],
        title,
    )


def cancel(db: Database, *, tenant_id: int, sweep_id: str) -> SweepOut:
    """Cancel the sweep's job and its children still queued or running; an ended sweep stays."""
    with db.write() as conn:
        job_id = conn.execute(
            sa.select(SWEEPS.c.job_id)
            .where(SWEEPS.c.id == sweep_id, SWEEPS.c.tenant_id == tenant_id)
            .with_for_update()
        ).scalar()
        if job_id is None:
            raise Problem(404, f"no sweep {sweep_id}", slug="not-found")
        queue.cancel(conn, job_id)
    with db.session() as session:
        return describe(session, tenant_id=tenant_id, sweep_id=sweep_id)


def list_sweeps(
    session: Session, *, tenant_id: int, limit: int, cursor: str | None
) -> tuple[list[SweepSummary], str | None]:
    """The tenant's sweeps, newest first, without their tables; a page at a time."""
    query = sa.select(Sweep).where(Sweep.tenant_id == tenant_id)
    found, next_cursor = pages.page(session, query, Sweep.id, limit=limit, cursor=cursor)
    found_states = table_mod.states(session, found)
    items = [SweepSummary(**_summary(s, found_states[s.id])) for s in found]
    return items, next_cursor


def delete(db: Database, *, tenant_id: int, sweep_id: str) -> None:
    """Delete the sweep (its job and children cancelled first when active; the jobs and their
    results stay); 404 when the tenant has none of that id."""
    with db.write() as conn:
        job_id = conn.execute(
            sa.select(SWEEPS.c.job_id)
            .where(SWEEPS.c.id == sweep_id, SWEEPS.c.tenant_id == tenant_id)
            .with_for_update()
        ).scalar()
        if job_id is None:
            raise Problem(404, f"no sweep {sweep_id}", slug="not-found")
        queue.cancel(conn, job_id)
        conn.execute(SWEEPS.delete().where(SWEEPS.c.id == sweep_id))
        keys = idempotency.KEYS
        conn.execute(
            keys.delete().where(
                keys.c.tenant_id == tenant_id,
                keys.c.scope == SCOPE,
                keys.c.resource_id == sweep_id,
            )
        )
