"""List and delete of measurements, comparisons and studies, in-process without workers.

Lists: the tenant's items newest first, paginated like ``GET /v1/jobs``. Deletes: 204, another
tenant's id and a second delete a 404; a measurement referred to by a comparison or a study is
a 409 naming them; a study's revision comparison is deleted with its study, not alone; a
deleted comparison's job is cancelled when still queued, and jobs and results stay; nothing
else is removed. SQLite and PostgreSQL.
"""

from __future__ import annotations

import secrets
from collections.abc import Callable
from typing import Any

import pytest
import sqlalchemy as sa
from svc_helpers import SHORT_SPEC, TINY_CSV, auth, problem

from service.comparisons import service as comparisons_service
from service.comparisons.models import Comparison
from service.db import Database, utcnow
from service.engine import queue
from service.engine.models import SUCCEEDED, Job, Result
from service.engine.outcomes import ChildJob, Succeeded
from service.idempotency import IdempotencyKey
from service.measurements import service as measurements_service
from service.measurements.models import Measurement, MeasurementChannel
from service.studies import service as studies_service
from service.studies.models import Study, StudyRevision
from service.tenants.service import create_api_key

TABLES = (Measurement, MeasurementChannel, Comparison, Study, StudyRevision, Job, Result)


def rows(db: Database) -> dict[str, int]:
    with db.session() as s:
        return {
            t.__tablename__: s.scalar(sa.select(sa.func.count()).select_from(t)) or 0
            for t in TABLES
        }


def other_key(db: Database) -> str:
    with db.session(write=True) as s:
        _, key = create_api_key(s, tenant_name=f"other-{secrets.token_hex(3)}")
    return key


def new_measurement(client: Any, key: str, **headers: str) -> str:
    r = client.post(
        "/v1/measurements", files={"file": ("m.csv", TINY_CSV)}, headers=auth(key) | headers
    )
    assert r.status_code == 201, r.text
    return str(r.json()["id"])


def new_comparison(client: Any, key: str, measurement: str, **body: Any) -> dict[str, Any]:
    r = client.post(
        "/v1/comparisons",
        json={"measurement_id": measurement, **(body or {"spec": SHORT_SPEC})},
        headers=auth(key),
    )
    assert r.status_code == 202, r.text
    return dict(r.json())


def new_study(client: Any, key: str, measurement: str, **headers: str) -> str:
    r = client.post(
        "/v1/studies",
        json={"measurement_id": measurement, "spec": SHORT_SPEC},
        headers=auth(key) | headers,
    )
    assert r.status_code == 201, r.text
    return str(r.json()["id"])


def succeed(db: Database, job_id: str, summary: dict[str, Any]) -> int:
    """Mark a job succeeded with a stored result, as a worker would; returns the result id."""
    with db.write() as conn:
        result_id = conn.execute(
            sa.insert(Result).values(kind="test", summary=summary).returning(Result.id)
        ).scalar_one()
        conn.execute(
            sa.update(Job)
            .where(Job.id == job_id)
            .values(status=SUCCEEDED, result_id=result_id, finished_at=utcnow(), progress=1.0)
        )
    return int(result_id)


MAKERS: dict[str, Callable[[Any, str, str], str]] = {
    "measurements": lambda client, key, m: new_measurement(client, key),
    "comparisons": lambda client, key, m: new_comparison(client, key, m)["id"],
    "studies": lambda client, key, m: new_study(client, key, m),
}


