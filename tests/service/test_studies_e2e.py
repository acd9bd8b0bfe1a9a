"""A study through worker processes: revision 0 (the spec as given) and a Q1/Q2 revision (the
paper's own variant) are run and scored; the error history has two rows, per channel NRMSE and
ISO/TS 18571 R, and its plot is a PNG. Short runs (t_end 200 us, mesh_scale 2). SQLite and
PostgreSQL."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest
from svc_helpers import ROOT, auth, wait_for

pytestmark = pytest.mark.slow  # worker processes and real solves

SHORT = json.loads((ROOT / "examples" / "paper_b1.json").read_text())
SHORT["solver"].update(t_end_us=200, mesh_scale=2)
PNG = b"\x89PNG\r\n\x1a\n"


def measurement_csv() -> str:
    t = np.arange(201) * 1e-6
    bfd_mm = 12.0 * np.sin(np.pi * np.clip(t / 300e-6, 0, 1)) ** 2
    p_kpa = 40.0 * np.exp(-(((t - 60e-6) / 20e-6) ** 2))
    rows = [f"{a:.6e},{b:.6e},{c:.6e}" for a, b, c in zip(t, bfd_mm, p_kpa, strict=True)]
    return "\n".join(["time_s,bfd [mm],right_lung.pressure [kPa]", *rows]) + "\n"


def test_a_study_with_two_revisions(
    client: Any, tenant: tuple[int, str], start_workers: Any
) -> None:
    key = tenant[1]
    r = client.post(
        "/v1/measurements", files={"file": ("b1.csv", measurement_csv())}, headers=auth(key)
    )
    assert r.status_code == 201, r.text
    r = client.post(
        "/v1/studies", json={"measurement_id": r.json()["id"], "spec": SHORT}, headers=auth(key)
    )
    assert r.status_code == 201, r.text
    location = r.headers["location"]
    r = client.post(
        f"{location}/revisions",
        json={"spec_patch": {"solver": {"q1": 0.5, "q2": 0.0}}, "note": "Q1 0.5, Q2 0"},
        headers=auth(key),
    )
    assert r.status_code == 202, r.text
    start_workers(1)

    def scored() -> dict[str, Any] | None:
        body = client.get(location, headers=auth(key)).json()
        statuses = [rev["status"] for rev in body["revisions"]]
        return body if all(s not in ("queued", "running") for s in statuses) else None

    study = wait_for(scored, 240, "both revisions to be scored", every=0.3)
    revs = study["revisions"]
    assert [rev["n"] for rev in revs] == [0, 1]
    assert [rev["status"] for rev in revs] == ["succeeded", "succeeded"], revs
    assert revs[1]["note"] == "Q1 0.5, Q2 0" and revs[0]["effects"] == []
    for rev in revs:
        assert set(rev["metrics"]) == {"bfd", "right_lung.pressure"}
        for ch in ("bfd", "right_lung.pressure"):
            assert rev["score"]["nrmse_pct"][ch] == rev["metrics"][ch]["nrmse_pct"] > 0
            assert rev["score"]["iso18571"][ch] == rev["metrics"][ch]["iso18571"]["R"]
            assert 0.0 <= rev["score"]["iso18571"][ch] <= 1.0
    history = study["error_history"]
    assert [row["n"] for row in history["rows"]] == [0, 1]
    assert history["channels"] == ["bfd", "right_lung.pressure"]
    assert history["rows"][1]["nrmse_pct"] == revs[1]["score"]["nrmse_pct"]
    # Different viscosity, different model: the two rows are not copies of each other.
    assert history["rows"][0]["nrmse_pct"] != history["rows"][1]["nrmse_pct"]
    png = client.get(f"{location}/error-history.png", headers=auth(key))
    assert png.status_code == 200 and png.headers["content-type"] == "image/png"
    assert png.content.startswith(PNG) and len(png.content) > 5000
