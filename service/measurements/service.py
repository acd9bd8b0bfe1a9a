"""Measurement logic: read an upload (any format of ``solver.validation``), store it, read it.

A measurement holds channels, scalar results (``scalar_rows``), or both.

Nothing half-imported is stored: the whole file is parsed first, then the measurement and all
its channels are written in one transaction. Every lookup is scoped to the tenant (another
tenant's id is not found).
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
from collections.abc import Callable
from typing import IO, Any, cast

import rfc8785
import sqlalchemy as sa
from pydantic import BaseModel
from sqlalchemy.engine import Connection
from sqlalchemy.orm import Session

from solver.validation import MeasurementError
from solver.validation.channelset import MAX_UPLOAD_BYTES, ChannelSet
from solver.validation.io.readers import FORMATS

from .. import idempotency, pages
from ..db import Database, iso_utc, utcnow
from ..engine import queue
from ..fields import NUL_MESSAGE, channel_error
from ..problems import Problem
from . import codec, scalar_rows, upload
from .models import Measurement, MeasurementChannel, MeasurementScalar
from .schemas import MeasurementOut

log = logging.getLogger(__name__)
MEASUREMENTS = cast(sa.Table, Measurement.__table__)
CHANNELS = cast(sa.Table, MeasurementChannel.__table__)
SCALARS = cast(sa.Table, MeasurementScalar.__table__)


def too_large(size: int, filename: str) -> Problem:
    return Problem(
        413,
        f"{filename}: file is {size / 2**20:.1f} MiB; the limit is {MAX_UPLOAD_BYTES // 2**20} MiB",
        slug="upload-too-large",
    )


def parse_mapping(text: str | None) -> dict[str, Any] | None:
    """The ``mapping`` form field: a JSON object, or absent."""
    if text is None or not text.strip():
        return None
    try:
        mapping = json.loads(text)
        if _has_nul(mapping):
            raise _field_problem("mapping", NUL_MESSAGE)
    except ValueError as exc:
        raise _field_problem("mapping", f"not valid JSON: {exc}") from None
    if not isinstance(mapping, dict):
        raise _field_problem("mapping", "must be a JSON object from file channels to ours")
    return mapping


def _has_nul(node: Any) -> bool:
    if isinstance(node, str):
        return "\x00" in node
    if isinstance(node, dict):
        return any(_has_nul(k) or _has_nul(v) for k, v in node.items())
    if isinstance(node, list):
        return any(_has_nul(v) for v in node)
    return False


def _field_problem(field: str, message: str) -> Problem:
    return Problem(
        422,
        f"{field}: {message}",
        slug="validation-error",
        errors=[{"field": field, "message": message}],
    )


def read_upload(
    file: IO[bytes], *, filename: str, mapping: dict[str, Any] | None, format: str | None
) -> ChannelSet:
    """Parse an uploaded file from its spooled copy (a CSV streamed, ``upload``); a broken one
    is a 422 naming its file, line and field."""
    size = file.seek(0, io.SEEK_END)
    if size > MAX_UPLOAD_BYTES:
        raise too_large(size, filename)
    if format is not None and format not in FORMATS:
        raise _field_problem("format", f"'{format}' is not one of {', '.join(FORMATS)}")
    try:
        channels = upload.read_measurement_file(file, mapping=mapping, format=format, name=filename)
    except MeasurementError as exc:
        raise measurement_problem(exc) from None
    except Exception as exc:  # a reader's library choked: still the file's fault
        log.warning("reading %s failed: %r", filename, exc)
        raise Problem(
            422,
            f"{filename}: cannot be read as a measurement: {exc}",
            slug="bad-measurement",
            file=filename,
            line=None,
            field=None,
            errors=[{"field": "file", "message": str(exc)}],
        ) from None
    if not channels.channels:
        raise Problem(
            422,
            f"{filename}: no channels were read (a mapping names which channels to take)",
            slug="bad-measurement",
            file=filename,
            line=None,
            field=None,
            errors=[{"field": "mapping", "message": "no channels were read"}],
        )
    return channels


def read_scalars_upload(data: bytes, *, filename: str) -> list[Any]:
    """The scalars of an uploaded scalars part (JSON or CSV of FORMATS.md); a broken one is a
    422 naming the scalar and its field."""
    if len(data) > scalar_rows.MAX_SCALAR_BYTES:
        limit = scalar_rows.MAX_SCALAR_BYTES // 2**20
        raise _field_problem("scalars", f"{filename}: more than {limit} MiB of scalars")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise _field_problem("scalars", f"{filename}: not UTF-8 text") from None
    try:
        return scalar_rows.parse_upload_text(text, filename=filename)
    except MeasurementError as exc:
        raise measurement_problem(exc) from None


def measurement_problem(exc: MeasurementError) -> Problem:
    field = exc.field
    return Problem(
        422,
        str(exc),
        slug="bad-measurement",
        file=exc.file,
        line=exc.line,
        field=field,
        errors=[{"field": field if field else "file", "message": str(exc)}],
    )


def check_model_channels(
    channels: ChannelSet, mapping: dict[str, Any] | None, *, json_upload: bool
) -> None:
    """A 422 naming the first channel that no model has (a comparison could never use it):
    its ``channels[i].name``, the ``mapping`` entry that named it, or the file."""
    for i, name in enumerate(channels.names):
        message = channel_error(name)
        if message is None:
            continue
        field = f"channels[{i}].name" if json_upload else "file"
        for key, target in (mapping or {}).items():
            to = target.get("channel") if isinstance(target, dict) else target
            if isinstance(to, str) and to.split("#")[0] == name:
                field = f"mapping[{key!r}]"
                break
        raise _field_problem(field, message)


def store(
    db: Database,
    *,
    tenant_id: int,
    channels: ChannelSet,
    name: str | None,
    format: str,
    source_filename: str | None,
    sha256: str,
    mapping: dict[str, Any] | None,
    idem: idempotency.Claim | None = None,
) -> str:
    """Write the measurement, every channel and every scalar (``channels.scalars``) in one
    transaction; returns its id. A channel the model does not have is a 422 (nothing is
    stored)."""
    check_model_channels(channels, mapping, json_upload=format == "json")
    measurement_id = queue.new_job_id()
    rows = codec.encode(measurement_id, channels)
    scalars = scalar_rows.encode(measurement_id, list(channels.scalars))
    try:
        _insert(
            db,
            tenant_id,
            measurement_id,
            rows,
            scalars,
            name,
            format,
            source_filename,
            sha256,
            mapping,
            idem,
        )
    except sa.exc.IntegrityError:  # the same key at the same time: answer as its replay
        done = idempotency.replay(db, idem)
        if done is None:
            raise
        return done
    return measurement_id


def _insert(
    db: Database,
    tenant_id: int,
    measurement_id: str,
    rows: list[dict[str, Any]],
    scalars: list[dict[str, Any]],
    name: str | None,
    format: str,
    source_filename: str | None,
    sha256: str,
    mapping: dict[str, Any] | None,
    idem: idempotency.Claim | None,
) -> None:
    with db.write() as conn:
        conn.execute(
            MEASUREMENTS.insert().values(
                id=measurement_id,
                tenant_id=tenant_id,
                name=name,
                format=format[:32],
                source_filename=None if source_filename is None else source_filename[:255],
                sha256=sha256,
                n_channels=len(rows),
                n_scalars=len(scalars),
                mapping=mapping,
                created_at=utcnow(),
            )
        )
        if rows:
            conn.execute(CHANNELS.insert(), rows)
        if scalars:
            conn.execute(SCALARS.insert(), scalars)
        idempotency.record(conn, idem, measurement_id)


def sha256_json(body: Any) -> str:
    return hashlib.sha256(rfc8785.dumps(body)).hexdigest()


def get_measurement(session: Session, *, tenant_id: int, measurement_id: str) -> Measurement:
    m = session.scalar(
        sa.select(Measurement).where(
            Measurement.id == measurement_id, Measurement.tenant_id == tenant_id
        )
    )
    if m is None:
        raise Problem(404, f"no measurement {measurement_id}", slug="not-found")
    return m


def channel_names(session: Session, measurement_id: str) -> list[str]:
    return list(
        session.scalars(
            sa.select(MeasurementChannel.name)
            .where(MeasurementChannel.measurement_id == measurement_id)
            .order_by(MeasurementChannel.position)
        )
    )


def load_channels(session: Session, m: Measurement) -> ChannelSet:
    """The stored measurement as the ChannelSet the comparison reads."""
    rows = session.scalars(
        sa.select(MeasurementChannel)
        .where(MeasurementChannel.measurement_id == m.id)
        .order_by(MeasurementChannel.position)
    )
    try:
        out = codec.decode(rows, source=m.source_filename or m.name or m.id, format=m.format)
    except codec.CorruptMeasurement as exc:
        raise Problem(500, str(exc), slug="corrupt-measurement") from None
    out.scalars = load_scalars(session, m.id)
    return out


def load_scalars(session: Session, measurement_id: str) -> list[Any]:
    """The measurement's scalars (``solver.validation.scalars.Scalar``), in upload order."""
    rows = session.scalars(
        sa.select(MeasurementScalar)
        .where(MeasurementScalar.measurement_id == measurement_id)
        .order_by(MeasurementScalar.position)
    )
    try:
        return scalar_rows.decode(rows)
    except MeasurementError as exc:
        raise Problem(500, str(exc), slug="corrupt-measurement") from None


