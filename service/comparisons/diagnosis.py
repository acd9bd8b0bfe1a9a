"""Diagnosis as part of a comparison job: the solver's planned rounds fanned out as child jobs.

``solver.validation.diagnosis.diagnose`` plans its solves in rounds (``plan_diagnosis``,
``advance_diagnosis``, ``finish_diagnosis``). Each round's solves become child ``simulation``
jobs (payload ``diagnosis_round`` and ``diagnosis_key``) and the comparison job continues when
the last of them has ended; no worker waits. Between steps nothing is kept but the children:
the continuation replays the plan from the spec and the stored histories of the rounds already
solved (the solver is deterministic, so the replay takes the same path), then either spawns the
next round or finishes the report. The baseline solve is the compared model run itself.

When the solver module is not importable, ``diagnose: true`` is refused with a clear 422
rather than accepted and silently ignored.
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any

import sqlalchemy as sa

from ..engine import kinds
from ..problems import Problem

ROUND = "diagnosis_round"
KEY = "diagnosis_key"
_NEEDED = ("plan_diagnosis", "advance_diagnosis", "finish_diagnosis")


def module() -> ModuleType | None:
    """The solver's diagnosis module when it offers the plan/advance/finish split, else None."""
    try:
        mod = importlib.import_module("solver.validation.diagnosis.diagnose")
    except ImportError:
        return None
    if not all(callable(getattr(mod, name, None)) for name in _NEEDED):
        return None
    return mod


def check_request(candidates: list[str] | None) -> None:
    """A 422 when diagnosis is unavailable or a candidate is not in the effect catalog."""
    if module() is None:
        raise Problem(
            422,
            "diagnose: diagnosis is not available in this build",
            slug="diagnosis-unavailable",
            errors=[{"field": "diagnose", "message": "diagnosis is not available in this build"}],
        )
    if candidates:
        from solver.effects import catalog

        known = catalog()
        for i, name in enumerate(candidates):
            if name not in known:
                message = f"unknown effect '{name}'; known: {', '.join(sorted(known)) or 'none'}"
                raise Problem(
                    422,
                    f"candidates[{i}]: {message}",
                    slug="validation-error",
                    errors=[{"field": f"candidates[{i}]", "message": message}],
                )


def sequence_shots(spec: dict[str, Any], names: list[str]) -> int:
    """The number of shots when ``spec`` is a sequence and the measurement names its channels
    ``shot<k>.<channel>`` (the solver's sequence naming), else 0."""
    from solver.validation import ComparisonError
    from solver.validation.diagnosis.sequence import is_sequence, n_shots, split_shot_channel

    if not (is_sequence(spec) and names):
        return 0
    try:
        for name in names:
            split_shot_channel(name)
    except ComparisonError:
        return 0
    return n_shots(spec)


def shot_histories(session: Any, tenant_id: int, job_id: str, shots: int) -> Any:
    """Every shot's histories of a stored run, merged under ``shot<k>.<channel>`` names."""
    from solver.validation.diagnosis.sequence import merge_histories

    from ..jobs import service as jobs_service

    return merge_histories(
        [
            jobs_service.get_histories(
                session, tenant_id=tenant_id, job_id=job_id, shot=k, channels=None
            )
            for k in range(1, shots + 1)
        ]
    )


def _solved(ctx: kinds.JobContext) -> dict[int, dict[str, dict[str, Any]]]:
    """The diagnosis children by round and key: ``{"id", "status", "error"}``."""
    from ..engine.models import Job

    out: dict[int, dict[str, dict[str, Any]]] = {}
    with ctx.db.session() as session:
        rows = session.execute(
            sa.select(Job.id, Job.payload, Job.status, Job.error)
            .where(Job.parent_id == ctx.job_id)
            .order_by(Job.id)
        ).all()
    for row in rows:
        if ROUND in (row.payload or {}):
            child = {"id": row.id, "status": row.status, "error": row.error}
            out.setdefault(int(row.payload[ROUND]), {})[str(row.payload[KEY])] = child
    return out


def failed_answer(mod: Any, child: dict[str, Any]) -> Any | None:
    """A child whose model blew up (a ``SolverError``: deterministic) answers its request as
    ``SolveFailed``, a bad point the diagnosis goes on without; any other end (cancelled, a
    failure after its retries) is None: the diagnosis cannot go on."""
    error = child.get("error") or {}
    if child["status"] != "failed" or error.get("type") != "solver_error":
        return None
    solve_failed = getattr(mod, "SolveFailed", None)
    if solve_failed is None:
        return None
    return solve_failed(str(error.get("message") or error.get("reason") or "solver error"))


def step(
    ctx: kinds.JobContext,
    *,
    spec: dict[str, Any],
    measurement: Any,
    model: Any,
    channels: list[str] | None,
    candidates: list[str] | None,
    shots: int = 0,
) -> kinds.Spawn | tuple[dict[str, Any] | None, str | None]:
    """Replay the rounds solved so far; ``Spawn`` the next round, or return the finished
    report (``(diagnosis, None)``), or ``(None, why)`` when a diagnosis solve failed.
    ``shots``: a sequence measured as a whole (``sequence_shots``), else 0."""
    from solver.spec import parse_spec, spec_sha256
    from solver.validation import ComparisonError

    from ..jobs import service as jobs_service

    mod = module()
    if mod is None:
        raise kinds.PermanentFailure("diagnosis_unavailable", "diagnosis is not available")
    baseline = getattr(mod, "BASELINE", "baseline")
    try:
        state = mod.plan_diagnosis(
            parse_spec(spec), measurement, channels=channels, candidates=candidates
        )
    except ComparisonError as exc:
        return None, str(exc)
    solved = _solved(ctx)
    n = 0
    while not state.done:
        children = solved.get(n, {})
        results: dict[str, Any] = {}
        pending = []
        for req in state.requests:
            if req.key == baseline:
                results[req.key] = model
            elif req.key in children:
                child = children[req.key]
                if child["status"] != "succeeded":
                    failed = failed_answer(mod, child)
                    if failed is None:
                        why = (child.get("error") or {}).get("message") or child["status"]
                        return None, f"the diagnosis solve {req.key} did not succeed: {why}"
                    results[req.key] = failed
                    continue
                with ctx.db.session() as session:
                    results[req.key] = (
                        shot_histories(session, ctx.tenant_id, child["id"], shots)
                        if shots
                        else jobs_service.get_histories(
                            session,
                            tenant_id=ctx.tenant_id,
                            job_id=child["id"],
                            shot=1,
                            channels=None,
                        )
                    )
            else:
                pending.append(req)
        if pending:
            spawn = [
                kinds.ChildJob(
                    "simulation",
                    {
                        "spec": req.spec.model_dump(mode="json", exclude_none=True),
                        ROUND: n,
                        KEY: req.key,
                    },
                    spec_sha256=spec_sha256(req.spec),
                )
                for req in pending
            ]
            return kinds.Spawn(spawn, next_step=ctx.step + 1, stage=f"diagnosis round {n + 1}")
        try:
            mod.advance_diagnosis(state, results, measurement)
        except ComparisonError as exc:
            return None, str(exc)
        n += 1
    return mod.finish_diagnosis(state), None
