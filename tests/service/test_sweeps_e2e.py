"""Sweeps through worker processes and real solves (short runs: t_end 200 us, mesh_scale 2):
a grid with a duplicated design solved once, a second sweep of the same designs answered from
the tenant's stored results, and a Sobol' sweep on the free-standing insert (a solve of a few
hundredths of a second) with its sensitivity indices. SQLite and PostgreSQL."""

from __future__ import annotations

import copy
from typing import Any

import pytest
import sqlalchemy as sa
from svc_helpers import SHORT_SPEC, auth, wait_for

from service.db import Database
from service.engine.models import Job, Result

pytestmark = pytest.mark.slow  # worker processes and real solves

T1 = "armor.layers[1].thickness_mm"
V = "projectile.velocity_m_s"
ENDED = ("succeeded", "failed", "cancelled")


def finished(client: Any, key: str, sweep_id: str, timeout: float) -> dict[str, Any]:
    def done() -> dict[str, Any] | None:
        body = client.get(f"/v1/sweeps/{sweep_id}", headers=auth(key)).json()
        return body if body["status"] in ENDED else None

    return wait_for(done, timeout, f"sweep {sweep_id} to end", every=0.3)


def child_results(db: Database, job_id: str) -> list[int | None]:
    with db.session() as session:
        return list(
            session.scalars(
                sa.select(Job.result_id).where(Job.parent_id == job_id).order_by(Job.id)
            )
        )


def test_a_grid_sweep_solves_each_distinct_design_once_and_reuses_them(
    client: Any, tenant: tuple[int, str], db: Database, start_workers: Any
) -> None:
    key = tenant[1]
    body = {
        "name": "backing",
        "spec": SHORT_SPEC,
        "axes": [{"path": T1, "values": [12, 14, 12]}, {"path": V, "values": [880, 920]}],
        "design": {"kind": "grid"},
    }
    r = client.post("/v1/sweeps", json=body, headers=auth(key))
    assert r.status_code == 202, r.text
    s = r.json()
    assert s["designs_total"] == 6 and s["solves"] == 4
    start_workers(1, BABT_REUSE_RESULTS="true")
    s = finished(client, key, s["id"], 300)
    assert s["status"] == "succeeded" and s["designs_done"] == 6 and s["progress"] == 1.0, s
    rows = s["rows"]
    assert all(r["status"] == "succeeded" for r in rows), rows
    # designs 0/4 and 1/5 are the same physics: one child job and one result each
    assert rows[0]["job_id"] == rows[4]["job_id"] and rows[1]["job_id"] == rows[5]["job_id"]
    assert rows[0]["outputs"] == rows[4]["outputs"] and rows[1]["outputs"] == rows[5]["outputs"]
    peaks = [r["outputs"]["/bfd/peak_mm"] for r in rows]
    assert all(isinstance(p, float) and p > 0 for p in peaks)
    assert len({peaks[0], peaks[1], peaks[2], peaks[3]}) == 4  # distinct designs differ
    assert all(isinstance(r["outputs"]["/vc_local/vc_max_m_s"], float) for r in rows)
    density = {r["inputs"][T1]: r["outputs"]["/armor/areal_density_kg_m2"] for r in rows}
    assert density[12.0] == pytest.approx(32.15 + 11.64)
    assert density[14.0] == pytest.approx(32.15 + 0.014 * 970.0)
    # 880 and 920 m/s on a 12 or 14 mm backing: inside the calibrated envelope
    assert all(r["outputs"]["/envelope/extrapolated"] is False for r in rows)
    first = child_results(db, s["job_id"])
    assert len(first) == 4 and len(set(first)) == 4
    with db.session() as session:
        n_results = session.scalar(sa.select(sa.func.count()).select_from(Result))
    # the same designs again: every child answered by the stored result, nothing solved anew
    r = client.post("/v1/sweeps", json={**body, "name": "again"}, headers=auth(key))
    again = finished(client, key, r.json()["id"], 120)
    assert again["status"] == "succeeded"
    assert child_results(db, again["job_id"]) == first
    assert [r["outputs"] for r in again["rows"]] == [r["outputs"] for r in rows]
    with db.session() as session:
        # one more result: the second sweep's own table (its job's result), no solve
        assert session.scalar(sa.select(sa.func.count()).select_from(Result)) == n_results + 1
    csv_text = client.get(f"/v1/sweeps/{s['id']}?format=csv", headers=auth(key)).text
    assert csv_text.splitlines()[0].startswith(f"design,{T1},{V},/bfd/peak_mm")
    assert len(csv_text.splitlines()) == 7


def test_a_sobol_sweep_and_its_sensitivity_indices(
    client: Any, tenant: tuple[int, str], start_workers: Any
) -> None:
    key = tenant[1]
    spec = copy.deepcopy(SHORT_SPEC)
    spec["impact_site"] = {"preset": "free_standing_frame"}
    body = {
        "spec": spec,
        "axes": [
            {"path": T1, "range": {"min": 12, "max": 16}},
            {"path": V, "distribution": {"kind": "uniform", "low": 880, "high": 940}},
        ],
        "design": {"kind": "sobol", "n": 8, "seed": 5},
        "outputs": ["/bfd/peak_mm", "/armor/areal_density_kg_m2", "/envelope/extrapolated"],
    }
    r = client.post("/v1/sweeps", json=body, headers=auth(key))
    assert r.status_code == 202, r.text
    s = r.json()
    assert s["designs_total"] == 32 and s["solves"] == 32
    start_workers(1)
    s = finished(client, key, s["id"], 300)
    assert s["status"] == "succeeded" and s["designs_failed"] == 0, s
    r = client.get(f"/v1/sweeps/{s['id']}/sensitivity", params={"output": "/bfd/peak_mm"},
                   headers=auth(key))  # fmt: skip
    assert r.status_code == 200, r.text
    bfd = r.json()["indices"]
    for name in (T1, V):
        for k in ("S1", "S1_conf", "ST", "ST_conf"):
            assert isinstance(bfd[name][k], float), bfd
    # the areal density depends on the backing alone: the velocity's indices are exactly 0
    r = client.get(
        f"/v1/sweeps/{s['id']}/sensitivity",
        params={"output": "/armor/areal_density_kg_m2"},
        headers=auth(key),
    )
    density = r.json()["indices"]
    assert density[V]["S1"] == pytest.approx(0.0, abs=1e-9)
    assert density[V]["ST"] == pytest.approx(0.0, abs=1e-9)
    assert density[T1]["ST"] == pytest.approx(1.0, abs=0.35)
    front = client.get(
        f"/v1/sweeps/{s['id']}/pareto",
        params={"objectives": "/armor/areal_density_kg_m2,/bfd/peak_mm"},
        headers=auth(key),
    ).json()
    assert front["designs_considered"] == 32 and 1 <= len(front["front"]) < 32
    png = client.get(f"/v1/sweeps/{s['id']}/plots/pareto.png", headers=auth(key))
    assert png.status_code == 200 and png.content.startswith(b"\x89PNG")
