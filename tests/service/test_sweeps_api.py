"""/v1/sweeps without worker processes: validation 422s (nothing stored), design generation
(grid size and order, Latin hypercube strata, SALib's Saltelli sample, seeds), shared solves
for identical designs, the table as JSON and CSV, the Pareto set against a brute-force check,
Sobol' indices of a known function, cancel, delete and tenant isolation.

The sweep's job runs in this process (``Worker.run_once``) with the ``simulation`` kind
replaced by a hand-made function of the design's spec, so every output is known exactly.
"""

from __future__ import annotations

import csv
import io
import itertools
import math
import secrets
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from svc_helpers import SHORT_SPEC, auth, problem

from service.db import Database
from service.engine import kinds
from service.engine.worker import Worker
from service.settings import Settings
from service.sweeps import designs, pareto
from service.tenants.service import create_api_key

T1 = "armor.layers[1].thickness_mm"
T0 = "armor.layers[0].thickness_mm"
V = "projectile.velocity_m_s"
FAIL_VELOCITY = 777.0  # the fake solver fails a design at this velocity


def _layer(spec: dict[str, Any], i: int) -> float:
    layers = (spec.get("armor") or {}).get("layers")
    return float(layers[i]["thickness_mm"]) if layers else (10.0, 12.0)[i]


def fake_outputs(spec: dict[str, Any]) -> dict[str, Any]:
    """The hand-made result of a design: BFD falls with the backing, rises with speed."""
    v = float(spec["projectile"]["velocity_m_s"])
    t0, t1 = _layer(spec, 0), _layer(spec, 1)
    return {
        "bfd": {"peak_mm": 40.0 * (v / 872.1) ** 2 * 12.0 / t1 - 0.5 * t0},
        "vc_local": {"vc_max_m_s": v / 100.0, "risk": {"p_ais4_plus": min(1.0, v / 2000.0)}},
        "attenuation": {"heart_stress_attenuation_pct": 50.0 + t1},
    }


def fake_simulation(ctx: kinds.JobContext) -> kinds.Outcome:
    spec = ctx.payload["spec"]
    if float(spec["projectile"]["velocity_m_s"]) == FAIL_VELOCITY:
        raise kinds.PermanentFailure("test_failure", "this velocity fails")
    return kinds.Succeeded(summary=fake_outputs(spec))


@pytest.fixture
def fake_solver() -> Iterator[None]:
    import service.engine.simulation
    import service.sweeps.kind  # noqa: F401  (registers the sweep kind in this process)

    real = kinds.get("simulation").handler
    kinds.register("simulation", fake_simulation)
    yield
    kinds.register("simulation", real)
    assert kinds.get("simulation").handler is service.engine.simulation.run


def run_jobs(settings: Settings, db: Database) -> int:
    """Run queued jobs in this process until none is left; the number of runs."""
    w = Worker(settings, db)
    n = 0
    while w.run_once():
        n += 1
    return n


def sweep_body(axes: list[dict[str, Any]], design: dict[str, Any], **extra: Any) -> dict:
    return {"spec": SHORT_SPEC, "axes": axes, "design": design, **extra}


def post(client: Any, key: str, body: dict[str, Any], status: int = 202) -> dict[str, Any]:
    r = client.post("/v1/sweeps", json=body, headers=auth(key))
    assert r.status_code == status, r.text
    return r.json()


GRID = sweep_body(
    [{"path": T1, "range": {"min": 8, "max": 20, "count": 4}}, {"path": V, "values": [800, 900]}],
    {"kind": "grid"},
)


def test_a_grid_is_every_combination_first_axis_slowest(client: Any, tenant: Any) -> None:
    s = post(client, tenant[1], GRID)
    assert s["status"] == "queued" and s["designs_total"] == 8 == len(s["rows"])
    assert s["solves"] == 8 and s["progress"] == 0.0 and s["designs_done"] == 0
    expected = list(itertools.product([8.0, 12.0, 16.0, 20.0], [800.0, 900.0]))
    assert [(r["inputs"][T1], r["inputs"][V]) for r in s["rows"]] == expected
    assert [r["design"] for r in s["rows"]] == list(range(8))
    assert s["columns"][:3] == ["design", T1, V] and "/armor/areal_density_kg_m2" in s["columns"]
    assert all(r["status"] == "queued" and r["job_id"] is None for r in s["rows"])


