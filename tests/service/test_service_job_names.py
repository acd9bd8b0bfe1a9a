"""Jobs that can be told apart: the spec's name and a short input summary on the job, in the
job list and on the result; the job list filtered by name and status. SQLite and PostgreSQL."""

from __future__ import annotations

import copy
from typing import Any

import sqlalchemy as sa
from svc_helpers import SHORT_SPEC, auth, problem

from service.db import Database
from service.engine.models import Job, Result


def submit(client: Any, key: str, name: str, velocity: float) -> dict[str, Any]:
    spec = copy.deepcopy(SHORT_SPEC)
    spec["name"] = name
    spec["projectile"]["velocity_m_s"] = velocity
    r = client.post("/v1/jobs", json=spec, headers=auth(key))
    assert r.status_code == 202, r.text
    return dict(r.json())


def test_name_and_inputs_on_the_job_and_in_the_list(client: Any, tenant: tuple[int, str]) -> None:
    key = tenant[1]
    a = submit(client, key, "near", 700.0)
    b = submit(client, key, "far", 900.0)
    assert a["name"] == "near" and b["name"] == "far"
    assert a["inputs"] == {
        "projectile": SHORT_SPEC["projectile"]["preset"],
        "velocity_m_s": 700.0,
        "armor": SHORT_SPEC["armor"]["preset"],
        "impact_site": SHORT_SPEC["impact_site"]["preset"],
        "effects": [],
        "shots": 1,
    }
    got = client.get(f"/v1/jobs/{b['id']}", headers=auth(key)).json()
    assert got["name"] == "far" and got["inputs"]["velocity_m_s"] == 900.0
    items = client.get("/v1/jobs", params={"name": "near"}, headers=auth(key)).json()["items"]
    assert [j["id"] for j in items] == [a["id"]]
    assert items[0]["inputs"]["velocity_m_s"] == 700.0
    listed = client.get("/v1/jobs", headers=auth(key)).json()["items"]
    assert [j["name"] for j in listed] == ["far", "near"]
    q = {"name": "near", "status": "queued"}
    assert len(client.get("/v1/jobs", params=q, headers=auth(key)).json()["items"]) == 1
    q = {"name": "near", "status": "succeeded"}
    assert client.get("/v1/jobs", params=q, headers=auth(key)).json()["items"] == []
    assert client.get("/v1/jobs", params={"name": "none"}, headers=auth(key)).json()["items"] == []
    problem(client.get("/v1/jobs", params={"status": "bogus"}, headers=auth(key)), 422)


def test_the_result_names_its_job(client: Any, db: Database, tenant: tuple[int, str]) -> None:
    job = submit(client, tenant[1], "named", 800.0)
    with db.session(write=True) as session:
        result = Result(kind="simulation", summary={"bfd": {"peak_mm": 1.0}})
        session.add(result)
        session.flush()
        session.execute(
            sa.update(Job)
            .where(Job.id == job["id"])
            .values(status="succeeded", result_id=result.id, progress=1.0)
        )
        session.commit()
    body = client.get(f"/v1/jobs/{job['id']}/result", headers=auth(tenant[1])).json()
    assert body["bfd"] == {"peak_mm": 1.0}
    assert body["job"] == {"id": job["id"], "name": "named", "inputs": job["inputs"]}
