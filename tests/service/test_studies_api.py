"""POST/GET /v1/studies in-process, without workers: revision 0 is the spec as given, revision n
merges its RFC 7386 patch into it and adds its effects; a merged spec that breaks a rule is a
422 naming the field with nothing stored; the merge patch itself; tenant isolation.
SQLite and PostgreSQL."""

from __future__ import annotations

import secrets
from typing import Any

import pytest
import sqlalchemy as sa
from svc_helpers import SHORT_SPEC, TINY_CSV, auth, problem

from service.db import Database
from service.engine.models import Job
from service.studies.merge_patch import merge_patch
from service.studies.models import StudyRevision
from service.tenants.service import create_api_key
from solver.effects import catalog

SHORT = SHORT_SPEC
CSV = TINY_CSV


def counts(db: Database) -> tuple[int, int]:
    with db.session() as s:
        return (
            s.scalar(sa.select(sa.func.count()).select_from(StudyRevision)) or 0,
            s.scalar(sa.select(sa.func.count()).select_from(Job)) or 0,
        )


@pytest.fixture
def study(client: Any, tenant: tuple[int, str]) -> str:
    r = client.post("/v1/measurements", files={"file": ("m.csv", CSV)}, headers=auth(tenant[1]))
    assert r.status_code == 201, r.text
    r = client.post(
        "/v1/studies",
        json={"measurement_id": r.json()["id"], "spec": SHORT, "name": "B1"},
        headers=auth(tenant[1]),
    )
    assert r.status_code == 201, r.text
    assert r.headers["location"] == f"/v1/studies/{r.json()['id']}"
    return r.json()["id"]


def test_merge_patch_follows_rfc_7386() -> None:
    # The examples of RFC 7386 appendix A (a selection) and nesting.
    assert merge_patch({"a": "b"}, {"a": "c"}) == {"a": "c"}
    assert merge_patch({"a": "b"}, {"b": "c"}) == {"a": "b", "b": "c"}
    assert merge_patch({"a": "b", "b": "c"}, {"a": None}) == {"b": "c"}
    assert merge_patch({"a": ["b"]}, {"a": "c"}) == {"a": "c"}
    assert merge_patch({"a": "c"}, {"a": ["b"]}) == {"a": ["b"]}
    assert merge_patch({"a": {"b": "c"}}, {"a": {"b": "d", "c": None}}) == {"a": {"b": "d"}}
    assert merge_patch({"a": [{"b": "c"}]}, {"a": [1]}) == {"a": [1]}
    assert merge_patch({"e": None}, {"a": 1}) == {"e": None, "a": 1}
    assert merge_patch([1, 2], {"a": "b", "c": None}) == {"a": "b"}
    assert merge_patch({}, {"a": {"bb": {"ccc": None}}}) == {"a": {"bb": {}}}
    target = {"solver": {"q1": 1.5, "q2": 0.06}}
    assert merge_patch(target, {"solver": {"q1": 1.0}}) == {"solver": {"q1": 1.0, "q2": 0.06}}
    assert target == {"solver": {"q1": 1.5, "q2": 0.06}}  # the input is not modified


def test_revision_0_and_a_patched_revision(
    client: Any, tenant: tuple[int, str], study: str
) -> None:
    key = tenant[1]
    body = client.get(f"/v1/studies/{study}", headers=auth(key)).json()
    (rev0,) = body["revisions"]
    assert rev0["n"] == 0 and rev0["status"] == "queued" and rev0["score"] is None
    assert body["spec"] == SHORT
    assert body["error_history"] == {"channels": [], "scalars": [], "rows": []}
    problem(client.get(f"/v1/studies/{study}/error-history.png", headers=auth(key)), 409)

    # The paper's rib-cage variant (Models 3-4) and a Q1/Q2 change as one merge patch.
    patch = {
        "solver": {"q1": 1.0, "q2": None},
        "impact_site": {"materials": {"rib_cage": "muscle"}},
    }
    r = client.post(
        f"/v1/studies/{study}/revisions",
        json={"spec_patch": patch, "note": "ribs as muscle, Q1 1.0"},
        headers=auth(key),
    )
    assert r.status_code == 202, r.text
    rev1 = r.json()
    assert r.headers["location"] == f"/v1/studies/{study}/revisions/1"
    assert rev1["n"] == 1 and rev1["note"] == "ribs as muscle, Q1 1.0"
    assert rev1["spec_patch"] == patch
    comparison = client.get(f"/v1/comparisons/{rev1['comparison_id']}", headers=auth(key)).json()
    assert comparison["status"] == "queued"
    job = client.get(f"/v1/jobs/{rev1['job_id']}", headers=auth(key)).json()
    assert job["kind"] == "comparison"
    assert client.get(r.headers["location"], headers=auth(key)).json()["n"] == 1
    assert len(client.get(f"/v1/studies/{study}", headers=auth(key)).json()["revisions"]) == 2