def test_identical_designs_share_one_solve(
    client: Any, tenant: Any, settings: Settings, db: Database, fake_solver: None
) -> None:
    # 12 mm is the preset's backing: designs 0, 1 and 3 are the same physics as each other
    body = sweep_body([{"path": T1, "values": [12, 12.0, 14, 12]}], {"kind": "grid"})
    s = post(client, tenant[1], body)
    assert s["designs_total"] == 4 and s["solves"] == 2
    run_jobs(settings, db)
    jobs = client.get("/v1/jobs?limit=50", headers=auth(tenant[1])).json()["items"]
    assert sorted(j["kind"] for j in jobs) == ["simulation", "simulation", "sweep"]
    s = client.get(f"/v1/sweeps/{s['id']}", headers=auth(tenant[1])).json()
    assert s["status"] == "succeeded" and s["progress"] == 1.0 and s["designs_done"] == 4
    ids = [r["job_id"] for r in s["rows"]]
    assert ids[0] == ids[1] == ids[3] != ids[2]
    peaks = [r["outputs"]["/bfd/peak_mm"] for r in s["rows"]]
    assert peaks[0] == peaks[1] == peaks[3] == pytest.approx(40.0 - 5.0)
    assert peaks[2] == pytest.approx(40.0 * 12 / 14 - 5.0)


def test_latin_hypercube_strata_bounds_and_seed(client: Any, tenant: Any) -> None:
    axes = [
        {"path": T1, "range": {"min": 8, "max": 20}},
        {"path": V, "distribution": {"kind": "uniform", "low": 800, "high": 950}},
        {"path": T0, "values": [8, 10, 12, 14]},
    ]
    n = 16
    a = post(client, tenant[1], sweep_body(axes, {"kind": "latin_hypercube", "n": n, "seed": 7}))
    b = post(client, tenant[1], sweep_body(axes, {"kind": "latin_hypercube", "n": n, "seed": 7}))
    c = post(client, tenant[1], sweep_body(axes, {"kind": "latin_hypercube", "n": n, "seed": 8}))
    inputs = [r["inputs"] for r in a["rows"]]
    assert inputs == [r["inputs"] for r in b["rows"]]  # the same seed: the same designs
    assert inputs != [r["inputs"] for r in c["rows"]]
    t1 = np.array([i[T1] for i in inputs])
    v = np.array([i[V] for i in inputs])
    assert np.all((8 <= t1) & (t1 <= 20)) and np.all((800 <= v) & (v <= 950))
    # a Latin hypercube: each of the n equal strata of every axis holds exactly one design
    for x, lo, hi in ((t1, 8, 20), (v, 800, 950)):
        strata = np.floor((x - lo) / (hi - lo) * n).astype(int)
        assert sorted(strata) == list(range(n))
    assert sorted(i[T0] for i in inputs) == [8.0] * 4 + [10.0] * 4 + [12.0] * 4 + [14.0] * 4


def test_sobol_is_saltellis_sample_mapped_on_the_axes(client: Any, tenant: Any) -> None:
    from SALib.sample import sobol as saltelli

    axes = [
        {"path": T1, "range": {"min": 8, "max": 20}},
        {"path": V, "range": {"min": 800, "max": 900}},
    ]
    s = post(client, tenant[1], sweep_body(axes, {"kind": "sobol", "n": 8, "seed": 3}))
    assert s["designs_total"] == 8 * (2 + 2)
    expected = saltelli.sample(
        {"num_vars": 2, "names": [T1, V], "bounds": [[8, 20], [800, 900]]},
        8,
        calc_second_order=False,
        scramble=True,
        seed=3,
    )
    got = np.array([[r["inputs"][T1], r["inputs"][V]] for r in s["rows"]])
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    again = post(client, tenant[1], sweep_body(axes, {"kind": "sobol", "n": 8, "seed": 3}))
    assert [r["inputs"] for r in again["rows"]] == [r["inputs"] for r in s["rows"]]


