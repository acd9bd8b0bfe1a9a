"""The pages through the app's own client: signing in, the session cookie, CSRF refusals,
tenant isolation, a revoked or rotated key ending its sessions, the shared rate limit, bad
form values and files as readable errors (never a 500), and a stored result's page and report
(the run made by an in-process worker)."""

from __future__ import annotations

import json
import re
from typing import Any

import pytest
import sqlalchemy as sa
from svc_helpers import TINY_CSV, auth
from ui_helpers import csrf_of, sign_in

from service.engine.models import Job
from service.engine.worker import Worker
from service.measurements.models import Measurement
from service.tenants.service import create_api_key, hash_key, revoke_api_key, rotate_api_key
from service.ui import session as ui_session

PAPER_FORM = {
    "projectile": "type53_api",
    "armor": "sic10_uhmwpe12",
    "impact_site": "am50_right_anterior",
    "velocity_m_s": "872.1",
    "obliquity_deg": "7.2",
    "vc_sample_phase_us": "2",
}


def short_form(**extra: str) -> dict[str, str]:
    return {**PAPER_FORM, "t_end_us": "200", "mesh_scale": "2", "name": "short", **extra}


def jobs_in(db: Any) -> int:
    with db.session() as s:
        return int(s.scalar(sa.select(sa.func.count()).select_from(Job)) or 0)


@pytest.fixture(autouse=True)
def _fresh_key_cache() -> None:
    ui_session._cache.clear()


def test_sign_in_sets_a_session_cookie_without_the_key(new_client: Any, make_tenant: Any) -> None:
    c = new_client()
    r = c.get("/ui/jobs", follow_redirects=False)
    assert r.status_code == 303 and r.headers["location"].startswith("/ui/signin?next=/ui/jobs")
    form = c.get("/ui/signin")
    token = csrf_of(form.text)
    bad = c.post("/ui/signin", data={"api_key": "babt_nope", "csrf_token": token})
    assert bad.status_code == 401 and "unknown or revoked" in bad.text
    _, key = make_tenant()
    r = c.post(
        "/ui/signin",
        data={"api_key": key, "csrf_token": token, "next": "https://evil.example/"},
        follow_redirects=False,
    )
    assert r.status_code == 303 and r.headers["location"] == "/ui/jobs"  # no open redirect
    cookie = r.headers["set-cookie"]
    assert cookie.startswith(f"{ui_session.COOKIE}=")
    flags = cookie.lower()
    assert "httponly" in flags and "samesite=lax" in flags and "path=/ui" in flags
    assert "secure" not in flags  # plain http here
    assert key not in cookie and key[5:20] not in cookie
    page = c.get("/ui/jobs")
    assert page.status_code == 200 and "Sign out" in page.text


def test_the_cookie_is_secure_over_https(app: Any, make_tenant: Any) -> None:
    from fastapi.testclient import TestClient

    _, key = make_tenant()
    with TestClient(app, base_url="https://testserver") as c:
        token = csrf_of(c.get("/ui/signin").text)
        r = c.post("/ui/signin", data={"api_key": key, "csrf_token": token}, follow_redirects=False)
        assert r.status_code == 303
        assert "secure" in r.headers["set-cookie"].lower()


def test_posts_without_the_csrf_token_are_refused(
    new_client: Any, make_tenant: Any, db: Any
) -> None:
    c = new_client()
    _, key = make_tenant()
    # signing in needs the sign-in form's token too
    c.get("/ui/signin")
    r = c.post("/ui/signin", data={"api_key": key})
    assert r.status_code == 403 and "token" in r.text
    token = sign_in(c, key)
    for sent in ({}, {"csrf_token": "forged"}, {"csrf_token": token[:-1]}):
        r = c.post("/ui/run", data={**short_form(), **sent})
        assert r.status_code == 403, r.text
        assert "Form refused" in r.text
    r = c.post("/ui/measurements", files={"file": ("m.csv", TINY_CSV)}, data={})
    assert r.status_code == 403
    assert jobs_in(db) == 0
    with db.session() as s:
        assert s.scalar(sa.select(sa.func.count()).select_from(Measurement)) == 0
    # a token from another session does not pass either
    other = new_client()
    other_token = sign_in(other, key)
    assert other_token != token
    r = c.post("/ui/run", data={**short_form(), "csrf_token": other_token})
    assert r.status_code == 403
    r = c.post("/ui/run", data={**short_form(), "csrf_token": token}, follow_redirects=False)
    assert r.status_code == 303 and jobs_in(db) == 1


