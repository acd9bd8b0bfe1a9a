"""Input types shared by every route, so that what the database cannot store is a 422 naming
the field: integers within a 32-bit ``INTEGER`` column, text without NUL characters (PostgreSQL
text cannot hold them) and without lone surrogates (``"\ud800"`` in JSON: no UTF-8 encodes
them), resource ids as path parameters, and model channel names."""

from __future__ import annotations

import re
from typing import Annotated

from fastapi import Path, Query
from pydantic import AfterValidator, Field

from solver.channels import CHANNEL_UNITS

from .problems import Problem

INT32_MAX = 2**31 - 1
"""The largest value of an ``INTEGER`` column (PostgreSQL; SQLite's is larger)."""
NUL_MESSAGE = "must not contain NUL characters"
SURROGATE_MESSAGE = "must not contain lone surrogates (\\ud800 to \\udfff): they are not text"
_SURROGATE = re.compile("[\ud800-\udfff]")


def text_error(value: str) -> str | None:
    """Why the database cannot store ``value`` as text (None when it can)."""
    if "\x00" in value:
        return NUL_MESSAGE
    if _SURROGATE.search(value):
        return SURROGATE_MESSAGE
    return None


def no_nul(value: str) -> str:
    """``value``, or a ValueError when the database cannot store it (``text_error``)."""
    error = text_error(value)
    if error is not None:
        raise ValueError(error)
    return value


Text = Annotated[str, AfterValidator(no_nul)]
"""Free text and names: a string the database can store."""
Count = Annotated[int, Field(ge=0, le=INT32_MAX)]
"""A non-negative integer that fits an ``INTEGER`` column."""
PathId = Annotated[str, Path(max_length=64), AfterValidator(no_nul)]
"""A resource id in the path; one that cannot exist is a 404 or a 422, never a 500."""
PathCount = Annotated[int, Path(ge=0, le=INT32_MAX)]
QueryText = Annotated[str | None, Query(max_length=200), AfterValidator(no_nul)]


def field_problem(field: str, message: str) -> Problem:
    """A 422 naming one field."""
    return Problem(
        422,
        f"{field}: {message}",
        slug="validation-error",
        errors=[{"field": field, "message": message}],
    )


def check_text(field: str, value: str | None) -> str | None:
    """``value`` unchanged, or a 422 naming ``field`` when the database cannot store it."""
    error = None if value is None else text_error(value)
    if error is not None:
        raise field_problem(field, error)
    return value


MODEL_CHANNELS = frozenset(CHANNEL_UNITS) | {"sternum.velocity", "filling.surface.disp"}
"""Every history channel a model can have (RESULT.md "Channels")."""


def channel_error(name: str) -> str | None:
    """Why a measurement cannot name a channel ``name`` (None when it can): a model channel,
    or ``shot<k>.<channel>`` of a shot sequence."""
    bare = name
    head, _, rest = name.partition(".")
    if head.startswith("shot") and head[4:].isdigit() and int(head[4:]) >= 1 and rest:
        bare = rest
    if bare in MODEL_CHANNELS:
        return None
    shown = name.replace("\x00", "\\0")
    return (
        f"'{shown}' is not a channel of the model (RESULT.md \"Channels\", or shot<k>.<channel> "
        "for a shot sequence); a mapping names which of the file's channels is which"
    )