def test_distributions_map_through_their_inverse_cdf() -> None:
    from scipy.stats import norm

    u = np.array([0.1, 0.5, 0.975])
    normal = {"distribution": {"kind": "normal", "mean": 870.0, "sd": 10.0}}
    np.testing.assert_allclose(designs.map_unit(normal, u), 870.0 + 10.0 * norm.ppf(u))
    logn = {"distribution": {"kind": "lognormal", "mu": math.log(12.0), "sigma": 0.1}}
    np.testing.assert_allclose(designs.map_unit(logn, u)[1], 12.0)
    assert designs.map_unit({"values": ["a", "b", "c"]}, np.array([0.0, 0.34, 0.999])) == [
        "a",
        "b",
        "c",
    ]


BAD = [
    ({"axes": [{"path": "armor.layer[1].thickness_mm", "values": [1]}]}, "axes[0].path", "layer"),
    ({"axes": [{"path": "armor.layers[5].thickness_mm", "values": [10]}]}, "axes[0].path", "5"),
    ({"axes": [{"path": "armor.layers", "values": [1]}]}, "axes[0].path", "list"),
    ({"axes": [{"path": "armor", "values": [1]}]}, "axes[0].path", "whole object"),
    ({"axes": [{"path": "name", "values": ["x"]}]}, "axes[0].path", "not an axis"),
    ({"axes": [{"path": "projectile.velocity_m_s.x", "values": [1]}]}, "axes[0].path", "value"),
    ({"axes": [{"path": "armor.layers[0].material", "range": {"min": 1, "max": 2, "count": 2}}]},
     "axes[0]", "text field"),
    ({"axes": [{"path": V, "values": [800]}, {"path": V, "values": [900]}]}, "axes[1].path",
     "twice"),
    ({"axes": [{"path": V, "values": [800], "range": {"min": 1, "max": 2, "count": 2}}]}, "axes[0]",
     "exactly one"),
    ({"axes": [{"path": V, "range": {"min": 900, "max": 800, "count": 2}}]}, "axes[0].range",
     "above"),
    ({"axes": [{"path": V, "distribution": {"kind": "normal", "mean": 870, "sd": 10}}]},
     "axes[0].distribution", "sampled design"),
    ({"axes": [{"path": V, "range": {"min": 800, "max": 900}}]}, "axes[0].range.count", "count"),
    ({"axes": [{"path": V, "range": {"min": 800, "max": 900, "count": 2}}],
      "design": {"kind": "grid", "n": 4}}, "design.n", "leave n out"),
    ({"axes": [{"path": V, "range": {"min": 800, "max": 900, "count": 100}},
               {"path": T1, "range": {"min": 8, "max": 20, "count": 100}}]}, "design", "at most"),
    ({"design": {"kind": "sobol", "n": 12}}, "design.n", "power of 2"),
    ({"design": {"kind": "latin_hypercube"}}, "design.n", "needs n"),
    ({"outputs": ["/bfd/peak_mm", "bfd/peak_mm"]}, "outputs[1]", "JSON pointer"),
    ({"outputs": ["/nope/x"]}, "outputs[0]", "names no part"),
    ({"axes": [{"path": V, "values": [800, 2500]}]}, "axes[0]", "design 1"),
    ({"axes": [{"path": T1, "values": ["thick"]}]}, "axes[0].values[0]", "number field"),
    ({"effects": [{"name": "no_such_effect"}]}, "effects[0]", "unknown"),
]  # fmt: skip


@pytest.mark.parametrize(("change", "field", "words"), BAD)
def test_a_bad_sweep_is_a_422_naming_the_field_and_stores_nothing(
    client: Any, tenant: Any, change: dict[str, Any], field: str, words: str
) -> None:
    base = sweep_body(
        [{"path": V, "range": {"min": 800, "max": 900, "count": 3}}], {"kind": "grid"}
    )
    body = {**base, **change}
    p = problem(client.post("/v1/sweeps", json=body, headers=auth(tenant[1])), 422)
    assert [e["field"] for e in p["errors"]][:1] == [field], p
    assert words in p["errors"][0]["message"], p
    h = auth(tenant[1])
    assert client.get("/v1/sweeps", headers=h).json()["items"] == []
    assert client.get("/v1/jobs", headers=h).json()["items"] == []


