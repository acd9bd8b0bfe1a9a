"""/ui/sweeps: the tenant's sweeps and one sweep's page (its table, the Pareto front on two
objectives and, for a Sobol' design, the sensitivity bars). Thin: each calls
``sweeps.service`` with the session's tenant."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, Response

from ..deps import ReadSession
from ..fields import PathId, QueryText
from ..problems import Problem, plain
from ..sweeps import service as sweeps
from ..sweeps.plots import label
from . import sweep_view
from .render import UiRoute, page
from .session import CurrentUser

router = APIRouter(prefix="/ui", route_class=UiRoute, include_in_schema=False)


@router.get("/sweeps", response_class=HTMLResponse)
def sweeps_page(request: Request, user: CurrentUser, session: ReadSession) -> Response:
    items, _ = sweeps.list_sweeps(session, tenant_id=user.tenant.id, limit=100, cursor=None)
    return page(request, "sweeps.html", user=user, sweeps=items)


def _or_reason(fn: Any, **kwargs: Any) -> tuple[Any, str | None]:
    """``fn(**kwargs)``, or None and the reason a 409 or 422 gives (shown on the page)."""
    try:
        return fn(**kwargs), None
    except Problem as exc:
        if exc.status not in (409, 422):
            raise
        return None, plain(exc.detail)


@router.get("/sweeps/{sweep_id}", response_class=HTMLResponse)
def sweep_page(
    request: Request,
    sweep_id: PathId,
    user: CurrentUser,
    session: ReadSession,
    objectives: QueryText = None,
    output: QueryText = None,
) -> Response:
    """The table of designs; the front on ``objectives`` (default the first two outputs);
    the Sobol' indices of ``output`` (default the first output) for a sobol design."""
    sweep = sweeps.describe(session, tenant_id=user.tenant.id, sweep_id=sweep_id)
    front, front_reason = _or_reason(
        sweeps.pareto,
        session=session,
        tenant_id=user.tenant.id,
        sweep_id=sweep.id,
        objectives=objectives,
    )
    chart = None
    if front is not None:
        designs = {int(r["design"]) for r in front["front"]}
        chart = sweep_view.pareto_svg(sweep.rows, front["objectives"], designs)
    sensitivity, sensitivity_reason, bars = None, None, []
    chosen_output = output or (sweep.outputs[0] if sweep.outputs else None)
    if sweep.design.get("kind") == "sobol":
        sensitivity, sensitivity_reason = _or_reason(
            sweeps.sensitivity,
            session=session,
            tenant_id=user.tenant.id,
            sweep_id=sweep.id,
            output=chosen_output,
        )
        if sensitivity is not None:
            bars = sweep_view.sensitivity_bars(sensitivity["indices"])
    return page(
        request,
        "sweep.html",
        user=user,
        sweep=sweep,
        front=front,
        front_reason=front_reason,
        chart=chart,
        sensitivity=sensitivity,
        sensitivity_reason=sensitivity_reason,
        bars=bars,
        chosen_output=chosen_output,
        objectives=objectives or "",
        label=label,
    )
