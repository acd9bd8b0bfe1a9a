"""Comparisons of scalar results over HTTP: a scalar-only measurement (a test report's clay BFD
and VC maximum) uploaded, compared over two set-ups (``specs``: one run each) and diagnosed end
to end through worker processes, each scalar reported with its value, model value, residual
and z; the submission's checks (a scalar of a set-up the comparison does not run, candidates by
kind) in process. Short runs (t_end 200 us, mesh_scale 2). SQLite and PostgreSQL."""

from __future__ import annotations

import copy
import json
from typing import Any

import pytest
import sqlalchemy as sa
from svc_helpers import ROOT, auth, wait_for

PAPER_B1 = json.loads((ROOT / "examples" / "paper_b1.json").read_text())
PAPER_FS = json.loads((ROOT / "examples" / "paper_free_standing.json").read_text())
THORAX = copy.deepcopy(PAPER_B1)
THORAX["solver"].update(t_end_us=200, mesh_scale=2)
FREE = copy.deepcopy(PAPER_FS)
FREE["solver"].update(t_end_us=200, mesh_scale=2)


def report(bfd_mm: float, vc_m_s: float) -> str:
    return (
        "name,setup,pointer,channel,statistic,value,unit,sigma,source\n"
        f"clay_bfd,free_standing,/bfd/peak_mm,,,{bfd_mm},mm,0.5,test report T42\n"
        f"vc_max,thorax,/vc_local/vc_max_m_s,,,{vc_m_s},m/s,{0.01 * vc_m_s},test report T42\n"
    )


def upload(client: Any, key: str, text: str) -> str:
    r = client.post(
        "/v1/measurements", files={"scalars": ("t42.csv", text.encode())}, headers=auth(key)
    )
    assert r.status_code == 201, r.text
    return str(r.json()["id"])


def problem(r: Any, status: int) -> dict[str, Any]:
    assert r.status_code == status, r.text
    return r.json()


def wait_done(client: Any, key: str, location: str, timeout: float = 300) -> dict[str, Any]:
    def ended() -> dict[str, Any] | None:
        body = client.get(location, headers=auth(key)).json()
        return body if body["status"] not in ("queued", "running") else None

    return wait_for(ended, timeout, f"{location} to end", every=0.2)


def test_a_scalar_of_a_setup_not_run_and_candidates_by_kind_are_checked(
    client: Any, tenant: tuple[int, str]
) -> None:
    key = tenant[1]
    m = upload(client, key, report(18.0, 6.0))
    # one thorax spec: the clay BFD belongs to the insert alone, which is not run
    body = problem(
        client.post(
            "/v1/comparisons", json={"measurement_id": m, "spec": THORAX}, headers=auth(key)
        ),
        422,
    )
    assert body["errors"][0]["field"] == "spec" and "free_standing" in body["detail"]
    body = problem(
        client.post(
            "/v1/comparisons",
            json={"measurement_id": m, "specs": {"thorax": THORAX}},
            headers=auth(key),
        ),
        422,
    )
    assert body["errors"][0]["field"] == "specs" and "free_standing" in body["detail"]
    both = {"measurement_id": m, "spec": THORAX, "specs": {"thorax": THORAX}}
    assert problem(client.post("/v1/comparisons", json=both, headers=auth(key)), 422)
    specs = {"thorax": THORAX, "free_standing": FREE}
    body = problem(
        client.post(
            "/v1/comparisons",
            json={"measurement_id": m, "specs": specs, "diagnose": True,
                  "candidates": {"kinds": ["sideways"]}},
            headers=auth(key),
        ),
        422,
    )  # fmt: skip
    assert body["errors"][0]["field"].startswith("candidates")
    body = problem(
        client.post(
            "/v1/comparisons",
            json={"measurement_id": m, "specs": specs, "diagnose": True,
                  "candidates": {"names": ["no_such_effect"]}},
            headers=auth(key),
        ),
        422,
    )  # fmt: skip
    assert body["errors"][0]["field"] == "candidates.names[0]"
    r = client.post(
        "/v1/comparisons",
        json={"measurement_id": m, "specs": specs, "diagnose": True,
              "candidates": {"kinds": ["physical"], "names": ["sensor_interface"]}},
        headers=auth(key),
    )  # fmt: skip
    assert r.status_code == 202, r.text
    assert r.json()["options"]["candidates"] == {
        "kinds": ["physical"],
        "names": ["sensor_interface"],
    }


@pytest.mark.slow  # worker processes and real solves
def test_scalar_only_measurement_compared_and_diagnosed_end_to_end(
    client: Any, tenant: tuple[int, str], start_workers: Any, db: Any
) -> None:
    from service.engine.models import Job

    key = tenant[1]
    start_workers(2)
    # the truth: both set-ups with a 3 mm gap behind the insert (the thorax feels it; the
    # insert alone has no body, so its BFD is the model's own)
    truth = {}
    for name, spec in (("thorax", THORAX), ("free_standing", FREE)):
        s = copy.deepcopy(spec)
        s["effects"] = [{"name": "armor_body_gap", "params": {"gap_mm": 3.0}}]
        r = client.post("/v1/jobs", json=s, headers=auth(key))
        done = wait_done(client, key, r.headers["location"])
        assert done["status"] == "succeeded", done
        truth[name] = client.get(f"/v1/jobs/{done['id']}/result", headers=auth(key)).json()
    bfd = truth["free_standing"]["bfd"]["peak_mm"]
    vc = truth["thorax"]["vc_local"]["vc_max_m_s"]
    m = upload(client, key, report(bfd, vc))
    r = client.post(
        "/v1/comparisons",
        json={
            "measurement_id": m,
            "specs": {"thorax": THORAX, "free_standing": FREE},
            "diagnose": True,
            "candidates": ["armor_body_gap", "trauma_pad"],
        },
        headers=auth(key),
    )
    assert r.status_code == 202, r.text
    done = wait_done(client, key, r.headers["location"], timeout=600)
    assert done["status"] == "succeeded", done
    assert done["metrics"] == {} and set(done["setups"]) == {"thorax", "free_standing"}
    by_name = {e["name"]: e for e in done["scalars"]}
    assert set(by_name) == {"clay_bfd", "vc_max"}
    for e in by_name.values():
        assert {"value", "model_value", "residual", "z", "unit", "setup"} <= set(e)
        assert e["residual"] == pytest.approx(e["model_value"] - e["value"])
    assert by_name["clay_bfd"]["z"] == pytest.approx(0.0, abs=1e-6)  # no body: no gap effect
    assert abs(by_name["vc_max"]["z"]) > 0.5  # the gap changes the thorax's VC
    check = done["diagnosis"]
    assert check is not None and "diagnosis_error" not in done, done
    assert {e["effect"] for e in check["ranking"]} == {"armor_body_gap", "trauma_pad"}
    assert all(e["kind"] == "physical" for e in check["ranking"])
    assert check["n_samples"] == 2  # two scalars, no channels
    assert [s["name"] for s in check["baseline"]["scalars"]] == ["clay_bfd", "vc_max"]
    # every diagnosis solve ran for both set-ups, each its own child job
    with db.session() as s:
        children = s.scalars(sa.select(Job).where(Job.parent_id == done["job_id"])).all()
    solves = [c for c in children if "diagnosis_key" in c.payload]
    assert solves and all(c.status == "succeeded" for c in solves)
    setups: dict[str, set[str]] = {}
    for c in solves:
        setups.setdefault(c.payload["diagnosis_key"], set()).add(c.payload["setup"])
    assert all(v == {"thorax", "free_standing"} for v in setups.values()), setups
