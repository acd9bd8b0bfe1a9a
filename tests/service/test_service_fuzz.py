"""Property-based tests of the whole API from its own OpenAPI document (Schemathesis).

Every operation of ``/openapi.json`` is called in process (ASGI) with requests that
Schemathesis generates from its schema, valid ones and invalid ones, authenticated with a test
key, on SQLite and without workers (submitted jobs stay queued): once with the ids it
generates, mostly of resources that do not exist, and once with the ids of resources that do.
Whatever is sent, no answer is a 5xx, every 4xx is ``application/problem+json`` with the
problem's members, and every answer is one the document lists (status, media type, schema).
The operations are read from the document of an app built at collection (its database is
never opened), so that a new route is fuzzed without an edit here.
"""

from __future__ import annotations

import json
import re
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis.checks import (
    content_type_conformance,
    not_a_server_error,
    response_schema_conformance,
    status_code_conformance,
)
from schemathesis.generation.modes import GenerationMode
from svc_helpers import FAST, SHORT_SPEC, TINY_CSV, auth, problem

from service.app import create_app
from service.db import Database
from service.migrate import upgrade_to_head
from service.settings import Settings
from service.tenants.service import create_api_key

EXAMPLES = 10
"""Generated requests per operation, generation mode and kind of ids: the run stays bounded."""
BOUNDED = settings(
    max_examples=EXAMPLES,
    deadline=None,
    database=None,
    derandomize=True,
    suppress_health_check=list(HealthCheck),
)
MODES = [GenerationMode.POSITIVE, GenerationMode.NEGATIVE]
BODY_IDS = ("measurement_id", "job_id")
"""Body members that name an existing resource in the runs with existing ids."""

_DOCUMENT = create_app(Settings(database_url="sqlite://")).openapi()
OPERATIONS = [f"{m.upper()} {p}" for p, ops in _DOCUMENT["paths"].items() for m in ops]


def _names_resources(label: str) -> bool:
    """Whether the operation takes an id in its path or a body member of ``BODY_IDS``."""
    method, path = label.split(" ", 1)
    op = _DOCUMENT["paths"][path][method.lower()]
    return "{" in path or any(name in repr(op.get("requestBody")) for name in BODY_IDS)


@dataclass(frozen=True)
class Fuzzed:
    schema: Any
    key: str
    ids: dict[str, Any]
    """Path parameters and body members naming resources that exist: a measurement, a study,
    its revision 0 and that revision's comparison, a job."""


@pytest.fixture(scope="module")
def fuzzed(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Fuzzed]:
    """The app's schema on a fresh SQLite database holding a measurement, a study and a job."""
    from fastapi.testclient import TestClient

    path: Path = tmp_path_factory.mktemp("fuzz") / "babt.db"
    fast = {k.removeprefix("BABT_").lower(): v for k, v in FAST.items()}
    # no rate limit: the run sends more requests with its one key than a client may
    s = Settings(database_url=f"sqlite:///{path}", rate_limit_per_s=0, **fast)
    db = Database(s)
    upgrade_to_head(db)
    with db.session(write=True) as session:
        _tenant, key = create_api_key(session, tenant_name="fuzz")
    app = create_app(s, db)
    h = auth(key)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        with TestClient(app) as client:
            r = client.post("/v1/measurements", files={"file": ("m.csv", TINY_CSV)}, headers=h)
            assert r.status_code == 201, r.text
            m = r.json()["id"]
            study = {"measurement_id": m, "spec": SHORT_SPEC}
            r = client.post("/v1/studies", json=study, headers=h)
            assert r.status_code == 201, r.text
            revision = r.json()["revisions"][0]
            ids = {"measurement_id": m, "study_id": r.json()["id"], "n": revision["n"]}
            ids["comparison_id"] = revision["comparison_id"]
            r = client.post("/v1/jobs", json=SHORT_SPEC, headers=h)
            assert r.status_code == 202, r.text
            ids["job_id"] = r.json()["id"]
    yield Fuzzed(schemathesis.openapi.from_asgi("/openapi.json", app), key, ids)
    db.dispose()


def problem_json(ctx: Any, response: Any, case: Any) -> bool | None:
    """A 4xx is problem+json: ``type`` (``/problems/<slug>``), ``title``, ``status`` (the
    answer's) and ``detail``."""
    if not 400 <= response.status_code < 500:
        return None
    media = response.headers.get("content-type", [""])
    media = (media[0] if isinstance(media, list) else media).split(";")[0].strip()
    assert media == "application/problem+json", (
        f"{response.status_code} answered as {media!r}: {response.text[:300]}"
    )
    body = response.json()
    assert body["status"] == response.status_code, body
    assert str(body["type"]).startswith("/problems/"), body
    assert isinstance(body["title"], str) and isinstance(body["detail"], str), body
    return True


CHECKS = [
    not_a_server_error,
    problem_json,
    status_code_conformance,
    content_type_conformance,
    response_schema_conformance,
]
"""No 5xx; a 4xx is problem+json; and every answer is as documented (its status, its media
type, its body's schema), so that the document stays true."""


def _fuzz(fuzzed: Fuzzed, label: str, mode: GenerationMode, *, existing: bool) -> None:
    method, path = label.split(" ", 1)
    operation = fuzzed.schema[path][method]
    fixed = {}
    if existing:
        names = re.findall(r"\{([^}]+)\}", path)
        fixed = {n: fuzzed.ids[n] for n in names if n in fuzzed.ids}

    @given(case=operation.as_strategy(mode, path_parameters=fixed or None))
    @BOUNDED
    def run(case: Any) -> None:
        if existing and isinstance(case.body, dict):
            for name in BODY_IDS:
                if name in case.body:
                    case.body[name] = fuzzed.ids[name]
        case.call_and_validate(headers=auth(fuzzed.key), checks=CHECKS)

    run()


