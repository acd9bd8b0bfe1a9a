"""/v1/measurements: upload (multipart file or JSON channels) and read back.

The upload route reads the body itself (one route, two content types); parsing and storing
run in the thread pool so that a large file never holds the event loop. An upload holds one of
the process's upload slots (``BABT_MAX_CONCURRENT_UPLOADS``) from before its body is read until
it is stored or refused. A multipart upload may carry a ``scalars`` part (a file or a text
field: scalar results in the JSON or CSV form of FORMATS.md) beside or instead of ``file``.
"""

from __future__ import annotations

import hashlib
import io
import json
from typing import Any

from fastapi import APIRouter, Request, Response
from pydantic import ValidationError
from starlette.concurrency import run_in_threadpool
from starlette.datastructures import UploadFile

from solver.validation.channelset import MAX_UPLOAD_BYTES, ChannelSet

from .. import idempotency
from ..auth import CurrentTenant
from ..deps import DatabaseDep, ReadSession
from ..fields import PathId, check_text
from ..pages import Limit, Page
from ..problems import Problem, validation_errors
from . import json_channels, service, upload
from .schemas import MeasurementJsonIn, MeasurementOut
from .service import MeasurementSummary

router = APIRouter(prefix="/v1/measurements", tags=["measurements"])

UPLOAD_BODY_LIMIT = MAX_UPLOAD_BYTES + (1 << 20)
"""Body limit of uploads: the 50 MiB file plus room for the multipart envelope and mapping."""
MAX_SCALARS_PART_BYTES = 1 << 20
"""A ``scalars`` part may be up to 1 MiB (256 scalars take far less)."""
UPLOAD_RETRY_AFTER_S = 2
"""``Retry-After`` of an upload refused because this process reads its maximum already."""


def _inline(schema: dict[str, Any]) -> dict[str, Any]:
    """A JSON schema with its ``$defs`` written in place (OpenAPI resolves ``#`` elsewhere)."""
    defs = schema.pop("$defs", {})

    def walk(node: Any) -> Any:
        if isinstance(node, dict):
            ref = node.get("$ref", "")
            if ref.startswith("#/$defs/"):
                return walk(defs[ref.removeprefix("#/$defs/")])
            return {k: walk(v) for k, v in node.items()}
        if isinstance(node, list):
            return [walk(v) for v in node]
        return node

    return walk(schema)


_OPENAPI_BODY: dict[str, Any] = {
    "requestBody": {
        "required": True,
        "content": {
            "multipart/form-data": {
                "schema": {
                    "type": "object",
                    "properties": {
                        "file": {"type": "string", "format": "binary"},
                        "scalars": {
                            "type": "string",
                            "format": "binary",
                            "description": "scalar results (FORMATS.md), JSON or CSV, beside "
                            "or instead of 'file'",
                        },
                        "mapping": {
                            "type": "string",
                            "description": "JSON object: the file's channel names or codes "
                            "to ours (ISO-MME, LS-DYNA; renames for CSV)",
                        },
                        "name": {"type": "string"},
                        "format": {
                            "type": "string",
                            "enum": ["csv", "iso-mme", "nodout", "elout", "binout"],
                            "description": "detected from the content when left out",
                        },
                    },
                }
            },
            "application/json": {"schema": _inline(MeasurementJsonIn.model_json_schema())},
        },
    }
}


@router.post("", status_code=201, response_model=MeasurementOut, openapi_extra=_OPENAPI_BODY)
async def create_measurement(
    request: Request, tenant: CurrentTenant, db: DatabaseDep, response: Response
) -> MeasurementOut:
    """Store a measurement: a file (CSV, ISO-MME zip, LS-DYNA nodout/elout/binout) with an
    optional ``mapping``, or JSON channels. A broken file is a 422 naming file, line and
    field, and nothing is stored."""
    content_type = request.headers.get("content-type", "").split(";")[0].strip().lower()
    multipart = content_type in ("multipart/form-data", "application/x-www-form-urlencoded")
    if not multipart and content_type != "application/json":
        raise Problem(
            415,
            "send the file as multipart/form-data (field 'file') or channels as application/json",
            slug="unsupported-media-type",
        )
    slots = request.app.state.upload_slots
    if not slots.acquire():  # before the body is read: a refused upload costs nothing
        raise Problem(
            503,
            f"this API process is reading {slots.limit} uploads already; retry shortly",
            slug="too-many-uploads",
            headers={"Retry-After": str(UPLOAD_RETRY_AFTER_S), "Connection": "close"},
        )
    try:
        if multipart:
            stored = await _from_multipart(request, tenant.id, db)
        else:
            stored = await _from_json(request, tenant.id, db)
    finally:
        slots.release()
    response.headers["Location"] = f"/v1/measurements/{stored.id}"
    return stored


async def _scalars_part(part: Any) -> tuple[bytes, str] | None:
    """The ``scalars`` part's bytes and name (a file part or a text field), or None."""
    if part is None:
        return None
    if isinstance(part, UploadFile):
        data = await part.read(MAX_SCALARS_PART_BYTES + 1)
        return data, (part.filename or "scalars").rsplit("/", 1)[-1]
    text = check_text("scalars", part) or ""
    return text.encode("utf-8"), "scalars"


