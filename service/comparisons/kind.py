"""The ``comparison`` job kind: a model run against a stored measurement.

Step 0 with a spec returns ``Spawn`` with the model run as a child ``simulation`` job; step 1
(the continuation, queued when that child has ended) reads its histories. With ``model_job_id``
the job compares that succeeded run at once. With ``diagnose`` the later steps fan the
diagnosis's solves out as further children (``comparisons.diagnosis``). The report is
``solver.validation.compare``'s (API.md), plus which model run was compared; it becomes the
job's result. A comparison that cannot be made (a channel the model lacks, no common time
window) is a deterministic failure.
"""

from __future__ import annotations

from typing import Any

from ..engine import kinds
from ..problems import Problem
from . import diagnosis

KIND = "comparison"


def _model_run(ctx: kinds.JobContext) -> str:
    """The id of the succeeded simulation to compare (the child, or the one named)."""
    p = ctx.payload
    if p.get("spec") is None:
        return str(p["model_job_id"])
    runs = [c for c in ctx.children() if c["kind"] == "simulation"]
    if not runs:
        raise kinds.PermanentFailure("model_run_missing", "the model run was not queued")
    run = runs[0]  # the model run is the first child; diagnosis solves come later
    if run["status"] != "succeeded":
        why = (run.get("error") or {}).get("message") or run["status"]
        raise kinds.PermanentFailure(
            "model_run_failed", f"the model run {run['id']} did not succeed: {why}"
        )
    return str(run["id"])


def run(ctx: kinds.JobContext) -> kinds.Outcome:
    from solver.validation import ComparisonError, compare

    from ..jobs import service as jobs_service
    from ..measurements import service as measurements

    p = ctx.payload
    if ctx.step == 0 and p.get("spec") is not None:
        child = kinds.ChildJob("simulation", {"spec": p["spec"]}, spec_sha256=p.get("spec_sha256"))
        return kinds.Spawn([child], next_step=1, stage="solving the model")
    model_job_id = _model_run(ctx)
    ctx.progress(0.5, "comparing")
    shot = int(p.get("shot") or 1)
    spec = p["spec"] if p.get("spec") is not None else _model_spec(ctx, model_job_id)
    with ctx.db.session() as session:
        try:
            m = measurements.get_measurement(
                session, tenant_id=ctx.tenant_id, measurement_id=p["measurement_id"]
            )
            channels = measurements.load_channels(session, m)
            # a measurement of a whole sequence names its channels shot<k>.<channel>: it is
            # compared with every shot's histories under those names (diagnosis.shot_histories)
            shots = diagnosis.sequence_shots(spec, channels.names)
            model = diagnosis.shot_histories(
                session, ctx.tenant_id, model_job_id, shots
            ) if shots else jobs_service.get_histories(
                session, tenant_id=ctx.tenant_id, job_id=model_job_id, shot=shot, channels=None
            )  # fmt: skip
        except Problem as exc:
            raise kinds.PermanentFailure("comparison_input", exc.detail) from None
    try:
        report: dict[str, Any] = compare(
            model, channels, channels=p.get("channels"), windows_us=p.get("windows")
        )
    except ComparisonError as exc:
        raise kinds.PermanentFailure("comparison_error", str(exc)) from None
    summary: dict[str, Any] = {
        "comparison_id": p.get("comparison_id"),
        "measurement_id": p["measurement_id"],
        "model_job_id": model_job_id,
        "shot": shot,
        **({"shots": shots} if shots else {}),
        **report,
        "diagnosis": None,
    }
    if p.get("diagnose"):
        ctx.progress(0.6, "diagnosing")
        outcome = diagnosis.step(
            ctx,
            spec=spec,
            measurement=channels,
            model=model,
            channels=p.get("channels"),
            candidates=p.get("candidates"),
            shots=shots,
        )
        if isinstance(outcome, kinds.Spawn):
            return outcome
        summary["diagnosis"], why = outcome
        if why is not None:
            summary["diagnosis_error"] = why
    return kinds.Succeeded(summary=summary)


def _model_spec(ctx: kinds.JobContext, job_id: str) -> dict[str, Any]:
    from ..engine.models import Job

    with ctx.db.session() as session:
        return dict(session.get_one(Job, job_id).payload["spec"])


kinds.register(KIND, run)