@pytest.mark.parametrize("resource", list(MAKERS))
def test_a_list_is_the_tenants_items_newest_first_a_page_at_a_time(
    client: Any, tenant: tuple[int, str], db: Database, resource: str
) -> None:
    key = tenant[1]
    m = new_measurement(client, key)
    made = [MAKERS[resource](client, key, m) for _ in range(3)]
    newest_first = ([m, *made] if resource == "measurements" else made)[::-1]
    # another tenant's items are not listed, nor is anything listed to it
    other = other_key(db)
    MAKERS[resource](client, other, new_measurement(client, other))

    r = client.get(f"/v1/{resource}?limit=2", headers=auth(key))
    assert r.status_code == 200, r.text
    first = r.json()
    assert [i["id"] for i in first["items"]] == newest_first[:2]
    assert first["next_cursor"]
    r = client.get(
        f"/v1/{resource}", params={"limit": 2, "cursor": first["next_cursor"]}, headers=auth(key)
    )
    second = r.json()
    assert [i["id"] for i in second["items"]] == newest_first[2:4]
    assert second["next_cursor"] is None
    everything = client.get(f"/v1/{resource}", headers=auth(key)).json()
    assert [i["id"] for i in everything["items"]] == newest_first
    assert everything["next_cursor"] is None

    # each item is the resource as its GET answers it, or the documented summary of it
    item = first["items"][0]
    full = client.get(f"/v1/{resource}/{item['id']}", headers=auth(key)).json()
    if resource == "comparisons":
        assert item == full
    elif resource == "measurements":
        assert item.keys() == full.keys()
        assert [c["name"] for c in item["channels"]] == [c["name"] for c in full["channels"]]
        for got, whole in zip(item["channels"], full["channels"], strict=True):
            assert got == {k: whole[k] for k in got}
            assert {"name", "unit", "n_samples", "repeats"} <= got.keys()
    else:
        assert item == {
            **{k: v for k, v in full.items() if k not in ("revisions", "error_history")},
            "n_revisions": len(full["revisions"]),
        }

    theirs = client.get(f"/v1/{resource}", headers=auth(other)).json()["items"]
    assert len(theirs) == (2 if resource == "measurements" else 1)
    assert not {i["id"] for i in theirs} & set(newest_first)

    field = problem(client.get(f"/v1/{resource}?cursor=nope", headers=auth(key)), 422)
    assert field["errors"][0]["field"] == "cursor"
    field = problem(client.get(f"/v1/{resource}?limit=0", headers=auth(key)), 422)
    assert "limit" in field["errors"][0]["field"]


def test_a_measurement_is_deleted_once_nothing_refers_to_it(
    client: Any, tenant: tuple[int, str], db: Database, ids: dict[str, str]
) -> None:
    key = tenant[1]
    m, study = ids["measurement"], ids["study"]
    comparison = new_comparison(client, key, m)["id"]
    revision_comparison = client.get(f"/v1/studies/{study}", headers=auth(key)).json()["revisions"][
        0
    ]["comparison_id"]
    bystander = new_measurement(client, key)
    before = rows(db)

    refused = problem(client.delete(f"/v1/measurements/{m}", headers=auth(key)), 409)
    assert refused["type"] == "/problems/in-use"
    assert f"study {study}" in refused["detail"] and f"comparison {comparison}" in refused["detail"]
    # the study's own comparison is named by its study
    assert revision_comparison not in refused["detail"]
    assert refused["referred_by"] == [
        {"kind": "comparison", "id": comparison},
        {"kind": "study", "id": study},
    ]
    assert rows(db) == before

    assert client.delete(f"/v1/comparisons/{comparison}", headers=auth(key)).status_code == 204
    refused = problem(client.delete(f"/v1/measurements/{m}", headers=auth(key)), 409)
    assert refused["referred_by"] == [{"kind": "study", "id": study}]
    assert client.delete(f"/v1/studies/{study}", headers=auth(key)).status_code == 204

    r = client.delete(f"/v1/measurements/{m}", headers=auth(key))
    assert r.status_code == 204 and r.content == b""
    problem(client.get(f"/v1/measurements/{m}", headers=auth(key)), 404)
    problem(client.delete(f"/v1/measurements/{m}", headers=auth(key)), 404)
    with db.session() as s:
        left = s.scalar(
            sa.select(sa.func.count())
            .select_from(MeasurementChannel)
            .where(MeasurementChannel.measurement_id == m)
        )
    assert left == 0
    assert client.get(f"/v1/measurements/{bystander}", headers=auth(key)).status_code == 200
    listed = client.get("/v1/measurements", headers=auth(key)).json()["items"]
    assert [i["id"] for i in listed] == [bystander]
    after = rows(db)
    assert after["measurements"] == before["measurements"] - 1
    # the jobs of the deleted comparisons stay (cancelled), as do the channels of the others
    assert after["jobs"] == before["jobs"]
    assert after["measurement_channels"] == before["measurement_channels"] - 1


def test_another_tenants_resources_are_not_found_and_stay(
    client: Any, tenant: tuple[int, str], db: Database, ids: dict[str, str]
) -> None:
    key, other = tenant[1], other_key(db)
    comparison = new_comparison(client, key, ids["measurement"])["id"]
    before = rows(db)
    for path in (
        f"/v1/measurements/{ids['measurement']}",
        f"/v1/comparisons/{comparison}",
        f"/v1/studies/{ids['study']}",
    ):
        assert "no " in problem(client.delete(path, headers=auth(other)), 404)["detail"]
        assert client.get(path, headers=auth(key)).status_code == 200
    for path in ("/v1/measurements", "/v1/comparisons", "/v1/studies"):
        problem(
            client.delete(f"{path}/0190aaaa-0000-7000-8000-000000000000", headers=auth(key)), 404
        )
    assert rows(db) == before