def test_a_design_out_of_range_names_the_axis_the_design_and_its_values(
    client: Any, tenant: Any
) -> None:
    body = sweep_body(
        [{"path": V, "values": [800, 900]}, {"path": T1, "values": [12, 150]}], {"kind": "grid"}
    )
    p = problem(client.post("/v1/sweeps", json=body, headers=auth(tenant[1])), 422)
    assert p["errors"][0]["field"] == "axes[1]" and p["design"] == 1
    assert f"design 1 ({V} = 800.0, {T1} = 150.0)" in p["detail"]
    assert "less than or equal to 100" in p["detail"]


def front_brute_force(points: list[tuple[float, ...]]) -> set[int]:
    """Indices no other point dominates, by the definition, in plain Python."""
    out = set()
    for i, p in enumerate(points):
        dominated = False
        for j, q in enumerate(points):
            if j != i and all(a <= b for a, b in zip(q, p, strict=True)) and q != p:
                dominated = True
                break
        if not dominated:
            out.add(i)
    return out


def test_non_dominated_on_a_hand_made_table_and_random_ones() -> None:
    table = [(1.0, 5.0), (2.0, 3.0), (3.0, 4.0), (4.0, 1.0), (2.0, 3.0), (5.0, 5.0)]
    assert list(pareto.non_dominated(np.array(table))) == [0, 1, 3, 4]
    rng = np.random.default_rng(1)
    for m in (1, 2, 3, 4):
        pts = rng.integers(0, 6, size=(40, m)).astype(float)  # many ties
        expected = front_brute_force([tuple(p) for p in pts])
        assert set(pareto.non_dominated(pts).tolist()) == expected
    assert pareto.parse_objectives("/a, max:/b,min:/c") == [("/a", "min"), ("/b", "max"),
                                                            ("/c", "min")]  # fmt: skip


def test_pareto_route_matches_a_brute_force_on_the_table(
    client: Any, tenant: Any, settings: Settings, db: Database, fake_solver: None
) -> None:
    h = auth(tenant[1])
    body = sweep_body(
        [
            {"path": T1, "values": [8, 10, 12, 14, 16]},
            {"path": T0, "values": [8, 10, 12]},
            {"path": V, "values": [900, FAIL_VELOCITY]},
        ],
        {"kind": "grid"},
    )
    s = post(client, tenant[1], body)
    problem(client.get(f"/v1/sweeps/{s['id']}/pareto", headers=h), 409)  # nothing solved yet
    run_jobs(settings, db)
    s = client.get(f"/v1/sweeps/{s['id']}", headers=h).json()
    assert s["designs_failed"] == 15 and s["designs_done"] == 30 and s["status"] == "succeeded"
    failed = [r for r in s["rows"] if r["status"] == "failed"]
    assert all(r["outputs"]["/bfd/peak_mm"] is None for r in failed)
    assert failed[0]["error"]["reason"] == "test_failure"
    objectives = [
        "/armor/areal_density_kg_m2",
        "/bfd/peak_mm",
        "/attenuation/heart_stress_attenuation_pct",
    ]
    q = f"{objectives[0]},{objectives[1]},max:{objectives[2]}"
    r = client.get(f"/v1/sweeps/{s['id']}/pareto", params={"objectives": q}, headers=h)
    assert r.status_code == 200, r.text
    got = r.json()
    assert got["objectives"][2] == {"pointer": objectives[2], "sense": "max"}
    ok = [row for row in s["rows"] if row["status"] == "succeeded"]
    assert got["designs_considered"] == len(ok) == 15
    points = [(o["/armor/areal_density_kg_m2"], o["/bfd/peak_mm"], -o[objectives[2]])
              for o in (row["outputs"] for row in ok)]  # fmt: skip
    expected = {ok[i]["design"] for i in front_brute_force(points)}
    assert {row["design"] for row in got["front"]} == expected
    assert 1 < len(expected) < 15  # a real trade-off: neither everything nor one design
    # areal density from the presets: 3215 kg/m3 SiC and 970 kg/m3 UHMWPE
    row = next(r for r in ok if r["inputs"][T0] == 10 and r["inputs"][T1] == 12)
    assert row["outputs"]["/armor/areal_density_kg_m2"] == pytest.approx(32.15 + 11.64)
    assert row["outputs"]["/envelope/extrapolated"] is False
    far = next(r for r in ok if r["inputs"][T0] == 8)
    assert far["outputs"]["/envelope/extrapolated"] is True
    # an axis as an objective; an unknown objective is a 422 naming objectives
    r = client.get(f"/v1/sweeps/{s['id']}/pareto", params={"objectives": f"{T1},/bfd/peak_mm"},
                   headers=h)  # fmt: skip
    assert r.status_code == 200 and r.json()["front"]
    p = problem(client.get(f"/v1/sweeps/{s['id']}/pareto", params={"objectives": "/bfd/x"},
                           headers=h), 422)  # fmt: skip
    assert p["errors"][0]["field"] == "objectives"
    for plot in ("scatter.png", "pareto.png"):
        r = client.get(f"/v1/sweeps/{s['id']}/plots/{plot}", params={"objectives": q} if plot ==
                       "pareto.png" else {}, headers=h)  # fmt: skip
        assert r.status_code == 200 and r.headers["content-type"] == "image/png", r.text
        assert r.content.startswith(b"\x89PNG\r\n\x1a\n") and len(r.content) > 5000


