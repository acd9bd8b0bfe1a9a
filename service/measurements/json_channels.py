"""JSON channel uploads (``{"name", "channels": [...]}``) into a ``ChannelSet``.

The same rules as the measurement CSV (FORMATS.md): channel names of letters, digits, ``_`` and
``.``; units converted to SI and checked against the channel's dimension; time increasing;
at most ``MAX_CHANNELS`` channels. Every error names its field, e.g. ``channels[1].time_s[7]``
or ``scalars[0].pointer``.
"""

from __future__ import annotations

import numpy as np

from solver.validation import MeasurementError
from solver.validation.channelset import MAX_CHANNELS, ChannelSet, make_channel
from solver.validation.io.inputs import check_channel_name, expected_unit
from solver.validation.io.units import dimension_matches, to_si
from solver.validation.scalars import parse_scalars_json

from ..problems import Problem
from .schemas import MeasurementJsonIn


def _bad(field: str, message: str) -> Problem:
    return Problem(
        422,
        f"{field}: {message}",
        slug="validation-error",
        errors=[{"field": field, "message": message}],
    )


def channel_set(body: MeasurementJsonIn) -> ChannelSet:
    """The ChannelSet of a JSON upload (SI units) with its scalars; a broken channel or scalar
    raises a 422 Problem naming its field."""
    if body.channels is None and body.scalars is None:
        raise _bad("channels", "give channels, scalars, or both")
    channels = body.channels or []
    if len(channels) > MAX_CHANNELS:
        n = len(channels)
        raise _bad("channels", f"{n} channels; the limit is {MAX_CHANNELS} per measurement")
    out = ChannelSet(source=body.name or "<json>", format="json")
    if body.scalars is not None:
        try:
            out.scalars = parse_scalars_json(body.scalars, file="scalars")
        except MeasurementError as exc:
            raise _bad(exc.field or "scalars", exc.message) from None
    for k, ch in enumerate(channels):
        where = f"channels[{k}]"
        try:
            check_channel_name(ch.name)
        except ValueError as exc:
            raise _bad(f"{where}.name", str(exc)) from None
        if ch.name in out:
            raise _bad(f"{where}.name", f"channel '{ch.name}' appears twice")
        try:
            si_unit, factor = to_si(ch.unit)
        except KeyError:
            raise _bad(f"{where}.unit", f"unknown unit '{ch.unit}'") from None
        expected = expected_unit(ch.name)
        if not dimension_matches(si_unit, expected):
            raise _bad(f"{where}.unit", f"'{ch.unit}' is not a unit of {ch.name} ({expected})")
        if len(ch.values) != len(ch.time_s):
            raise _bad(f"{where}.values", f"{len(ch.values)} values for {len(ch.time_s)} times")
        time_s = np.asarray(ch.time_s, dtype=float)
        steps = np.diff(time_s)
        if np.any(steps <= 0):
            i = int(np.argmax(steps <= 0)) + 1
            raise _bad(f"{where}.time_s[{i}]", "time does not increase")
        values = np.array([np.nan if v is None else v for v in ch.values], dtype=float) * factor
        if not np.any(np.isfinite(values)):
            raise _bad(f"{where}.values", "the channel has no samples")
        out.channels[ch.name] = make_channel(
            ch.name,
            si_unit,
            time_s,
            [values],
            cfc=ch.cfc,
            sigma=None if ch.sigma is None else ch.sigma * factor,
            source=out.source,
        )
    return out