def test_a_study_is_deleted_with_its_revisions_and_their_comparisons(
    client: Any, tenant: tuple[int, str], db: Database, ids: dict[str, str]
) -> None:
    key, study = tenant[1], ids["study"]
    r = client.post(f"/v1/studies/{study}/revisions", json={"note": "again"}, headers=auth(key))
    assert r.status_code == 202, r.text
    revisions = client.get(f"/v1/studies/{study}", headers=auth(key)).json()["revisions"]
    assert [rev["n"] for rev in revisions] == [0, 1]
    kept_study = new_study(client, key, ids["measurement"])
    kept_comparison = new_comparison(client, key, ids["measurement"])["id"]
    kept = client.get(f"/v1/studies/{kept_study}", headers=auth(key)).json()
    before = rows(db)

    # a revision's comparison goes with its study, not alone
    c1 = revisions[1]["comparison_id"]
    refused = problem(client.delete(f"/v1/comparisons/{c1}", headers=auth(key)), 409)
    assert f"revision 1 of study {study}" in refused["detail"]
    assert refused["referred_by"] == [{"kind": "study", "id": study}]
    assert rows(db) == before

    assert client.delete(f"/v1/studies/{study}", headers=auth(key)).status_code == 204
    problem(client.get(f"/v1/studies/{study}", headers=auth(key)), 404)
    problem(client.get(f"/v1/studies/{study}/revisions/0", headers=auth(key)), 404)
    for rev in revisions:
        problem(client.get(f"/v1/comparisons/{rev['comparison_id']}", headers=auth(key)), 404)
        job = client.get(f"/v1/jobs/{rev['job_id']}", headers=auth(key)).json()
        assert job["status"] == "cancelled"  # queued when its study was deleted
    problem(client.delete(f"/v1/studies/{study}", headers=auth(key)), 404)

    after = rows(db)
    assert after["studies"] == before["studies"] - 1
    assert after["study_revisions"] == before["study_revisions"] - 2
    assert after["comparisons"] == before["comparisons"] - 2
    assert after["jobs"] == before["jobs"] and after["measurements"] == before["measurements"]
    assert client.get(f"/v1/studies/{kept_study}", headers=auth(key)).json() == kept
    assert client.get(f"/v1/comparisons/{kept_comparison}", headers=auth(key)).status_code == 200
    listed = client.get("/v1/studies", headers=auth(key)).json()["items"]
    assert [i["id"] for i in listed] == [kept_study]


def test_a_deleted_comparison_cancels_its_job_and_leaves_jobs_and_results(
    client: Any, tenant: tuple[int, str], db: Database
) -> None:
    key = tenant[1]
    m = new_measurement(client, key)
    model = client.post("/v1/jobs", json=SHORT_SPEC, headers=auth(key)).json()["id"]
    model_result = succeed(db, model, {"bfd": {"peak_mm": 1.0}})
    done = new_comparison(client, key, m, job_id=model)
    report = {"model_job_id": model, "metrics": {"bfd": {"nrmse_pct": 3.0}}, "failures": []}
    report_result = succeed(db, done["job_id"], report)
    queued = new_comparison(client, key, m)

    listed = client.get("/v1/comparisons", headers=auth(key)).json()["items"]
    assert [i["id"] for i in listed] == [queued["id"], done["id"]]
    assert listed[1]["status"] == "succeeded" and listed[1]["metrics"] == report["metrics"]
    assert listed[0]["status"] == "queued" and listed[0]["metrics"] is None
    before = rows(db)

    assert client.delete(f"/v1/comparisons/{queued['id']}", headers=auth(key)).status_code == 204
    job = client.get(f"/v1/jobs/{queued['job_id']}", headers=auth(key)).json()
    assert job["status"] == "cancelled"

    assert client.delete(f"/v1/comparisons/{done['id']}", headers=auth(key)).status_code == 204
    problem(client.get(f"/v1/comparisons/{done['id']}", headers=auth(key)), 404)
    problem(client.delete(f"/v1/comparisons/{done['id']}", headers=auth(key)), 404)
    # the jobs stay, the succeeded ones with their results
    assert client.get(f"/v1/jobs/{done['job_id']}", headers=auth(key)).json()["status"] == (
        "succeeded"
    )
    r = client.get(f"/v1/jobs/{model}/result", headers=auth(key))
    assert r.status_code == 200 and r.json()["bfd"] == {"peak_mm": 1.0}
    with db.session() as s:
        kept = set(s.scalars(sa.select(Result.id)))
    assert {model_result, report_result} <= kept
    after = rows(db)
    assert after["comparisons"] == before["comparisons"] - 2
    assert {k: v for k, v in after.items() if k != "comparisons"} == {
        k: v for k, v in before.items() if k != "comparisons"
    }
    assert client.get("/v1/comparisons", headers=auth(key)).json() == {
        "items": [],
        "next_cursor": None,
    }
    # the measurement is free again
    assert client.delete(f"/v1/measurements/{m}", headers=auth(key)).status_code == 204