def test_each_tenant_sees_only_its_own(new_client: Any, make_tenant: Any) -> None:
    a, b = new_client(), new_client()
    _, key_a = make_tenant()
    _, key_b = make_tenant()
    token_a, token_b = sign_in(a, key_a), sign_in(b, key_b)
    r = a.post(
        "/ui/run",
        data={**short_form(name="A's run"), "csrf_token": token_a},
        follow_redirects=False,
    )
    job_a = r.headers["location"].rsplit("/", 1)[-1]
    r = a.post(
        "/ui/measurements",
        data={"csrf_token": token_a, "name": "A's test"},
        files={"file": ("a.csv", TINY_CSV)},
        follow_redirects=False,
    )
    assert r.status_code == 303, r.text
    measurement_a = r.headers["location"].split("measurement=")[1]
    assert "A&#39;s run" in a.get("/ui/jobs").text
    listing = b.get("/ui/jobs").text
    assert job_a not in listing and "A&#39;s run" not in listing
    assert b.get(f"/ui/jobs/{job_a}").status_code == 404
    assert b.get(f"/ui/jobs/{job_a}/report").status_code == 404
    assert b.get("/ui/jobs/progress", params={"ids": job_a}).json() == {"items": []}
    assert a.get("/ui/jobs/progress", params={"ids": job_a}).json()["items"][0]["id"] == job_a
    assert "A&#39;s test" not in b.get("/ui/compare").text
    r = b.post(
        "/ui/comparisons",
        data={"csrf_token": token_b, "measurement_id": measurement_a, "job_id": job_a},
    )
    assert r.status_code == 404 and "no measurement" in r.text


def test_a_revoked_or_rotated_key_ends_its_sessions(
    new_client: Any, make_tenant: Any, db: Any
) -> None:
    c = new_client()
    _, key = make_tenant()
    sign_in(c, key)
    assert c.get("/ui/jobs").status_code == 200
    with db.session(write=True) as s:
        key_id = ui_session.key_id_for(s, hash_key(key))
        revoke_api_key(s, key_id=str(key_id))
    # remembered for at most auth.CACHE_SECONDS, as the API remembers keys: forget now
    ui_session._cache.clear()
    r = c.get("/ui/jobs", follow_redirects=False)
    assert r.status_code == 303 and "revoked" in r.headers["location"]
    assert c.get("/ui/jobs", follow_redirects=False).status_code == 303  # the session is gone
    # rotating the tenant's key ends the sessions of its old keys
    tenant_name = f"rot-{key_id}"
    with db.session(write=True) as s:
        _, old = create_api_key(s, tenant_name=tenant_name)
    sign_in(c, old)
    with db.session(write=True) as s:
        new, _ = rotate_api_key(s, tenant_name=tenant_name)
    ui_session._cache.clear()
    assert c.get("/ui/run", follow_redirects=False).status_code == 303
    sign_in(c, new)
    assert c.get("/ui/run").status_code == 200


def test_pages_and_the_api_share_the_key_rate_limit(app: Any, make_tenant: Any) -> None:
    from fastapi.testclient import TestClient

    from service.limits import RateLimiter

    app.state.rate_limiter = RateLimiter(rate_per_s=0.01, burst=4)
    _, key = make_tenant()
    with TestClient(app) as c:
        sign_in(c, key)  # the jobs page after signing in takes one token
        assert c.get("/ui/run").status_code == 200
        assert c.get("/v1/jobs", headers=auth(key)).status_code == 200
        assert c.get("/ui/studies").status_code == 200
        r = c.get("/ui/jobs")
        assert r.status_code == 429 and int(r.headers["retry-after"]) >= 1
        assert "Too many requests" in r.text
        assert c.get("/v1/jobs", headers=auth(key)).status_code == 429


