"""The API's description of itself: /docs and /redoc work offline, the landing page, and the
OpenAPI document's security scheme, problem+json errors, links and spec constraints."""

from __future__ import annotations

import re
from typing import Any

import pytest
from pydantic import ValidationError
from svc_helpers import SHORT_SPEC, auth

from service import openapi_docs
from service.app import create_app
from service.idempotency import MAX_KEY
from service.settings import Settings
from solver import presets
from solver.effect_declarations import declared
from solver.spec import TISSUES, JobSpec

_URL_ATTR = re.compile(r"""(?:src|href)\s*=\s*["']([^"']+)["']""")
_JS_URL = re.compile(r"""(?:url:\s*|spec-url=)['"]([^'"]+)['"]""")
OPEN_ROUTES = {"/healthz", "/readyz", "/metrics"}


@pytest.fixture(scope="module")
def spec() -> dict[str, Any]:
    """The document of an app with the default settings (its database is never opened)."""
    return create_app(Settings(database_url="sqlite://")).openapi()


def _operations(spec: dict[str, Any]) -> list[tuple[str, str, dict[str, Any]]]:
    return [(m.upper(), p, op) for p, ops in spec["paths"].items() for m, op in ops.items()]


@pytest.mark.parametrize("page", ["/docs", "/redoc"])
def test_docs_pages_load_nothing_from_another_host(client: Any, page: str) -> None:
    r = client.get(page)
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    assert "//" not in re.sub(r"<!--.*?-->", "", r.text).replace("://testserver", ""), r.text
    urls = _URL_ATTR.findall(r.text) + _JS_URL.findall(r.text)
    assets = [u for u in urls if u.startswith(openapi_docs.ASSETS_URL + "/")]
    assert len(assets) >= (3 if page == "/docs" else 2), urls  # script, (style), favicon
    assert "/openapi.json" in urls
    for url in urls:
        got = client.get(url)
        assert got.status_code == 200, (url, got.text[:200])
        assert len(got.content) > 1000, url
    for name in openapi_docs.ASSETS:
        assert client.get(f"{openapi_docs.ASSETS_URL}/{name}").status_code == 200, name
    for url in assets:
        kind = client.get(url).headers["content-type"]
        assert any(t in kind for t in ("javascript", "css", "image/png")), (url, kind)


def test_an_asset_that_is_not_there_is_a_problem(client: Any) -> None:
    r = client.get(f"{openapi_docs.ASSETS_URL}/nope.js")
    assert r.status_code == 404
    assert r.headers["content-type"].startswith("application/problem+json")


def test_landing_page_links_the_docs_and_health_and_needs_no_key(client: Any) -> None:
    r = client.get("/")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    links = set(_URL_ATTR.findall(r.text))
    assert {"/docs", "/healthz", "/readyz"} <= links, links
    assert all(u.startswith("/") and not u.startswith("//") for u in links), links
    for url in links:
        assert client.get(url).status_code in (200, 503), url  # /readyz: 503 while not ready
    for step in ("make run", "babt keys create --tenant", "curl", "/v1/jobs", "Bearer"):
        assert step in r.text, step
    assert "BABT=http://testserver" in r.text  # the curl steps name this service


def test_every_v1_operation_needs_the_bearer_key_and_the_others_do_not(
    spec: dict[str, Any],
) -> None:
    scheme = spec["components"]["securitySchemes"][openapi_docs.BEARER]
    assert scheme == {**scheme, "type": "http", "scheme": "bearer"}
    for method, path, op in _operations(spec):
        headers = [p["name"].lower() for p in op.get("parameters", []) if p["in"] == "header"]
        assert "authorization" not in headers, (method, path)
        if path.startswith("/v1/"):
            assert op.get("security") == [{openapi_docs.BEARER: []}], (method, path)
            assert "401" in op["responses"] and "429" in op["responses"], (method, path)
        else:
            assert path in OPEN_ROUTES, path
            assert "security" not in op and "401" not in op["responses"], (method, path)
    assert not {"/", "/docs", "/redoc", "/openapi.json"} & set(spec["paths"])


def test_metrics_needs_the_key_in_the_document_when_its_setting_says_so(
    settings: Settings, db: Any
) -> None:
    from fastapi.testclient import TestClient

    keyed = settings.model_copy(update={"metrics_key_required": True})
    op = create_app(keyed, db).openapi()["paths"]["/metrics"]["get"]
    assert op["security"] == [{openapi_docs.BEARER: []}] and "401" in op["responses"]
    assert "429" not in op["responses"]  # a scrape takes no token
    assert TestClient(create_app(keyed, db)).get("/metrics").status_code == 401


def test_the_described_key_is_what_the_routes_ask_for(client: Any, spec: dict[str, Any]) -> None:
    for method, path, op in _operations(spec):
        if method != "GET" or "{" in path:
            continue
        r = client.get(path)
        if "security" in op:
            assert r.status_code == 401, (path, r.text)
        else:
            assert r.status_code in (200, 503), (path, r.text)