def test_the_csv_table(
    client: Any, tenant: Any, settings: Settings, db: Database, fake_solver: None
) -> None:
    h = auth(tenant[1])
    body = sweep_body(
        [{"path": T1, "values": [10, 14]}, {"path": V, "values": [900, FAIL_VELOCITY]}],
        {"kind": "grid"},
        outputs=["/bfd/peak_mm", "/envelope/extrapolated", "/vc_local/risk/p_ais4_plus"],
    )
    s = post(client, tenant[1], body)
    run_jobs(settings, db)
    r = client.get(f"/v1/sweeps/{s['id']}?format=csv", headers=h)
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    rows = list(csv.reader(io.StringIO(r.text)))
    assert rows[0] == ["design", T1, V, "/bfd/peak_mm", "/envelope/extrapolated",
                       "/vc_local/risk/p_ais4_plus", "status"]  # fmt: skip
    assert len(rows) == 5 and [row[0] for row in rows[1:]] == ["0", "1", "2", "3"]
    table = client.get(f"/v1/sweeps/{s['id']}", headers=h).json()["rows"]
    for row, t in zip(rows[1:], table, strict=True):
        assert float(row[1]) == t["inputs"][T1] and float(row[2]) == t["inputs"][V]
        assert row[6] == t["status"]
        if t["status"] == "succeeded":
            assert float(row[3]) == t["outputs"]["/bfd/peak_mm"]  # repr round-trips exactly
            assert row[4] == ("true" if t["outputs"]["/envelope/extrapolated"] else "false")
        else:
            assert row[3] == "" and row[5] == ""  # no result: empty cells
    assert [row[6] for row in rows[1:]] == ["succeeded", "failed", "succeeded", "failed"]
    # the calibrated backing is 12 to 16 mm: 10 mm is an extrapolation, 14 mm is not
    assert rows[1][4] == "true" and rows[3][4] == "false"
    r = client.get(f"/v1/sweeps/{s['id']}?format=xml", headers=h)
    assert problem(r, 406)["errors"][0]["field"] == "format"