async def _from_multipart(request: Request, tenant_id: int, db: Any) -> MeasurementOut:
    form = await request.form(max_files=2, max_fields=8)  # the file parts spooled to disk
    try:
        part = form.get("file")
        scalars_part = await _scalars_part(form.get("scalars"))
        if not isinstance(part, UploadFile) and scalars_part is None:
            raise Problem(
                422,
                "file: the multipart body has no file part named 'file' (nor 'scalars')",
                slug="validation-error",
                errors=[{"field": "file", "message": "required"}],
            )
        file = part.file if isinstance(part, UploadFile) else None
        if isinstance(part, UploadFile):
            filename = (part.filename or "upload").rsplit("/", 1)[-1]
            size = part.file.seek(0, io.SEEK_END)
            if size > MAX_UPLOAD_BYTES:
                raise service.too_large(size, filename)
        else:
            assert scalars_part is not None
            filename = scalars_part[1]
        fields = {k: form.get(k) for k in ("mapping", "name", "format")}
        texts = {k: check_text(k, v if isinstance(v, str) else None) for k, v in fields.items()}
        mapping = service.parse_mapping(texts["mapping"])
        fmt = texts["format"] or None

        def parse_and_store() -> MeasurementOut:
            # the file's SHA-256; with a scalars part, that of both parts' digests
            file_sha = upload.size_and_sha256(file)[1] if file is not None else ""
            sha256 = file_sha
            if scalars_part is not None:
                both = f"{file_sha}:scalars:{hashlib.sha256(scalars_part[0]).hexdigest()}"
                sha256 = hashlib.sha256(both.encode()).hexdigest()
            asked = {"file_sha256": sha256, "filename": filename, **texts}
            idem = _claim(request, tenant_id, asked)
            done = idempotency.replay(db, idem)
            if done is not None:
                return _described(db, tenant_id, done)
            if file is not None:
                channels = service.read_upload(file, filename=filename, mapping=mapping, format=fmt)
            else:
                channels = ChannelSet(source=filename, format="scalars")
            if scalars_part is not None:
                channels.scalars = service.read_scalars_upload(
                    scalars_part[0], filename=scalars_part[1]
                )
            m_id = service.store(
                db,
                tenant_id=tenant_id,
                channels=channels,
                name=texts["name"] or filename,
                format=channels.format or fmt or "",
                source_filename=filename,
                sha256=sha256,
                mapping=mapping,
                idem=idem,
            )
            with db.session() as session:
                m = service.get_measurement(session, tenant_id=tenant_id, measurement_id=m_id)
                return service.out(m, channels)

        return await run_in_threadpool(parse_and_store)
    finally:
        await form.close()


def _claim(request: Request, tenant_id: int, asked: Any) -> idempotency.Claim | None:
    key = request.headers.get("idempotency-key")
    return idempotency.claim(tenant_id, request.url.path, key, asked)


def _described(db: Any, tenant_id: int, measurement_id: str) -> MeasurementOut:
    with db.session() as session:
        return service.describe(session, tenant_id=tenant_id, measurement_id=measurement_id)


async def _from_json(request: Request, tenant_id: int, db: Any) -> MeasurementOut:
    raw = await request.body()
    idem = _claim(request, tenant_id, raw)

    def parse_and_store() -> MeasurementOut:
        done = idempotency.replay(db, idem)
        if done is not None:
            return _described(db, tenant_id, done)
        try:
            # NaN and Infinity parse, and are refused by the schema's finite fields: a 422
            # naming the field, as on every route
            data = json.loads(raw)
        except ValueError as exc:
            raise Problem(
                400,
                f"the body is not valid JSON: {exc}",
                slug="malformed-json",
                errors=[{"field": "(body)", "message": str(exc)}],
            ) from None
        try:
            body = MeasurementJsonIn.model_validate(data)
        except ValidationError as exc:
            fields = validation_errors([dict(e) for e in exc.errors()])
            raise Problem(
                422,
                "; ".join(f"{e['field']}: {e['message']}" for e in fields[:5]),
                slug="validation-error",
                errors=fields,
            ) from None
        channels = json_channels.channel_set(body)
        m_id = service.store(
            db,
            tenant_id=tenant_id,
            channels=channels,
            name=body.name,
            format="json",
            source_filename=None,
            sha256=service.sha256_json(data),
            mapping=None,
            idem=idem,
        )
        with db.session() as session:
            m = service.get_measurement(session, tenant_id=tenant_id, measurement_id=m_id)
            return service.out(m, channels)

    return await run_in_threadpool(parse_and_store)


@router.get("/{measurement_id}", response_model=MeasurementOut)
def get_measurement(
    measurement_id: PathId, tenant: CurrentTenant, session: ReadSession
) -> MeasurementOut:
    """The measurement and its channels (name, SI unit, samples, time span, CFC, sigma,
    repeats, missing samples)."""
    return service.describe(session, tenant_id=tenant.id, measurement_id=measurement_id)


@router.get("", response_model=Page[MeasurementSummary])
def list_measurements(
    tenant: CurrentTenant, session: ReadSession, limit: Limit = 50, cursor: str | None = None
) -> Page[MeasurementSummary]:
    """The tenant's measurements, newest first, each with its channels' names, units and
    sample counts; pass ``next_cursor`` back as ``cursor`` for more."""
    items, next_cursor = service.list_measurements(
        session, tenant_id=tenant.id, limit=limit, cursor=cursor
    )
    return Page[MeasurementSummary](items=items, next_cursor=next_cursor)


@router.delete("/{measurement_id}", status_code=204, response_class=Response)
def delete_measurement(measurement_id: PathId, tenant: CurrentTenant, db: DatabaseDep) -> Response:
    """Delete the measurement; 409 naming the comparisons and studies that still refer to it."""
    service.delete(db, tenant_id=tenant.id, measurement_id=measurement_id)
    return Response(status_code=204)