def test_every_error_is_a_problem_and_the_expected_ones_are_listed(spec: dict[str, Any]) -> None:
    assert "Problem" in spec["components"]["schemas"]
    assert "HTTPValidationError" not in spec["components"]["schemas"]
    for method, path, op in _operations(spec):
        responses = op["responses"]
        for code, answer in responses.items():
            if int(code) >= 400:
                assert answer["content"] == {
                    "application/problem+json": {"schema": openapi_docs.PROBLEM_REF}
                }, (method, path, code)
        expected = {"503"} if path != "/healthz" else set()
        if "requestBody" in op:
            expected |= {"400", "413", "415", "422"}
        names = "{" in path or (method == "POST" and path in ("/v1/comparisons", "/v1/studies"))
        if names:  # an id in the path, or a measurement_id or job_id in the body
            expected |= {"404", "422"}
        assert expected <= set(responses), (method, path, sorted(responses))
    operations = {(m, p) for m, p, _ in _operations(spec)}
    assert set(openapi_docs.CONFLICTS) <= operations
    assert openapi_docs.NOT_ACCEPTABLE <= operations
    assert set(openapi_docs.UNAVAILABLE) <= operations
    assert set(openapi_docs.MEDIA) <= operations
    for method, path in openapi_docs.CONFLICTS:
        assert "409" in spec["paths"][path][method.lower()]["responses"]


def test_every_creating_post_links_to_the_get_of_what_it_made(spec: dict[str, Any]) -> None:
    ids = {op["operationId"]: (m, p) for m, p, op in _operations(spec)}
    linked = set()
    for method, path, op in _operations(spec):
        created = [c for c in ("201", "202") if c in op["responses"]]
        if method != "POST" or not created:
            continue
        links = op["responses"][created[0]]["links"]
        assert len(links) == 1, (path, links)
        (link,) = links.values()
        target_method, target = ids[link["operationId"]]
        # a named maker under a collection (POST /v1/studies/paper) reads from the collection
        base = path if target.startswith(path + "/{") else path.rpartition("/")[0]
        assert target_method == "GET" and target.startswith(base + "/{"), (path, target)
        assert set(link["parameters"]) == set(re.findall(r"\{([^}]+)\}", target))
        linked.add(path)
    assert {"/v1/jobs", "/v1/measurements", "/v1/comparisons", "/v1/studies"} <= linked
    assert "/v1/studies/{study_id}/revisions" in linked
    assert "/v1/studies/paper" in linked


def test_following_the_link_of_a_submitted_job_reads_it(
    client: Any, tenant: tuple[int, str], spec: dict[str, Any]
) -> None:
    op = spec["paths"]["/v1/jobs"]["post"]
    (link,) = op["responses"]["202"]["links"].values()
    assert link["parameters"] == {"job_id": "$response.body#/id"}
    r = client.post("/v1/jobs", json=SHORT_SPEC, headers=auth(tenant[1]))
    assert r.status_code == 202, r.text
    got = client.get(f"/v1/jobs/{r.json()['id']}", headers=auth(tenant[1]))
    assert got.status_code == 200 and got.json()["id"] == r.json()["id"]


def test_the_answers_that_are_not_json_are_described(client: Any, spec: dict[str, Any]) -> None:
    assert set(spec["paths"]["/metrics"]["get"]["responses"]["200"]["content"]) == {"text/plain"}
    assert client.get("/metrics").headers["content-type"].startswith("text/plain")
    histories = spec["paths"]["/v1/jobs/{job_id}/histories"]["get"]["responses"]["200"]
    assert {"application/json", "text/csv", "application/octet-stream"} <= set(histories["content"])


def test_the_idempotency_key_header_has_its_length(spec: dict[str, Any]) -> None:
    seen = 0
    for _method, _path, op in _operations(spec):
        for p in op.get("parameters", []):
            if p["in"] == "header" and p["name"].lower() == "idempotency-key":
                assert p["schema"] == {"type": "string", "minLength": 1, "maxLength": MAX_KEY}
                seen += 1
    assert seen >= 4


def _component(spec: dict[str, Any], name: str) -> dict[str, Any]:
    return spec["components"]["schemas"][name]["properties"]


def test_the_spec_schema_names_what_validation_accepts(spec: dict[str, Any]) -> None:
    """The enums of the document are the names the spec's validators accept: each one is
    accepted, and a name outside them is refused."""
    enums = {
        ("Projectile", "preset"): presets.names("projectiles"),
        ("Armor", "preset"): presets.names("armors"),
        ("ImpactSite", "preset"): presets.names("impact_sites"),
        ("Layer", "material"): presets.names("materials"),
        ("EffectUse", "name"): tuple(sorted(declared())),
    }
    for (model, field), names in enums.items():
        assert tuple(_component(spec, model)[field]["enum"]) == names, (model, field)
    materials = _component(spec, "ImpactSite")["materials"]["anyOf"][0]
    assert tuple(materials["propertyNames"]["enum"]) == TISSUES
    assert tuple(materials["additionalProperties"]["enum"]) == TISSUES[:-1]

    base = {"projectile": {"velocity_m_s": 400}}
    for site in presets.names("impact_sites"):
        JobSpec.model_validate({**base, "impact_site": {"preset": site}})
    for name in sorted(declared()):
        JobSpec.model_validate({**base, "effects": [{"name": name}]})
    for bad in (
        {**base, "impact_site": {"preset": "nope"}},
        {**base, "effects": [{"name": "nope"}]},
        {**base, "impact_site": {"materials": {"nope": "muscle"}}},
        {**base, "armor": {"layers": [{"material": "nope", "thickness_mm": 1, "width_mm": 1,
                                       "height_mm": 1}]}},
    ):  # fmt: skip
        with pytest.raises(ValidationError):
            JobSpec.model_validate(bad)