def test_sobol_indices_of_a_known_function(
    client: Any, tenant: Any, settings: Settings, db: Database, fake_solver: None
) -> None:
    """vc_max = v / 100 and heart attenuation = 50 + t1 depend on one axis each: that axis's
    first and total indices are 1, the other's 0, within the bootstrap intervals."""
    h = auth(tenant[1])
    axes = [
        {"path": T1, "range": {"min": 8, "max": 20}},
        {"path": V, "range": {"min": 800, "max": 900}},
    ]
    s = post(client, tenant[1], sweep_body(axes, {"kind": "sobol", "n": 32, "seed": 2}))
    p = problem(client.get(f"/v1/sweeps/{s['id']}/sensitivity",
                           params={"output": "/vc_local/vc_max_m_s"}, headers=h), 409)  # fmt: skip
    assert p["type"] == "/problems/result-not-ready"
    run_jobs(settings, db)
    r = client.get(
        f"/v1/sweeps/{s['id']}/sensitivity", params={"output": "/vc_local/vc_max_m_s"}, headers=h
    )
    assert r.status_code == 200, r.text
    out = r.json()
    assert out["n_base"] == 32 and out["conf_level"] == 0.95 and set(out["indices"]) == {T1, V}
    iv, it = out["indices"][V], out["indices"][T1]
    assert iv["S1"] == pytest.approx(1.0, abs=0.15) and iv["ST"] == pytest.approx(1.0, abs=0.15)
    # the estimator's rows that change only t1 leave the output as it was: exactly 0
    assert it["S1"] == pytest.approx(0.0, abs=1e-9) and it["ST"] == pytest.approx(0.0, abs=1e-9)
    assert iv["S1_conf"] is not None and 0 < iv["S1_conf"] < 0.5
    heart = "/attenuation/heart_stress_attenuation_pct"
    r = client.get(f"/v1/sweeps/{s['id']}/sensitivity", params={"output": heart}, headers=h)
    assert r.json()["indices"][T1]["ST"] == pytest.approx(1.0, abs=0.15)
    p = problem(client.get(f"/v1/sweeps/{s['id']}/sensitivity", params={"output": "/bfd/x"},
                           headers=h), 422)  # fmt: skip
    assert p["errors"][0]["field"] == "output"
    grid = post(client, tenant[1], GRID)
    p = problem(client.get(f"/v1/sweeps/{grid['id']}/sensitivity",
                           params={"output": "/bfd/peak_mm"}, headers=h), 409)  # fmt: skip
    assert p["type"] == "/problems/not-a-sobol-design"


def test_sensitivity_needs_every_design(
    client: Any, tenant: Any, settings: Settings, db: Database, fake_solver: None
) -> None:
    h = auth(tenant[1])
    axes = [
        {"path": V, "values": [900, FAIL_VELOCITY]},
        {"path": T1, "range": {"min": 8, "max": 20}},
    ]
    s = post(client, tenant[1], sweep_body(axes, {"kind": "sobol", "n": 4}))
    run_jobs(settings, db)
    p = problem(client.get(f"/v1/sweeps/{s['id']}/sensitivity",
                           params={"output": "/bfd/peak_mm"}, headers=h), 409)  # fmt: skip
    assert p["type"] == "/problems/incomplete-design" and p["designs"]


def test_cancel_cancels_the_children_and_delete_removes_the_sweep(
    client: Any, tenant: Any, settings: Settings, db: Database, fake_solver: None
) -> None:
    h = auth(tenant[1])
    s = post(client, tenant[1], GRID)
    w = Worker(settings, db)
    assert w.run_once()  # the sweep's job spawns its 8 children
    s = client.get(f"/v1/sweeps/{s['id']}", headers=h).json()
    assert s["status"] == "running" and all(r["job_id"] for r in s["rows"])
    assert w.run_once()  # one design solved
    r = client.post(f"/v1/sweeps/{s['id']}/cancel", json={}, headers=h)
    assert r.status_code == 200, r.text
    c = r.json()
    assert c["status"] == "cancelled" and c["designs_done"] == 8 and c["progress"] == 1.0
    assert sorted(row["status"] for row in c["rows"]) == ["cancelled"] * 7 + ["succeeded"]
    assert not w.run_once()  # nothing left to run
    jobs = {j["id"]: j for j in client.get("/v1/jobs?limit=50", headers=h).json()["items"]}
    assert jobs[s["job_id"]]["status"] == "cancelled"
    assert client.post(f"/v1/sweeps/{s['id']}/cancel", json={}, headers=h).json()["status"] == (
        "cancelled"
    )
    (item,) = client.get("/v1/sweeps", headers=h).json()["items"]
    assert (item["status"], item["designs_done"], item["designs_failed"]) == ("cancelled", 8, 0)
    assert client.delete(f"/v1/sweeps/{s['id']}", headers=h).status_code == 204
    problem(client.get(f"/v1/sweeps/{s['id']}", headers=h), 404)
    problem(client.delete(f"/v1/sweeps/{s['id']}", headers=h), 404)
    assert client.get(f"/v1/jobs/{s['job_id']}", headers=h).status_code == 200  # jobs stay


