"""The posted form of a page, read once its CSRF token has been checked against the session's."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request
from starlette.datastructures import FormData

from . import session as ui_session

MAX_FIELDS = 400
"""Enough for the Run form's effect parameters (14 effects, up to 3 parameters each)."""


async def checked_form(request: Request) -> FormData:
    """The request's form; ``CsrfRefused`` unless it carries the session's CSRF token."""
    form = await request.form(max_files=1, max_fields=MAX_FIELDS)
    ui_session.check_csrf(request, form.get(ui_session.CSRF_FIELD))
    return form


PostedForm = Annotated[FormData, Depends(checked_form)]
