"""/ui/signin and /ui/signout: an API key into a session (``session``), and out again."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from starlette.datastructures import FormData

from ..auth import key_holder
from ..deps import ReadSession
from ..problems import Problem
from ..tenants.service import hash_key
from . import session as ui_session
from .forms import checked_form
from .render import UiRoute, page

router = APIRouter(prefix="/ui", route_class=UiRoute, include_in_schema=False)


def _safe_next(target: str | None) -> str:
    """Only a path of these pages (never another site) is followed after signing in."""
    if target and target.startswith("/ui/") and not target.startswith("//"):
        return target
    return "/ui/jobs"


@router.get("", response_class=HTMLResponse)
def home(request: Request) -> Response:
    return RedirectResponse("/ui/jobs", status_code=303)


@router.get("/signin", response_class=HTMLResponse)
def signin_form(request: Request, next: str | None = None, why: str | None = None) -> Response:
    return page(
        request,
        "signin.html",
        csrf=ui_session.csrf_token(request),
        next=_safe_next(next),
        message=why,
        error=None,
    )


@router.post("/signin", response_class=HTMLResponse)
def signin(
    request: Request, session: ReadSession, form: Annotated[FormData, Depends(checked_form)]
) -> Response:
    """Check the key as the API does; a good one starts a session holding its id."""
    key = str(form.get("api_key") or "").strip()
    target = _safe_next(str(form.get("next") or ""))
    try:
        key_holder(session, authorization=f"Bearer {key}")
        key_id = ui_session.key_id_for(session, hash_key(key))
    except Problem:
        key_id = None
    if key_id is None:
        return page(
            request,
            "signin.html",
            401,
            csrf=ui_session.csrf_token(request),
            next=target,
            message=None,
            error="That API key is unknown or revoked.",
        )
    ui_session.start(request, key_id)
    return RedirectResponse(target, status_code=303)


@router.post("/signout", response_class=HTMLResponse)
def signout(request: Request, form: Annotated[FormData, Depends(checked_form)]) -> Response:
    request.session.clear()
    return RedirectResponse("/ui/signin?why=Signed+out.", status_code=303)