def scalar_setups(session: Session, measurement_id: str) -> list[str]:
    """The set-ups the measurement's scalars belong to, in order of first appearance."""
    rows = session.scalars(
        sa.select(MeasurementScalar.setup)
        .where(MeasurementScalar.measurement_id == measurement_id)
        .order_by(MeasurementScalar.position)
    )
    return list(dict.fromkeys(rows))


def out(m: Measurement, channels: ChannelSet) -> MeasurementOut:
    return MeasurementOut(
        id=m.id,
        name=m.name,
        format=m.format,
        source_filename=m.source_filename,
        sha256=m.sha256,
        created_at=iso_utc(m.created_at),
        channels=[c.to_json() for c in channels.channels.values()],
        scalars=[sc.to_json() for sc in channels.scalars],
    )


def describe(session: Session, *, tenant_id: int, measurement_id: str) -> MeasurementOut:
    m = get_measurement(session, tenant_id=tenant_id, measurement_id=measurement_id)
    return out(m, load_channels(session, m))


class MeasurementSummary(BaseModel):
    """A measurement as listed: ``MeasurementOut`` with each channel's ``name``, ``unit``,
    ``n_samples``, ``cfc``, ``sigma``, ``repeats`` and ``source`` (what is known without reading
    the samples; the time span and missing samples are in ``GET /v1/measurements/{id}``)."""

    id: str
    name: str | None
    format: str
    source_filename: str | None
    sha256: str
    created_at: str | None
    channels: list[dict[str, Any]]
    scalars: list[dict[str, Any]] = []


