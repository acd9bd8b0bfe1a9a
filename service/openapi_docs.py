"""The API's description of itself: ``/openapi.json``, Swagger UI at ``/docs`` and ReDoc at
``/redoc``, with their scripts and styles served from the installed ``fastapi-offline``
package under ``/docs/assets`` (no CDN: the pages work on a machine without internet access).

``describe`` completes FastAPI's generated document from the routes themselves, so that a new
route is described without edits here: the bearer scheme on every operation that needs an API
key (Swagger's Authorize button; the ``Authorization`` header is then not listed as a
parameter), the problem+json errors each operation can answer (``Problem``), the
``Idempotency-Key`` header's length, and links from the answer of each ``POST`` that creates
a resource to the ``GET`` that reads it.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from typing import Any

from fastapi import FastAPI, Request
from fastapi.dependencies.models import Dependant
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.responses import HTMLResponse
from fastapi.routing import APIRoute
from fastapi.staticfiles import StaticFiles

from .auth import current_tenant
from .idempotency import MAX_KEY
from .problems import PROBLEM_JSON

ASSETS_URL = "/docs/assets"
ASSETS = ("swagger-ui-bundle.js", "swagger-ui.css", "redoc.standalone.js", "favicon.png")
"""The files of ``fastapi_offline/static`` the pages load."""
BEARER = "bearerAuth"
PROBLEM_REF = {"$ref": "#/components/schemas/Problem"}

PROBLEM_SCHEMA: dict[str, Any] = {
    "title": "Problem",
    "description": "RFC 9457 problem details; a rejected body or parameter adds `errors`, "
    "and some problems add members of their own (`job_status`, `workers`, ...).",
    "type": "object",
    "required": ["type", "title", "status", "detail"],
    "properties": {
        "type": {"type": "string", "description": "`/problems/<slug>`", "pattern": "^/problems/"},
        "title": {"type": "string"},
        "status": {"type": "integer", "minimum": 400, "maximum": 599},
        "detail": {"type": "string"},
        "instance": {"type": "string", "description": "the request's path"},
        "errors": {
            "type": "array",
            "items": {
                "type": "object",
                "required": ["field", "message"],
                "properties": {
                    "field": {"type": "string", "examples": ["shots[2].velocity_m_s"]},
                    "message": {"type": "string"},
                },
            },
        },
    },
    "additionalProperties": True,
}

ERRORS: dict[int, str] = {
    400: "The body is not valid JSON (`/problems/malformed-json`).",
    401: "No valid API key: send `Authorization: Bearer <key>` (`/problems/unauthorized`).",
    404: "No such resource for this tenant (`/problems/not-found`).",
    406: "A `format` this resource cannot be read as (`/problems/not-acceptable`).",
    409: "The resource is not in a state that allows this yet.",
    413: "The body is larger than the limit (`/problems/body-too-large`).",
    415: "The body is not of a media type this operation reads "
    "(`/problems/unsupported-media-type`).",
    422: "A parameter or a field of the body breaks a rule; `errors` names each "
    "(`/problems/validation-error`, `/problems/idempotency-key-reused`).",
    429: "More requests with this API key than its rate limit allows (`/problems/rate-limited`); "
    "retry after `Retry-After` seconds.",
    503: "The database is unavailable (`/problems/database-unavailable`); retry later.",
}

CONFLICTS: dict[tuple[str, str], str] = {
    ("DELETE", "/v1/jobs/{job_id}"): "The job has already ended (`/problems/job-ended`).",
    ("GET", "/v1/jobs/{job_id}/result"): "The job has not succeeded "
    "(`/problems/result-not-ready`).",
    ("GET", "/v1/jobs/{job_id}/histories"): "The job has not succeeded "
    "(`/problems/result-not-ready`).",
    ("POST", "/v1/comparisons"): "`job_id` names a job that has not succeeded "
    "(`/problems/result-not-ready`).",
    ("GET", "/v1/comparisons/{comparison_id}/plot.png"): "The comparison has not succeeded "
    "(`/problems/result-not-ready`).",
    ("GET", "/v1/studies/{study_id}/error-history.png"): "No revision has been scored yet "
    "(`/problems/result-not-ready`).",
    ("DELETE", "/v1/measurements/{measurement_id}"): "Comparisons or studies still refer to "
    "the measurement (`/problems/in-use`, `referred_by`).",
    ("DELETE", "/v1/comparisons/{comparison_id}"): "The comparison is a study's revision; it "
    "is deleted with its study (`/problems/in-use`).",
}
"""The operations that answer 409, and when."""
NOT_ACCEPTABLE = {("GET", "/v1/jobs/{job_id}/result")}
"""The operations that answer 406 for an unknown ``format``."""
UNAVAILABLE: dict[tuple[str, str], str] = {
    ("GET", "/readyz"): "Not ready: the database is unavailable, its schema is not at this "
    "code's head (`/problems/schema-not-at-head`), or this host's workers are not ready "
    "(`/problems/workers-not-ready`, with `workers`).",
    ("POST", "/v1/measurements"): "The database is unavailable, or this API process is reading "
    "as many uploads as it may (`/problems/too-many-uploads`); retry after `Retry-After`.",
}
"""The operations whose 503 has more causes than the database being down."""
_TEXT = {"schema": {"type": "string"}}
_BINARY = {"schema": {"type": "string", "format": "binary"}}
MEDIA: dict[tuple[str, str], dict[str, Any]] = {
    ("GET", "/metrics"): {"text/plain": _TEXT},  # Prometheus text exposition
    ("GET", "/v1/jobs/{job_id}/result"): {"text/csv": _TEXT},  # ?format=csv
    ("GET", "/v1/jobs/{job_id}/histories"): {
        "text/csv": _TEXT,
        "application/octet-stream": _BINARY,
    },
}
"""The media types a 200 answers besides (or, for ``/metrics``, instead of) JSON."""
KEY_SETTINGS = {"/metrics": "metrics_key_required"}
"""Paths that need a key only when a setting says so (``BABT_METRICS_KEY_REQUIRED``)."""
NO_DATABASE = {"/healthz"}
"""The paths that answer without the database (every other one is a 503 while it is down)."""


def install(app: FastAPI) -> None:
    """Serve the docs pages and their assets, and describe the app with ``describe``. The app
    is made with ``docs_url=None, redoc_url=None`` (FastAPI's own pages load from a CDN)."""
    app.mount(
        ASSETS_URL,
        StaticFiles(packages=[("fastapi_offline", "static")]),
        name="docs-assets",
    )
    openapi_url = app.openapi_url or "/openapi.json"

    @app.get("/docs", include_in_schema=False)
    def swagger_ui(request: Request) -> HTMLResponse:
        root = request.scope.get("root_path", "")
        return get_swagger_ui_html(
            openapi_url=root + openapi_url,
            title=f"{app.title} - Swagger UI",
            swagger_js_url=f"{root}{ASSETS_URL}/swagger-ui-bundle.js",
            swagger_css_url=f"{root}{ASSETS_URL}/swagger-ui.css",
            swagger_favicon_url=f"{root}{ASSETS_URL}/favicon.png",
            # no validator badge (it would call an outside host); the key survives a reload
            swagger_ui_parameters={"validatorUrl": None, "persistAuthorization": True},
        )

    @app.get("/redoc", include_in_schema=False)
    def redoc(request: Request) -> HTMLResponse:
        root = request.scope.get("root_path", "")
        return get_redoc_html(
            openapi_url=root + openapi_url,
            title=f"{app.title} - ReDoc",
            redoc_js_url=f"{root}{ASSETS_URL}/redoc.standalone.js",
            redoc_favicon_url=f"{root}{ASSETS_URL}/favicon.png",
            with_google_fonts=False,
        )

    generate = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            app.openapi_schema = describe(generate(), app)
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]


