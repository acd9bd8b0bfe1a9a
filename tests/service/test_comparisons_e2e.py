"""Comparisons end to end through worker processes (``babt worker``): with a spec (the model run
is a child simulation job and the comparison continues when it is done) and with the job_id of
that run; metrics per channel and per stage window, the failures list, the plot PNG, 409 while
not done, 404 for an unknown channel, and a deterministic failure for a channel the model lacks.
Short runs (t_end 200 us, mesh_scale 2). SQLite and PostgreSQL."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import sqlalchemy as sa
from svc_helpers import ROOT, auth, wait_for

pytestmark = pytest.mark.slow  # worker processes and real solves

PAPER_B1 = json.loads((ROOT / "examples" / "paper_b1.json").read_text())
SHORT = copy.deepcopy(PAPER_B1)
SHORT["solver"].update(t_end_us=200, mesh_scale=2)
PNG = b"\x89PNG\r\n\x1a\n"


def measurement_csv(extra_channel: str | None = None) -> str:
    """A synthetic BFD (two repeats) and lung pressure over 0-200 us at 1 us."""
    t = np.arange(201) * 1e-6
    bfd_mm = 12.0 * np.sin(np.pi * np.clip(t / 300e-6, 0, 1)) ** 2
    p_kpa = 40.0 * np.exp(-(((t - 60e-6) / 20e-6) ** 2))
    cols = ["time_s", "bfd#1 [mm]", "bfd#2 [mm]", "right_lung.pressure [kPa]"]
    if extra_channel:
        cols.append(f"{extra_channel} [mm]")
    lines = ["# sigma bfd 0.05", ",".join(cols)]
    for k in range(t.size):
        cells = [f"{t[k]:.6e}", f"{bfd_mm[k]:.6e}", f"{1.05 * bfd_mm[k]:.6e}", f"{p_kpa[k]:.6e}"]
        if extra_channel:
            cells.append("1.0")
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"


def upload(client: Any, key: str, text: str) -> str:
    r = client.post(
        "/v1/measurements", files={"file": ("test.csv", text.encode())}, headers=auth(key)
    )
    assert r.status_code == 201, r.text
    return r.json()["id"]


def wait_done(client: Any, key: str, location: str, timeout: float = 180) -> dict[str, Any]:
    def ended() -> dict[str, Any] | None:
        body = client.get(location, headers=auth(key)).json()
        return body if body["status"] not in ("queued", "running") else None

    return wait_for(ended, timeout, f"{location} to end", every=0.2)


def post_diagnosis(
    client: Any, key: str, channels: list[dict[str, Any]], job_id: str, candidates: list[str]
) -> str:
    """Upload ``channels`` as a JSON measurement and queue a diagnosing comparison of the run
    ``job_id`` against it; returns the comparison's location."""
    r = client.post("/v1/measurements", json={"channels": channels}, headers=auth(key))
    assert r.status_code == 201, r.text
    r = client.post(
        "/v1/comparisons",
        json={
            "measurement_id": r.json()["id"],
            "job_id": job_id,
            "diagnose": True,
            "candidates": candidates,
        },
        headers=auth(key),
    )
    assert r.status_code == 202, r.text
    return str(r.headers["location"])


def check_report(body: dict[str, Any], channels: list[str]) -> None:
    assert body["status"] == "succeeded", body
    assert list(body["metrics"]) == channels
    for name in channels:
        m = body["metrics"][name]
        for key in ("rmse", "nrmse_pct", "peak_error_pct", "peak_time_error_us", "iso18571"):
            assert key in m, (name, key)
        assert set(m["iso18571"]) >= {"R", "Z", "EP", "EM", "ES", "grade"}
        assert {"I", "II", "III", "IV"} <= set(m["windows"])
        assert m["windows"]["II"]["t_start_us"] == 8.0 and "nrmse_pct" in m["windows"]["II"]
        assert m["nrmse_pct"] > 0
    assert isinstance(body["failures"], list)
    for f in body["failures"]:
        assert {"channel", "t_start_us", "t_end_us", "kind", "size"} <= set(f)
    assert body["diagnosis"] is None