def list_measurements(
    session: Session, *, tenant_id: int, limit: int, cursor: str | None
) -> tuple[list[MeasurementSummary], str | None]:
    """The tenant's measurements, newest first, a page at a time (``pages``)."""
    query = sa.select(Measurement).where(Measurement.tenant_id == tenant_id)
    rows, next_cursor = pages.page(session, query, Measurement.id, limit=limit, cursor=cursor)
    channels: dict[str, list[dict[str, Any]]] = {m.id: [] for m in rows}
    if rows:
        for c in session.execute(
            sa.select(
                CHANNELS.c.measurement_id,
                CHANNELS.c.name,
                CHANNELS.c.unit,
                CHANNELS.c.length,
                CHANNELS.c.cfc,
                CHANNELS.c.sigma,
                CHANNELS.c.n_repeats,
                CHANNELS.c.source,
            )
            .where(CHANNELS.c.measurement_id.in_(list(channels)))
            .order_by(CHANNELS.c.measurement_id, CHANNELS.c.position)
        ):
            channels[c.measurement_id].append(
                {
                    "name": c.name,
                    "unit": c.unit,
                    "n_samples": c.length,
                    "cfc": c.cfc,
                    "sigma": c.sigma,
                    "repeats": max(1, c.n_repeats),  # as ChannelSet counts: one curve is 1
                    "source": c.source,
                }
            )
    scalars: dict[str, list[dict[str, Any]]] = {m.id: [] for m in rows}
    if rows:
        found = session.scalars(
            sa.select(MeasurementScalar)
            .where(MeasurementScalar.measurement_id.in_(list(scalars)))
            .order_by(MeasurementScalar.measurement_id, MeasurementScalar.position)
        ).all()
        for r in found:
            scalars[r.measurement_id].extend(sc.to_json() for sc in scalar_rows.decode([r]))
    items = [
        MeasurementSummary(
            id=m.id,
            name=m.name,
            format=m.format,
            source_filename=m.source_filename,
            sha256=m.sha256,
            created_at=iso_utc(m.created_at),
            channels=channels[m.id],
            scalars=scalars[m.id],
        )
        for m in rows
    ]
    return items, next_cursor


