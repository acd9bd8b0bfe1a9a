"""Errors as users meet them: 415 for a body that is not JSON, one ``type`` scheme, NaN and
Infinity a 422 on every route, no Python internals in texts, a duplicate effect in a revision
refused, and the result as CSV (or 406). SQLite and PostgreSQL."""

from __future__ import annotations

import csv
import io
import json
from typing import Any

import pytest
import sqlalchemy as sa
from svc_helpers import SHORT_SPEC, auth, problem

from service.db import Database
from service.engine.models import Job, Result
from service.jobs.result_csv import summary_csv
from service.problems import plain


def post_raw(client: Any, key: str, path: str, text: str, ctype: str | None) -> Any:
    headers = {**auth(key), **({"content-type": ctype} if ctype else {})}
    return client.post(path, content=text.encode(), headers=headers)


@pytest.mark.parametrize("ctype", [None, "text/plain", "application/x-www-form-urlencoded"])
def test_a_body_that_is_not_json_is_a_415(
    client: Any, tenant: tuple[int, str], ids: dict[str, str], ctype: str | None
) -> None:
    body = json.dumps(SHORT_SPEC)
    for path in (
        "/v1/jobs",
        "/v1/comparisons",
        "/v1/studies",
        f"/v1/studies/{ids['study']}/revisions",
    ):
        p = problem(post_raw(client, tenant[1], path, body, ctype), 415)
        assert p["type"] == "/problems/unsupported-media-type"
    r = post_raw(client, tenant[1], "/v1/measurements", "{}", "text/plain")
    assert problem(r, 415)["type"] == "/problems/unsupported-media-type"
    r = post_raw(client, tenant[1], "/v1/jobs", body, "application/json; charset=utf-8")
    assert r.status_code == 202, r.text


def test_every_problem_type_is_a_problems_uri(client: Any, tenant: tuple[int, str]) -> None:
    h = auth(tenant[1])
    for r in (
        client.get("/v1/nothing", headers=h),
        client.put("/v1/jobs", headers=h),
        client.get("/v1/jobs/nope", headers=h),
        client.get("/v1/jobs"),
    ):
        assert r.headers["content-type"].startswith("application/problem+json")
        assert r.json()["type"].startswith("/problems/"), r.text


def test_nan_and_infinity_are_a_422_on_every_route(
    client: Any, tenant: tuple[int, str], ids: dict[str, str]
) -> None:
    key, m = tenant[1], ids["measurement"]
    spec = json.dumps(SHORT_SPEC).replace('"t_end_us": 200', '"t_end_us": NaN')
    window = '{"measurement_id": "%s", "spec": %s, "windows": [[0, Infinity]]}'
    channel = '{"channels": [{"name": "bfd", "unit": "mm", "time_s": [0, NaN], "values": [0, 1]}]}'
    cases = [
        ("/v1/jobs", spec),
        ("/v1/comparisons", window % (m, json.dumps(SHORT_SPEC))),
        ("/v1/studies", window % (m, json.dumps(SHORT_SPEC))),
        (f"/v1/studies/{ids['study']}/revisions", '{"spec_patch": {"solver": {"q1": NaN}}}'),
        ("/v1/measurements", channel),
    ]
    for path, text in cases:
        body = problem(post_raw(client, key, path, text, "application/json"), 422)
        assert body["type"] == "/problems/validation-error", body
        for e in body["errors"]:
            assert "tuple" not in e["field"] and "nullable" not in e["field"], e
        if "windows" in text:
            assert [e["field"] for e in body["errors"]] == ["windows[0][1]"], body


def test_texts_carry_no_python_internals() -> None:
    assert plain("must be >= np.float64(1e-06) s") == "must be >= 1e-06 s"
    assert plain("n = np.int64(3)") == "n = 3"


def test_a_duplicate_effect_in_a_revision_is_a_422(
    client: Any, tenant: tuple[int, str], ids: dict[str, str]
) -> None:
    effect = {"name": "armor_body_gap", "params": {"gap_mm": 2.0}}
    body = {"effects": [effect, {**effect, "params": {"gap_mm": 3.0}}]}
    r = client.post(f"/v1/studies/{ids['study']}/revisions", json=body, headers=auth(tenant[1]))
    p = problem(r, 422)
    assert [e["field"] for e in p["errors"]] == ["effects[1].name"]


def test_the_result_as_csv_or_406(client: Any, db: Database, tenant: tuple[int, str]) -> None:
    h = auth(tenant[1])
    job = client.post("/v1/jobs", json=SHORT_SPEC, headers=h).json()
    summary = {"bfd": {"peak_mm": 12.5, "context": None}, "shots": [{"ok": True}], "a/b": "x,y"}
    with db.session(write=True) as session:
        result = Result(kind="simulation", summary=summary)
        session.add(result)
        session.flush()
        session.execute(
            sa.update(Job)
            .where(Job.id == job["id"])
            .values(status="succeeded", result_id=result.id)
        )
        session.commit()
    r = client.get(f"/v1/jobs/{job['id']}/result", params={"format": "csv"}, headers=h)
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    header, row = list(csv.reader(io.StringIO(r.text)))
    got = dict(zip(header, row, strict=True))
    assert got["/bfd/peak_mm"] == "12.5" and got["/bfd/context"] == ""
    assert got["/shots/0/ok"] == "true" and got["/a~1b"] == "x,y"
    assert got["/job/id"] == job["id"]
    problem(client.get(f"/v1/jobs/{job['id']}/result", params={"format": "xml"}, headers=h), 406)
    assert client.get(f"/v1/jobs/{job['id']}/result", headers=h).json()["bfd"]["peak_mm"] == 12.5


def test_summary_csv_is_one_row() -> None:
    text = summary_csv({"x": 1.0, "y": {"z": [1, 2]}, "e": {}})
    assert text.splitlines() == ["/x,/y/z/0,/y/z/1,/e", "1.0,1,2,{}"]