def test_bad_values_are_readable_errors(new_client: Any, make_tenant: Any, db: Any) -> None:
    c = new_client()
    _, key = make_tenant()
    token = sign_in(c, key)
    cases = [
        ({"velocity_m_s": "fast"}, "velocity_m_s", "&#39;fast&#39; is not a number"),
        ({"velocity_m_s": "5000"}, "velocity_m_s", "less than or equal to 2000"),
        ({"velocity_m_s": ""}, "velocity_m_s", "required"),
        ({"obliquity_deg": "nan"}, "obliquity_deg", "must be a finite number"),
        ({"impact_site": "mars"}, "impact_site", "mars"),
        (
            {"effect": "armor_body_gap", "param.armor_body_gap.gap_mm": "50"},
            "effect.armor_body_gap",
            "outside [0.0, 20.0] mm",
        ),
        ({"effect": "no_such_effect"}, "effect.no_such_effect", "no effect"),
    ]
    for change, field, message in cases:
        r = c.post("/ui/run", data={**short_form(), **change, "csrf_token": token})
        assert r.status_code == 422, (change, r.text[:300])
        assert r.headers["content-type"].startswith("text/html")
        errors = r.text[r.text.index('id="form-errors"') :]
        assert field in errors and message in errors, (change, errors[:600])
    assert jobs_in(db) == 0
    # what the form's fields said is kept
    r = c.post("/ui/run", data={**short_form(velocity_m_s="fast"), "csrf_token": token})
    assert 'value="fast"' in r.text and 'value="200"' in r.text
    # a broken file: the page names its line; nothing is stored
    r = c.post(
        "/ui/measurements",
        data={"csrf_token": token},
        files={"file": ("bad.csv", "time_s,bfd [mm]\n0,1\nx,2\n")},
    )
    assert r.status_code == 422 and "bad.csv" in r.text and "line" in r.text, r.text
    r = c.post(
        "/ui/measurements",
        data={"csrf_token": token, "mapping": "{nope"},
        files={"file": ("m.csv", TINY_CSV)},
    )
    assert r.status_code == 422 and "mapping" in r.text
    r = c.post("/ui/measurements", data={"csrf_token": token})
    assert r.status_code == 422 and "Choose or drop" in r.text
    r = c.post(
        "/ui/comparisons", data={"csrf_token": token, "measurement_id": "", "job_id": "x" * 65}
    )
    assert r.status_code in (404, 422) and "<html" in r.text
    r = c.post(
        "/ui/studies/nope/revisions",
        data={"csrf_token": token, "effect": "armor_body_gap", "params": "[1]"},
    )
    assert r.status_code == 422 and "params" in r.text
    for path in (
        "/ui/jobs?status=bogus",
        "/ui/jobs/no-such-job",
        "/ui/comparisons/nope",
        "/ui/studies/nope",
        "/ui/sweeps/nope",
        "/ui/jobs?cursor=zz",
    ):
        r = c.get(path)
        assert r.status_code in (404, 422), (path, r.status_code)
        assert r.headers["content-type"].startswith("text/html") and "<h1>" in r.text


def test_a_result_page_and_its_report(
    new_client: Any, make_tenant: Any, db: Any, settings: Any
) -> None:
    c = new_client()
    _, key = make_tenant()
    token = sign_in(c, key)
    r = c.post("/ui/run", data={**short_form(), "csrf_token": token}, follow_redirects=False)
    job_id = r.headers["location"].rsplit("/", 1)[-1]
    waiting = c.get(f"/ui/jobs/{job_id}")
    assert f'data-job-poll="{job_id}"' in waiting.text and "queued" in waiting.text
    assert Worker(settings, db).run_once()
    page = c.get(f"/ui/jobs/{job_id}")
    assert page.status_code == 200
    html = page.text
    plots = [json.loads(m) for m in re.findall(r'class="plot-data"[^>]*>(.*?)</script>', html)]
    by_channel = {p["channel"]: p for p in plots}
    assert set(by_channel) == {
        "bfd",
        "plate.back_velocity",
        "right_lung.pressure",
        "sternum.accel",
        "vc_local",
    }
    units = {ch: p["y_label"].rsplit("[", 1)[1].rstrip("]") for ch, p in by_channel.items()}
    assert units == {
        "bfd": "mm",
        "plate.back_velocity": "m/s",
        "right_lung.pressure": "MPa",
        "sternum.accel": "g",
        "vc_local": "m/s",
    }
    summary = c.get(f"/v1/jobs/{job_id}/result", headers=auth(key)).json()
    bfd = by_channel["bfd"]
    assert max(v for v in bfd["series"][0]["values"] if v is not None) == pytest.approx(
        summary["bfd"]["peak_mm"], rel=1e-9
    )
    stages = [(b["label"], b["start_us"], b["end_us"]) for b in bfd["bands"]]
    assert stages == [
        (f"stage {k}", w["start_us"], w["end_us"]) for k, w in summary["stages"].items()
    ]
    assert len(stages) == 4
    vc = summary["vc_local"]["vc_max_m_s"]
    assert "VClocal,max" in html and summary["vc_local"]["risk"]["curve"]["note"] in html
    word = "Above 1.3 m/s" if vc >= 1.3 else ("Above 1.0 m/s" if vc >= 1.0 else "Below")
    assert word in html
    for name in ("Rib cage", "Sternum", "Right lung", "Heart"):
        assert name in html
    assert "Energy ledger" in html and "balance error" in html
    # the paper's values beside the run; a shortened run is not the paper's case
    assert "stands for the paper's <strong>thorax</strong>" in html
    assert "vc_local_max_m_s" in html and "0.249" in html
    report = c.get(f"/ui/jobs/{job_id}/report").text
    for text in (
        "Run report",
        "Inputs",
        "Headline numbers",
        "Risk verdict",
        "Provenance",
        summary["provenance"]["spec_sha256"],
        "Caveat",
    ):
        assert text in report, text
    assert report.count('class="plot-data"') == 5
    css = c.get("/ui/static/ui.css").text
    assert "@media print" in css
    assert c.get("/ui/static/uPlot.iife.min.js").status_code == 200
    # once a measurement is stored, the comparison form offers the succeeded run
    r = c.post("/ui/measurements", data={"csrf_token": token}, files={"file": ("m.csv", TINY_CSV)})
    assert r.status_code == 200 and f'<option value="{job_id}"' in r.text