Referrers = Callable[[Connection, int, str], list[tuple[str, str]]]
"""``(conn, tenant_id, measurement_id) -> [(kind, id), ...]``: what refers to a measurement.
Registered by the resources that refer to measurements (comparisons, studies), which this
module does not import (they sit above it)."""
_REFERRERS: list[Referrers] = []


def referred_to_by(fn: Referrers) -> Referrers:
    """Register a function that names what refers to a measurement (a decorator)."""
    _REFERRERS.append(fn)
    return fn


def in_use(what: str, referrers: list[tuple[str, str]]) -> Problem:
    """The 409 of a delete refused while ``referrers`` (kind, id) refer to ``what``."""
    shown = ", ".join(f"{kind} {id_}" for kind, id_ in referrers[:10])
    if len(referrers) > 10:
        shown += f" and {len(referrers) - 10} more"
    return Problem(
        409,
        f"{what} is referred to by {shown}; delete those first",
        slug="in-use",
        referred_by=[{"kind": kind, "id": id_} for kind, id_ in referrers],
    )


def delete(db: Database, *, tenant_id: int, measurement_id: str) -> None:
    """Delete the measurement and its channels; 404 when the tenant has none of that id, 409
    naming the comparisons and studies that refer to it."""
    what = f"measurement {measurement_id}"
    try:
        with db.write() as conn:
            owned = conn.execute(
                sa.select(MEASUREMENTS.c.id)
                .where(MEASUREMENTS.c.id == measurement_id, MEASUREMENTS.c.tenant_id == tenant_id)
                .with_for_update()
            ).first()
            if owned is None:
                raise Problem(404, f"no {what}", slug="not-found")
            referrers = [r for fn in _REFERRERS for r in fn(conn, tenant_id, measurement_id)]
            if referrers:
                raise in_use(what, referrers)
            conn.execute(CHANNELS.delete().where(CHANNELS.c.measurement_id == measurement_id))
            conn.execute(SCALARS.delete().where(SCALARS.c.measurement_id == measurement_id))
            conn.execute(MEASUREMENTS.delete().where(MEASUREMENTS.c.id == measurement_id))
            keys = idempotency.KEYS
            conn.execute(
                keys.delete().where(
                    keys.c.tenant_id == tenant_id,
                    keys.c.scope == "/v1/measurements",
                    keys.c.resource_id == measurement_id,
                )
            )
    except sa.exc.IntegrityError:  # a referrer that no registered function names
        raise Problem(
            409, f"{what} is referred to by another resource", slug="in-use", referred_by=[]
        ) from None