def test_comparison_with_spec_then_with_job_id(
    client: Any, tenant: tuple[int, str], start_workers: Any, tmp_path: Path
) -> None:
    key = tenant[1]
    measurement_id = upload(client, key, measurement_csv())
    r = client.post(
        "/v1/comparisons",
        json={"measurement_id": measurement_id, "spec": SHORT, "diagnose": False},
        headers=auth(key),
    )
    assert r.status_code == 202, r.text
    location = r.headers["location"]
    assert location == f"/v1/comparisons/{r.json()['id']}" and r.json()["status"] == "queued"
    # Not done yet: the plot is a 409 problem.
    plot = client.get(f"{location}/plot.png", params={"channel": "bfd"}, headers=auth(key))
    assert plot.status_code == 409 and plot.json()["type"] == "/problems/result-not-ready"

    start_workers(1)
    body = wait_done(client, key, location)
    check_report(body, ["bfd", "right_lung.pressure"])
    assert body["metrics"]["bfd"]["repeats"] == 2
    assert body["metrics"]["bfd"]["noise"]["source"] == "file"
    # The model ran as a child simulation job of the comparison job.
    model = client.get(f"/v1/jobs/{body['model_job_id']}", headers=auth(key)).json()
    assert model["kind"] == "simulation" and model["status"] == "succeeded"
    assert model["parent_id"] == body["job_id"]
    parent = client.get(f"/v1/jobs/{body['job_id']}", headers=auth(key)).json()
    assert parent["kind"] == "comparison" and parent["status"] == "succeeded"

    png = client.get(f"{location}/plot.png", params={"channel": "bfd"}, headers=auth(key))
    assert png.status_code == 200 and png.headers["content-type"] == "image/png"
    assert png.content.startswith(PNG) and len(png.content) > 5000
    assert client.get(f"{location}/plot.png", headers=auth(key)).content.startswith(PNG)
    missing = client.get(
        f"{location}/plot.png", params={"channel": "heart.pressure"}, headers=auth(key)
    )
    assert missing.status_code == 404 and "heart.pressure" in missing.json()["detail"]

    # The same run again by job_id: no solve, one channel, a user window on top of the stages.
    r = client.post(
        "/v1/comparisons",
        json={
            "measurement_id": measurement_id,
            "job_id": body["model_job_id"],
            "channels": ["bfd"],
            "windows": {"rise": [0, 50]},
        },
        headers=auth(key),
    )
    assert r.status_code == 202, r.text
    again = wait_done(client, key, r.headers["location"], timeout=60)
    check_report(again, ["bfd"])
    assert again["metrics"]["bfd"]["windows"]["rise"]["kind"] == "user"
    assert again["metrics"]["bfd"]["rmse"] == body["metrics"]["bfd"]["rmse"]  # same run
    assert again["model_job_id"] == body["model_job_id"]
    children = client.get("/v1/jobs", params={"limit": 200}, headers=auth(key)).json()["items"]
    assert sum(j["kind"] == "simulation" for j in children) == 1

    # A channel the model does not have is refused at upload (a 422 naming it), so that no
    # comparison of it can be queued only to fail in the worker.
    r = client.post(
        "/v1/measurements",
        files={"file": ("test.csv", measurement_csv(extra_channel="gauge.disp").encode())},
        headers=auth(key),
    )
    assert r.status_code == 422 and "gauge.disp" in r.json()["detail"], r.text


def test_diagnosis_fans_out_as_child_jobs(
    client: Any, tenant: tuple[int, str], start_workers: Any, db: Any
) -> None:
    from service.comparisons import diagnosis

    if diagnosis.module() is None:
        pytest.skip("this build has no solver.validation.diagnosis.diagnose")
    key = tenant[1]
    r = client.post("/v1/jobs", json=SHORT, headers=auth(key))
    start_workers(1)
    run = wait_done(client, key, r.headers["location"])
    assert run["status"] == "succeeded", run
    hist = client.get(
        f"/v1/jobs/{run['id']}/histories", params={"channels": "bfd"}, headers=auth(key)
    ).json()
    bfd = [None if v is None else 1.2 * v for v in hist["channels"]["bfd"]["values"]]
    channel = {"name": "bfd", "unit": "m", "time_s": hist["time_s"], "values": bfd, "sigma": 5e-5}
    location = post_diagnosis(
        client, key, [channel], run["id"], ["armor_body_gap", "sensor_interface"]
    )
    done = wait_done(client, key, location, timeout=300)
    check = done["diagnosis"]
    assert done["status"] == "succeeded" and check is not None, done
    assert "diagnosis_error" not in done
    assert {"significant", "verdict", "ranking", "tie", "separate_with", "unexplained"} <= set(
        check
    )
    assert {e["effect"] for e in check["ranking"]} <= {"armor_body_gap", "sensor_interface"}
    for e in check["ranking"]:
        assert {"effect", "params", "plausible", "error_reduction_pct", "delta_bic"} <= set(e)
    assert done["metrics"]["bfd"]["nrmse_pct"] > 0
    # The solves ran as child simulation jobs of the comparison job, in rounds.
    from service.engine.models import Job

    with db.session() as s:
        children = s.scalars(sa.select(Job).where(Job.parent_id == done["job_id"])).all()
        parent = s.get_one(Job, done["job_id"])
    assert children and all(c.kind == "simulation" for c in children)
    assert all(c.status == "succeeded" and "diagnosis_key" in c.payload for c in children)
    assert parent.step >= 1