def describe(schema: dict[str, Any], app: FastAPI) -> dict[str, Any]:
    """``schema`` (FastAPI's document of ``app``) completed as the module's docstring says."""
    components = schema.setdefault("components", {})
    components.setdefault("schemas", {})["Problem"] = PROBLEM_SCHEMA
    components["securitySchemes"] = {
        BEARER: {
            "type": "http",
            "scheme": "bearer",
            "description": "An API key from `babt keys create --tenant NAME`.",
        }
    }
    settings = getattr(app.state, "settings", None)
    for route, method, op in _operations(schema, app):
        tenant = _needs_key(route)
        setting = KEY_SETTINGS.get(route.path)
        keyed = tenant or bool(setting and getattr(settings, setting, False))
        op["parameters"] = [
            p for p in op.get("parameters", []) if not _is_header(p, "authorization")
        ]
        for p in op["parameters"]:
            if _is_header(p, "idempotency-key"):
                p["description"] = (
                    "Sent again with the same body, answers the first request's resource; "
                    "with another body, a 422 (API.md)."
                )
                p["schema"] = {"type": "string", "minLength": 1, "maxLength": MAX_KEY}
        if not op["parameters"]:
            del op["parameters"]
        if keyed:
            op["security"] = [{BEARER: []}]
        codes = _error_codes(route, method, op, keyed=keyed, rate_limited=tenant)
        if _names_in_body(op, components["schemas"]):
            codes.add(404)
        responses = op.setdefault("responses", {})
        media = MEDIA.get((method, route.path))
        if media is not None and "200" in responses:
            content = responses["200"].setdefault("content", {})
            if route.path == "/metrics":
                content.clear()
            content.update(media)
        responses.pop("422", None)  # FastAPI's, for a route with parameters (or a key's header)
        special = {
            409: CONFLICTS.get((method, route.path)),
            503: UNAVAILABLE.get((method, route.path)),
        }
        for code in sorted(codes):
            responses[str(code)] = {
                "description": special.get(code) or ERRORS[code],
                "content": {PROBLEM_JSON: {"schema": PROBLEM_REF}},
            }
    _add_links(schema)
    used = repr(schema["paths"])
    for name in ("HTTPValidationError", "ValidationError"):
        if f"#/components/schemas/{name}'" not in used:
            components["schemas"].pop(name, None)
    return schema


