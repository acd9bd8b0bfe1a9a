"""A shot sequence compared and diagnosed as a whole through the service: the measurement names
its channels ``shot<k>.<channel>`` (one column per shot, as the solver's sequence diagnosis
does), the comparison reads every shot of the model run, the diagnosis's child solves are read
shot by shot and merged the same way, and the plot of a later shot's channel is served.
Short runs (two shots, t_end 200 us, mesh_scale 2). SQLite and PostgreSQL."""

from __future__ import annotations

import copy
from typing import Any

import pytest
from svc_helpers import auth
from test_comparisons_e2e import PAPER_B1, PNG, post_diagnosis, wait_done

pytestmark = pytest.mark.slow  # worker processes and real solves

SEQUENCE = copy.deepcopy(PAPER_B1)
SEQUENCE["solver"].update(t_end_us=200, mesh_scale=2)
SEQUENCE["shots"] = [
    {"velocity_m_s": PAPER_B1["projectile"]["velocity_m_s"], "offset_x_mm": 0, "offset_y_mm": y}
    for y in (0, 30)
]


def test_sequence_comparison_and_diagnosis(
    client: Any, tenant: tuple[int, str], start_workers: Any
) -> None:
    key = tenant[1]
    r = client.post("/v1/jobs", json=SEQUENCE, headers=auth(key))
    assert r.status_code == 202, r.text
    start_workers(1)
    run = wait_done(client, key, r.headers["location"])
    assert run["status"] == "succeeded", run
    channels = []
    for shot, scale in ((1, 1.0), (2, 1.15)):  # shot 2 measured 15 % deeper than modelled
        hist = client.get(
            f"/v1/jobs/{run['id']}/histories",
            params={"channels": "bfd", "shot": shot},
            headers=auth(key),
        ).json()
        values = [None if v is None else scale * v for v in hist["channels"]["bfd"]["values"]]
        channels.append(
            {"name": f"shot{shot}.bfd", "unit": "m", "time_s": hist["time_s"], "values": values,
             "sigma": 5e-5}
        )  # fmt: skip
    location = post_diagnosis(client, key, channels, run["id"], ["armor_body_gap", "compaction"])
    done = wait_done(client, key, location, timeout=300)
    assert done["status"] == "succeeded", done
    assert done["shots"] == 2 and list(done["metrics"]) == ["shot1.bfd", "shot2.bfd"]
    # shot 1 is the model itself; shot 2 is off by the 15 %
    assert done["metrics"]["shot1.bfd"]["nrmse_pct"] < 1e-6
    assert done["metrics"]["shot2.bfd"]["nrmse_pct"] > 5.0
    report = done["diagnosis"]
    assert report is not None and "diagnosis_error" not in done, done
    assert report["shots"] == 2
    assert {e["effect"] for e in report["ranking"]} <= {"armor_body_gap", "compaction"}
    png = client.get(f"{location}/plot.png", params={"channel": "shot2.bfd"}, headers=auth(key))
    assert png.status_code == 200 and png.content.startswith(PNG)