@pytest.mark.slow  # four solves in this process
def test_a_sweep_page_shows_its_table_and_front(
    new_client: Any, make_tenant: Any, db: Any, settings: Any
) -> None:
    from svc_helpers import SHORT_SPEC

    c = new_client()
    _, key = make_tenant()
    sign_in(c, key)
    axes = [
        {"path": "armor.layers[1].thickness_mm", "values": [10, 14]},
        {"path": "projectile.velocity_m_s", "values": [700, 900]},
    ]
    body = {"spec": SHORT_SPEC, "axes": axes, "design": {"kind": "grid"}, "name": "thickness"}
    r = c.post("/v1/sweeps", json=body, headers=auth(key))
    assert r.status_code == 202, r.text
    sweep_id = r.json()["id"]
    waiting = c.get(f"/ui/sweeps/{sweep_id}")
    assert waiting.status_code == 200 and "no succeeded design yet" in waiting.text
    worker = Worker(settings, db)
    while worker.run_once():
        pass
    listing = c.get("/ui/sweeps").text
    assert "thickness" in listing and "4 / 4" in listing
    html = c.get(f"/ui/sweeps/{sweep_id}").text
    api = c.get(f"/v1/sweeps/{sweep_id}/pareto", headers=auth(key)).json()
    front = sorted(row["design"] for row in api["front"])
    assert f"designs {', '.join(str(d) for d in front)}." in html
    assert html.count("(on the front)</title>") == len(front)
    assert html.count("<circle ") == 4 - len(front)
    table = html[html.index('id="table"') :]
    assert table.count("<tr>") == 1 + 4 and "armor.layers[1].thickness_mm [mm]" in table
    assert "Sobol" not in html  # a grid has no sensitivity indices
    bad = c.get(f"/ui/sweeps/{sweep_id}", params={"objectives": "/bfd/nope"})
    assert bad.status_code == 200 and "neither an output of the sweep" in bad.text


def test_the_recommended_effect_is_the_one_that_lowers_the_error() -> None:
    from service.ui.routes_compare import recommendation

    off = {
        "effect": "armor_body_gap",
        "params": {"gap_mm": 0.0},
        "plausible": False,
        "error_reduction_pct": {"bfd": 0.0, "right_lung.pressure": 0.0},
    }
    gain = {
        "effect": "sensor_interface",
        "params": {"gain": 1.2, "lag_us": 0.0},
        "plausible": False,
        "error_reduction_pct": {"bfd": 0.0, "right_lung.pressure": 99.0},
    }
    unfitted: dict[str, Any] = {
        "effect": "trauma_pad",
        "params": None,
        "plausible": False,
        "error_reduction_pct": {},
    }
    assert recommendation({"ranking": [off, gain, unfitted]}) is gain
    assert recommendation({"ranking": [off, unfitted]}) is None
    plausible = {**off, "effect": "edge_support", "plausible": True}
    assert recommendation({"ranking": [gain, plausible]}) is plausible
    assert recommendation(None) is None