def _operations(schema: dict[str, Any], app: FastAPI) -> Iterator[tuple[Any, str, dict[str, Any]]]:
    """(route, method, operation) of every documented operation; a route as FastAPI resolves
    it in an included router (its ``path``, ``methods`` and ``dependant``)."""
    paths = schema.get("paths", {})
    for route in _api_routes(app):
        if not route.include_in_schema:
            continue
        for method in sorted(route.methods or ()):
            op = paths.get(route.path_format, {}).get(method.lower())
            if op is not None:
                yield route, method, op


def _api_routes(app: FastAPI) -> list[Any]:
    try:  # FastAPI keeps an included router's routes inside it, resolved on use
        from fastapi.routing import iter_route_contexts
    except ImportError:  # older FastAPI: included routes are the app's own
        return [r for r in app.routes if isinstance(r, APIRoute)]
    return [c for c in iter_route_contexts(app.routes) if isinstance(c.original_route, APIRoute)]


def _calls(dependant: Dependant) -> Iterator[Callable[..., Any] | None]:
    yield dependant.call
    for sub in dependant.dependencies:
        yield from _calls(sub)


def _needs_key(route: Any) -> bool:
    return any(call is current_tenant for call in _calls(route.dependant))


def _is_header(param: dict[str, Any], name: str) -> bool:
    return param.get("in") == "header" and str(param.get("name", "")).lower() == name


def _error_codes(
    route: Any, method: str, op: dict[str, Any], *, keyed: bool, rate_limited: bool
) -> set[int]:
    codes: set[int] = set()
    has_body = "requestBody" in op
    if has_body:
        codes |= {400, 413, 415, 422}
    if op.get("parameters"):
        codes.add(422)
    if keyed:
        codes.add(401)
        if rate_limited:
            codes.add(429)
    if "{" in route.path:
        codes.add(404)
    if (method, route.path) in CONFLICTS:
        codes.add(409)
    if (method, route.path) in NOT_ACCEPTABLE:
        codes.add(406)
    if route.path not in NO_DATABASE:
        codes.add(503)
    return codes


def _names_in_body(op: dict[str, Any], component_schemas: dict[str, Any]) -> bool:
    """Whether the JSON body names another resource (a member ``*_id``: 404 when it is none
    of the tenant's)."""
    body = op.get("requestBody", {})
    return any(name.endswith("_id") for name in _members(body, component_schemas))


_PARAM = re.compile(r"\{([^}]+)\}")


def _add_links(schema: dict[str, Any]) -> None:
    """Each ``POST P`` answering 201 or 202 links to ``GET P/{x}`` (a named maker under a
    collection, ``POST C/name`` with no ``GET C/name/{x}``, to ``GET C/{x}``): ``x`` from the
    answer's member of that name when its schema has one (a revision's ``n``), else from its
    ``id``; the path parameters of ``P`` itself from the request."""
    paths = schema.get("paths", {})
    component_schemas = schema.get("components", {}).get("schemas", {})
    for path, ops in paths.items():
        post = ops.get("post")
        if post is None:
            continue
        parent, _, last = path.rpartition("/")
        bases = [path] if last.startswith("{") else [path, parent]
        for target, target_ops, match in _reads(paths, bases):
            get = target_ops["get"]
            new = match.group(1)
            for status in ("201", "202"):
                answer = post.get("responses", {}).get(status)
                if answer is None:
                    continue
                members = _members(answer, component_schemas)
                source = new if new in members else "id"
                parameters = {p: f"$request.path.{p}" for p in _PARAM.findall(path)}
                parameters[new] = f"$response.body#/{source}"
                answer["links"] = {
                    get["operationId"]: {
                        "operationId": get["operationId"],
                        "parameters": parameters,
                        "description": f"`{source}` of the answer reads it: GET {target}",
                    }
                }


def _reads(paths: dict[str, Any], bases: list[str]) -> list[tuple[str, Any, re.Match[str]]]:
    """The first of ``bases`` with a ``GET base/{x}``: [(its path, its operations, match)]."""
    for base in bases:
        for target, target_ops in paths.items():
            get = target_ops.get("get")
            match = re.fullmatch(re.escape(base) + r"/\{([^}/]+)\}", target)
            if get is not None and match is not None and "operationId" in get:
                return [(target, target_ops, match)]
    return []


def _members(answer: dict[str, Any], component_schemas: dict[str, Any]) -> set[str]:
    """The members of a request body's or an answer's JSON object."""
    body = answer.get("content", {}).get("application/json", {}).get("schema", {})
    ref = body.get("$ref", "")
    if ref.startswith("#/components/schemas/"):
        body = component_schemas.get(ref.rsplit("/", 1)[-1], {})
    return set(body.get("properties", {}))