def test_deleting_a_running_comparison_stops_its_jobs_and_fences_their_workers(
    client: Any, tenant: tuple[int, str], db: Database
) -> None:
    """The comparison's job holds its model run as a running child, as on a worker: the
    delete cancels both, and the workers' late writes are refused (nothing is stored)."""
    key = tenant[1]
    c = new_comparison(client, key, new_measurement(client, key))
    take = {"lease_seconds": 60, "max_attempts": 3}
    (parent,) = queue.claim(db, worker_id="w1", kinds=["comparison"], **take)
    assert parent.job_id == c["job_id"]
    assert queue.spawn(
        db, parent, [ChildJob("simulation", {"spec": SHORT_SPEC})], next_step=1, stage="solving"
    )
    (child,) = queue.claim(db, worker_id="w2", kinds=["simulation"], **take)
    assert client.get(f"/v1/comparisons/{c['id']}", headers=auth(key)).json()["status"] == (
        "running"
    )
    before = rows(db)

    assert client.delete(f"/v1/comparisons/{c['id']}", headers=auth(key)).status_code == 204
    for job_id in (parent.job_id, child.job_id):
        assert client.get(f"/v1/jobs/{job_id}", headers=auth(key)).json()["status"] == ("cancelled")
    assert not queue.complete(db, child, Succeeded(summary={"late": True}))
    assert rows(db) == {**before, "comparisons": before["comparisons"] - 1}


def test_a_deleted_resources_idempotency_key_makes_a_new_one(
    client: Any, tenant: tuple[int, str], db: Database
) -> None:
    key = tenant[1]
    first = new_measurement(client, key, **{"Idempotency-Key": "m-1"})
    assert new_measurement(client, key, **{"Idempotency-Key": "m-1"}) == first
    study = new_study(client, key, first, **{"Idempotency-Key": "s-1"})
    r = client.post(
        f"/v1/studies/{study}/revisions",
        json={"note": "n"},
        headers=auth(key) | {"Idempotency-Key": "r-1"},
    )
    assert r.status_code == 202, r.text
    assert client.delete(f"/v1/studies/{study}", headers=auth(key)).status_code == 204
    assert client.delete(f"/v1/measurements/{first}", headers=auth(key)).status_code == 204
    with db.session() as s:
        assert s.scalar(sa.select(sa.func.count()).select_from(IdempotencyKey)) == 0

    again = new_measurement(client, key, **{"Idempotency-Key": "m-1"})
    assert again != first
    assert client.get(f"/v1/measurements/{again}", headers=auth(key)).status_code == 200
    assert new_study(client, key, again, **{"Idempotency-Key": "s-1"}) != study


def test_a_resource_deleted_while_one_is_made_on_it_is_a_404(
    client: Any,
    tenant: tuple[int, str],
    db: Database,
    ids: dict[str, str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The measurement or study read, then deleted before the insert that refers to it: the
    insert's foreign key refuses it, and the answer is the 404 a later request would get."""
    tenant_id, key = tenant
    m = new_measurement(client, key)
    check_options = comparisons_service.check_options

    def delete_meanwhile(*args: Any) -> Any:
        checked = check_options(*args)
        measurements_service.delete(db, tenant_id=tenant_id, measurement_id=m)
        return checked

    monkeypatch.setattr(comparisons_service, "check_options", delete_meanwhile)
    before = rows(db)
    r = client.post(
        "/v1/comparisons", json={"measurement_id": m, "spec": SHORT_SPEC}, headers=auth(key)
    )
    assert f"no measurement {m}" in problem(r, 404)["detail"]
    assert rows(db)["jobs"] == before["jobs"] and rows(db)["comparisons"] == before["comparisons"]
    monkeypatch.undo()

    study = ids["study"]
    revision_spec = studies_service.revision_spec

    def delete_study_meanwhile(*args: Any) -> Any:
        spec = revision_spec(*args)
        studies_service.delete(db, tenant_id=tenant_id, study_id=study)
        return spec

    monkeypatch.setattr(studies_service, "revision_spec", delete_study_meanwhile)
    before = rows(db)
    r = client.post(f"/v1/studies/{study}/revisions", json={}, headers=auth(key))
    assert f"no study {study}" in problem(r, 404)["detail"]
    after = rows(db)
    assert after["jobs"] == before["jobs"] and after["study_revisions"] == 0