def test_a_tenant_sees_only_its_own_sweeps(client: Any, tenant: Any, db: Database) -> None:
    with db.session(write=True) as session:
        _, other = create_api_key(session, tenant_name=f"o-{secrets.token_hex(3)}")
    s = post(client, tenant[1], GRID)
    h = auth(other)
    for path in ("", "?format=csv", "/pareto", "/sensitivity?output=/bfd/peak_mm",
                 "/plots/scatter.png", "/plots/pareto.png"):  # fmt: skip
        problem(client.get(f"/v1/sweeps/{s['id']}{path}", headers=h), 404)
    problem(client.post(f"/v1/sweeps/{s['id']}/cancel", json={}, headers=h), 404)
    problem(client.delete(f"/v1/sweeps/{s['id']}", headers=h), 404)
    assert client.get("/v1/sweeps", headers=h).json()["items"] == []
    mine = client.get("/v1/sweeps", headers=auth(tenant[1])).json()["items"]
    assert [i["id"] for i in mine] == [s["id"]] and "rows" not in mine[0]
    assert client.get(f"/v1/sweeps/{s['id']}", headers=auth(tenant[1])).json()["status"] == "queued"


def test_list_pages_and_the_idempotency_key(client: Any, tenant: Any) -> None:
    h = auth(tenant[1])
    first = client.post("/v1/sweeps", json=GRID, headers={**h, "Idempotency-Key": "k1"})
    again = client.post("/v1/sweeps", json=GRID, headers={**h, "Idempotency-Key": "k1"})
    assert first.status_code == again.status_code == 202
    assert first.json()["id"] == again.json()["id"]
    assert again.headers["location"] == f"/v1/sweeps/{first.json()['id']}"
    other = {**GRID, "name": "other"}
    r = client.post("/v1/sweeps", json=other, headers={**h, "Idempotency-Key": "k1"})
    assert problem(r, 422)["type"] == "/problems/idempotency-key-reused"
    ids = [post(client, tenant[1], GRID)["id"] for _ in range(2)]
    page = client.get("/v1/sweeps?limit=2", headers=h).json()
    assert [i["id"] for i in page["items"]] == ids[::-1] and page["next_cursor"]
    rest = client.get(f"/v1/sweeps?limit=2&cursor={page['next_cursor']}", headers=h).json()
    assert [i["id"] for i in rest["items"]] == [first.json()["id"]]
    # deleting forgets the key: the same key makes a new sweep
    assert client.delete(f"/v1/sweeps/{first.json()['id']}", headers=h).status_code == 204
    r = client.post("/v1/sweeps", json=GRID, headers={**h, "Idempotency-Key": "k1"})
    assert r.status_code == 202 and r.json()["id"] != first.json()["id"]


def test_text_and_choice_axes(client: Any, tenant: Any) -> None:
    cfc = "impact_site.vc_filter_cfc"
    body = sweep_body(
        [
            {"path": cfc, "values": [60, 600]},
            {"path": "armor.layers[1].material", "values": ["uhmwpe"]},
        ],
        {"kind": "grid"},
    )
    s = post(client, tenant[1], body)
    assert [r["inputs"][cfc] for r in s["rows"]] == [60, 600] and s["solves"] == 2
    bad = sweep_body([{"path": cfc, "values": [60, 61]}], {"kind": "grid"})
    p = problem(client.post("/v1/sweeps", json=bad, headers=auth(tenant[1])), 422)
    assert p["errors"][0]["field"] == "axes[0]" and p["design"] == 1
    flag = sweep_body([{"path": "solver.convergence_check", "values": [1]}], {"kind": "grid"})
    p = problem(client.post("/v1/sweeps", json=flag, headers=auth(tenant[1])), 422)
    assert p["errors"][0]["field"] == "axes[0].path"