def _cases(labels: list[str], *, existing: bool) -> list[Any]:
    """(label, mode) of each operation: negative only for one with inputs left to break."""
    out = []
    for label in labels:
        method, path = label.split(" ", 1)
        op = _DOCUMENT["paths"][path][method.lower()]
        inputs = [p for p in op.get("parameters", []) if not (existing and p["in"] == "path")]
        for mode in MODES if inputs or "requestBody" in op else MODES[:1]:
            out.append(pytest.param(label, mode, id=f"{label}-{mode}"))
    return out


@pytest.mark.slow
@pytest.mark.parametrize(("label", "mode"), _cases(OPERATIONS, existing=False))
def test_any_request_is_answered_without_5xx(
    fuzzed: Fuzzed, label: str, mode: GenerationMode
) -> None:
    _fuzz(fuzzed, label, mode, existing=False)


_NAMING = [o for o in OPERATIONS if _names_resources(o)]
# the deletes last, the study's before the measurement's (a measurement in use is a 409)
_EXISTING = [o for o in _NAMING if not o.startswith("DELETE ")]
_EXISTING += [o for o in reversed(_NAMING) if o.startswith("DELETE ")]


@pytest.mark.slow
@pytest.mark.parametrize(("label", "mode"), _cases(_EXISTING, existing=True))
def test_requests_on_existing_resources_are_answered_without_5xx(
    fuzzed: Fuzzed, label: str, mode: GenerationMode
) -> None:
    """With the ids of the fixture's resources in the path and the body, so that requests
    reach the code behind the lookups; the deletes run last, once the others are done."""
    _fuzz(fuzzed, label, mode, existing=True)


# What the fuzzing found (each was a 500), kept as examples that run in the fast loop.
LONE = "\ud800"
"""A lone surrogate: JSON can write it (``"\\ud800"``), no UTF-8 text can hold it."""


def _raw(client: Any, path: str, body: Any, key: str, **headers: str) -> Any:
    """POST ``body`` as JSON written with ASCII escapes (so that a lone surrogate survives)."""
    data = json.dumps(body).encode()
    h = {**auth(key), "Content-Type": "application/json", **headers}
    return client.post(path, content=data, headers=h)


def _problem_422(r: Any, field: str) -> dict[str, Any]:
    body = problem(r, 422)
    assert any(e["field"] == field for e in body["errors"]), body
    json.dumps(body).encode()  # what the problem quotes is text again
    return body


def test_a_lone_surrogate_in_a_text_is_a_422_naming_the_field(
    client: Any, tenant: tuple[int, str], ids: dict[str, str]
) -> None:
    key = tenant[1]
    study = {"measurement_id": ids["measurement"], "spec": SHORT_SPEC, "name": f"a{LONE}"}
    body = _problem_422(_raw(client, "/v1/studies", study, key), "name")
    assert "surrogate" in body["detail"]
    revision = {"note": f"x{LONE}"}
    path = f"/v1/studies/{ids['study']}/revisions"
    _problem_422(_raw(client, path, revision, key), "note")
    json_channels = {
        "name": "m",
        "channels": [{"name": "bfd", "unit": f"mm{LONE}", "time_s": [0, 1e-6], "values": [0, 1]}],
    }
    _problem_422(_raw(client, "/v1/measurements", json_channels, key), "channels[0].unit")


def test_a_lone_surrogate_in_a_key_of_the_body_is_a_422(
    client: Any, tenant: tuple[int, str], ids: dict[str, str]
) -> None:
    key = tenant[1]
    spec = {**SHORT_SPEC, "impact_site": {"materials": {LONE: "muscle"}}}
    _problem_422(_raw(client, "/v1/jobs", spec, key), "(request)")
    _problem_422(_raw(client, "/v1/jobs", spec, key, **{"Idempotency-Key": "k1"}), "(request)")
    patch = {"spec_patch": {"impact_site": {LONE: None}}}
    path = f"/v1/studies/{ids['study']}/revisions"
    _problem_422(_raw(client, path, patch, key), "(request)")


def test_a_problem_quoting_a_lone_surrogate_is_still_answered(
    client: Any, tenant: tuple[int, str]
) -> None:
    mapping = json.dumps({"bfd": f"bfd{LONE}"})  # ASCII: the escape reaches the parser
    r = client.post(
        "/v1/measurements",
        files={"file": ("m.csv", TINY_CSV)},
        data={"mapping": mapping},
        headers=auth(tenant[1]),
    )
    body = problem(r, 422)
    assert "bfd\\ud800" in body["detail"], body  # written as JSON writes it


def test_an_integer_beyond_json_floats_in_a_patch_with_a_key_is_judged_as_without(
    client: Any, tenant: tuple[int, str], ids: dict[str, str]
) -> None:
    path = f"/v1/studies/{ids['study']}/revisions"
    patch = {"spec_patch": {"projectile": {"velocity_m_s": 2**60}}}
    plain = _raw(client, path, patch, tenant[1])
    keyed = _raw(client, path, patch, tenant[1], **{"Idempotency-Key": "big"})
    assert plain.status_code == keyed.status_code == 422, (plain.text, keyed.text)
    assert problem(keyed, 422)["errors"] == problem(plain, 422)["errors"]
    again = _raw(client, path, patch, tenant[1], **{"Idempotency-Key": "big"})
    assert again.status_code == 422
