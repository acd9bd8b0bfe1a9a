"""A measurement's scalar results as rows of ``measurement_scalars`` and back.

``parse_upload`` reads the scalars of an upload (the ``scalars`` part of a multipart upload in
the JSON or CSV form of FORMATS.md, or the ``scalars`` list of a JSON upload) with the solver's
parser, ``solver.validation.scalars``: an unknown pointer, statistic or set-up is a 422 naming
the scalar and its field. ``encode`` gives one row per scalar, ``decode`` the ``Scalar``
objects the comparison reads (value and sigma in the unit given, as uploaded; a band is stored
as the sigma it gives).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from solver.validation import MeasurementError
from solver.validation.scalars import Event, Scalar, parse_scalars_json, parse_scalars_text, unit_si

from .models import MeasurementScalar

MAX_SCALAR_BYTES = 1 << 20


def parse_upload_text(text: str, *, filename: str) -> list[Scalar]:
    """The scalars of an uploaded scalars file (JSON or CSV); raises MeasurementError."""
    return parse_scalars_text(text, file=filename)


def parse_upload_json(data: Any) -> list[Scalar]:
    """The ``scalars`` list of a JSON upload; raises MeasurementError naming the field."""
    return parse_scalars_json(data, file="scalars")


def encode(measurement_id: str, scalars: list[Scalar]) -> list[dict[str, Any]]:
    """Rows of ``measurement_scalars`` for every scalar, in upload order."""
    return [
        {
            "measurement_id": measurement_id,
            "position": position,
            "name": s.name,
            "kind": s.kind,
            "setup": s.setup,
            "pointer": s.pointer,
            "channel": s.channel,
            "statistic": s.statistic,
            "value": s.value,
            "unit": s.unit,
            "sigma": s.sigma,
            "events": [e.to_json() for e in s.events] if s.kind == "order" else None,
            "source": s.source[:255],
        }
        for position, s in enumerate(scalars)
    ]


def decode(rows: Iterable[MeasurementScalar]) -> list[Scalar]:
    """The stored scalars (as they were validated at upload; not validated again)."""
    out = []
    for r in rows:
        try:
            factor = unit_si(r.unit)[1]
        except KeyError:
            raise MeasurementError(f"stored scalar '{r.name}' has an unknown unit") from None
        out.append(
            Scalar(
                name=r.name,
                kind=r.kind,
                setup=r.setup,
                unit=r.unit,
                sigma=float(r.sigma),
                value=None if r.value is None else float(r.value),
                pointer=r.pointer,
                channel=r.channel,
                statistic=r.statistic,
                events=[Event(**e) for e in (r.events or [])],
                source=r.source,
                factor=factor,
            )
        )
    return out