def test_a_revision_with_an_effect(client: Any, tenant: tuple[int, str], study: str) -> None:
    if not catalog():
        pytest.skip("the effect catalog is empty in this build")
    effect = next(iter(catalog().values()))
    params = {p.name: (p.min + p.max) / 2 for p in effect.params}
    r = client.post(
        f"/v1/studies/{study}/revisions",
        json={"effects": [{"name": effect.name, "params": params}], "note": "add it"},
        headers=auth(tenant[1]),
    )
    assert r.status_code == 202, r.text
    assert r.json()["effects"] == [{"name": effect.name, "params": params}]


@pytest.mark.parametrize(
    "body, field",
    [
        ({"spec_patch": {"solver": {"t_end_us": 10}}}, "solver.t_end_us"),
        ({"spec_patch": {"projectile": {"velocity_m_s": "fast"}}}, "projectile.velocity_m_s"),
        ({"spec_patch": {"projectile": {"spin": 3}}}, "projectile.spin"),
        ({"spec_patch": {"projectile": None}}, "projectile"),
        ({"spec_patch": {"armor": {"preset": "cardboard"}}}, "armor.preset"),
        ({"spec_patch": [1, 2]}, "spec_patch"),
        ({"effects": [{"name": "no_such_effect"}]}, "effects[0]"),
        ({"effects": [{"name": "armor_body_gap", "params": {"gap_mm": 1e6}}]}, "effects[0]"),
        ({"note": "x" * 3000}, "note"),
        ({"colour": "red"}, "colour"),
    ],
)
def test_a_revision_that_breaks_a_rule_is_refused_and_stores_nothing(
    client: Any, tenant: tuple[int, str], db: Database, study: str, body: dict, field: str
) -> None:
    before = counts(db)
    r = client.post(f"/v1/studies/{study}/revisions", json=body, headers=auth(tenant[1]))
    problem_body = problem(r, 422)
    assert problem_body["errors"][0]["field"] == field, problem_body
    assert field in problem_body["detail"]
    assert counts(db) == before


def test_bad_studies_and_tenant_isolation(
    client: Any, tenant: tuple[int, str], db: Database, study: str
) -> None:
    key = tenant[1]
    measurement_id = client.get(f"/v1/studies/{study}", headers=auth(key)).json()["measurement_id"]
    before = counts(db)
    r = client.post(
        "/v1/studies",
        json={"measurement_id": measurement_id, "spec": {**SHORT, "colour": "red"}},
        headers=auth(key),
    )
    assert problem(r, 422)["errors"][0]["field"] == "spec.colour"
    r = client.post(
        "/v1/studies",
        json={"measurement_id": measurement_id, "spec": SHORT, "channels": ["heart.pressure"]},
        headers=auth(key),
    )
    assert problem(r, 422)["errors"][0]["field"] == "channels[0]"
    with db.session(write=True) as s:
        _, other = create_api_key(s, tenant_name=f"other-{secrets.token_hex(3)}")
    problem(client.get(f"/v1/studies/{study}", headers=auth(other)), 404)
    problem(client.post(f"/v1/studies/{study}/revisions", json={}, headers=auth(other)), 404)
    problem(client.get(f"/v1/studies/{study}/error-history.png", headers=auth(other)), 404)
    r = client.post(
        "/v1/studies", json={"measurement_id": measurement_id, "spec": SHORT}, headers=auth(other)
    )
    problem(r, 404)
    assert counts(db) == before
    problem(client.get(f"/v1/studies/{study}/revisions/7", headers=auth(key)), 404)
