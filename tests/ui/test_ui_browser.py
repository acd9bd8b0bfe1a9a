"""The pages in a real browser: Debian's Chromium driven by Playwright against the real service
(``babt serve`` with two worker processes on a free port, SQLite).

Sign in; submit the paper's case from the Run form and watch it finish; see the result page's
curves and verdict and the run report; submit a short run; upload a measurement by drag and
drop; compare the short run with it and diagnose; start a study from the comparison, add the
effect the diagnosis recommends as the next revision, and see the error fall. The measurement
is made from the short run as the service's diagnosis test makes one (a channel scaled by 1.2,
``measurement_from_run``). A screenshot of each page is saved in the test's output folder or
``BABT_UI_SCREENSHOTS`` (printed). Chromium is ``/usr/bin/chromium`` (``.ci/run`` installs
Debian's package when it is missing); without it the test fails, it does not skip.
"""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from svc_helpers import ROOT, SHORT_SPEC, auth, worker_env

from service.db import Database
from service.settings import Settings
from service.tenants.service import create_api_key

pytestmark = pytest.mark.slow  # a real service, worker processes, real solves, a browser

CHROMIUM = "/usr/bin/chromium"
READY_S = 240
RUN_S = 300
GAUGE_GAIN = 1.2


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def service(tmp_path: Path) -> Iterator[dict[str, Any]]:
    """``babt serve --workers 2`` on a free port over a fresh SQLite file, and a tenant's key."""
    url = f"sqlite:///{tmp_path / 'babt.db'}"
    port = _free_port()
    log = open(tmp_path / "serve.log", "ab")  # noqa: SIM115
    env = worker_env(url, BABT_WARM_UP="true", BABT_LOG_LEVEL="WARNING")
    proc = subprocess.Popen(
        [sys.executable, "-m", "service.cli", "serve", "--port", str(port), "--workers", "2"],
        cwd=ROOT,
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + READY_S
        while True:
            assert proc.poll() is None, (tmp_path / "serve.log").read_text()
            try:
                if httpx.get(f"{base}/readyz", timeout=2).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            assert time.monotonic() < deadline, "the service was not ready in time"
            time.sleep(0.5)
        db = Database(Settings(database_url=url))
        with db.session(write=True) as session:
            _, key = create_api_key(session, tenant_name="engineers")
        db.dispose()
        yield {"base": base, "key": key, "log": tmp_path / "serve.log"}
    finally:
        proc.terminate()
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)
        log.close()


@pytest.fixture
def browser_page(tmp_path: Path) -> Iterator[Any]:
    assert Path(CHROMIUM).exists(), (
        f"{CHROMIUM} is missing: install Debian's chromium (apt-get install -y chromium; "
        ".ci/run does this) to run the browser test"
    )
    try:
        from playwright.sync_api import sync_playwright
    except ImportError as exc:
        pytest.fail(f"Playwright for Python is not installed ({exc}); pip install playwright")
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        context = browser.new_context(viewport={"width": 1280, "height": 900})
        page = context.new_page()
        page.set_default_timeout(30_000)
        yield page
        context.close()
        browser.close()


def _shots(tmp_path: Path) -> Path:
    """The screenshots' folder: ``BABT_UI_SCREENSHOTS`` when set, else the test's own."""
    folder = Path(os.environ.get("BABT_UI_SCREENSHOTS") or tmp_path / "screenshots")
    folder.mkdir(parents=True, exist_ok=True)
    print(f"\nscreenshots of the pages: {folder}")
    return folder


def measurement_from_run(base: str, key: str, job_id: str) -> str:
    """A measurement CSV made from a run's own histories as the service's diagnosis test makes
    one (``test_comparisons_e2e.test_diagnosis_fans_out_as_child_jobs``: a channel of the run
    scaled by 1.2): the BFD as run and the right-lung pressure 1.2 times the run's, what a
    gauge reading 20 % high would record; so the pressure gauge's gain is the missing effect."""
    r = httpx.get(
        f"{base}/v1/jobs/{job_id}/histories",
        params={"channels": "bfd,right_lung.pressure"},
        headers=auth(key),
        timeout=30,
    )
    assert r.status_code == 200, r.text
    hist = r.json()
    bfd, p = hist["channels"]["bfd"]["values"], hist["channels"]["right_lung.pressure"]["values"]
    rows = [
        f"{t:.9e},{b:.9e},{GAUGE_GAIN * q:.9e}"
        for t, b, q in zip(hist["time_s"], bfd, p, strict=True)
    ]
    head = [
        "# sigma bfd 5e-05",
        "# sigma right_lung.pressure 2000",
        "time_s,bfd [m],right_lung.pressure [Pa]",
    ]
    return "\n".join([*head, *rows]) + "\n"


UNLABELLED = """() => [...document.querySelectorAll(
    'input:not([type="hidden"]), select, textarea')].filter(e => e.labels.length === 0)
    .map(e => e.name || e.id)"""


def _accessible(page: Any) -> None:
    """Every control has a label, and the first Tab reaches the skip link."""
    assert page.evaluate(UNLABELLED) == [], "controls without a label"
    page.keyboard.press("Tab")
    assert page.evaluate("document.activeElement.className") == "skip"


def _wait_scored(page: Any) -> None:
    """Until the page stops refreshing itself (nothing of it queued or running)."""
    deadline = time.monotonic() + RUN_S
    while page.locator("[data-refresh-seconds]").count():
        assert time.monotonic() < deadline, "the page's work did not end in time"
        page.wait_for_timeout(1000)
        if page.locator("[data-refresh-seconds]").count():
            page.reload()


def _nrmse_row(page: Any, n: int) -> list[float]:
    """The NRMSE cells of revision ``n`` in the study's table."""
    row = page.locator("table").last.locator("tbody tr").nth(n)
    cells = row.locator("td.num").all_inner_texts()
    return [float(c) for c in cells[0::2][:-1] if re.fullmatch(r"[-0-9.e+]+", c)]


def test_engineer_pages_in_chromium(
    service: dict[str, Any], browser_page: Any, tmp_path: Path
) -> None:
    page, base, shots = browser_page, service["base"], _shots(tmp_path)
    started = time.monotonic()

    # Sign in: a page needing a session sends the browser to the form.
    page.goto(f"{base}/ui/jobs")
    assert "/ui/signin" in page.url
    page.screenshot(path=str(shots / "01_signin.png"), full_page=True)
    page.get_by_label("API key").fill(service["key"])
    page.get_by_role("button", name="Sign in").click()
    page.wait_for_url(f"{base}/ui/jobs")
    cookie = next(c for c in page.context.cookies() if c["name"] == "babt_ui")
    assert cookie["httpOnly"] and cookie["sameSite"] == "Lax" and cookie["path"] == "/ui"

    # Run: the form starts as the paper's case; submit it and watch it finish.
    page.goto(f"{base}/ui/run")
    assert page.get_by_label("Velocity [m/s]").input_value() == "872.1"
    _accessible(page)
    page.screenshot(path=str(shots / "02_run.png"), full_page=True)
    page.get_by_role("button", name="Submit the run").click()
    page.wait_for_url(re.compile(r".*/ui/jobs/[0-9a-f-]+$"))
    paper_job = page.url.rsplit("/", 1)[-1]
    page.locator("#verdict-title").wait_for(timeout=RUN_S * 1000)
    page.locator('.plot-holder[data-drawn="true"]').nth(4).wait_for()
    assert page.locator(".plot-holder canvas").count() >= 5
    assert "VClocal,max" in page.locator(".verdict").inner_text()
    assert "Caveat" in page.locator(".verdict").inner_text()
    assert "is the paper's case" in page.locator("#paper ~ p").first.inner_text()
    page.screenshot(path=str(shots / "03_result.png"), full_page=True)
    page.goto(f"{base}/ui/jobs/{paper_job}/report")
    page.locator('.plot-holder[data-drawn="true"]').nth(4).wait_for()
    page.emulate_media(media="print")
    page.screenshot(path=str(shots / "04_report_print.png"), full_page=True)
    page.emulate_media(media="screen")

    # A short run for the comparison and the diagnosis (t_end 200 us, mesh scale 2).
    page.goto(f"{base}/ui/run")
    page.get_by_label("Run name").fill("short B1")
    page.get_by_label("Simulated time [us]").fill("200")
    page.get_by_label("Mesh scale (element size x)").fill("2")
    page.get_by_role("button", name="Submit the run").click()
    page.wait_for_url(re.compile(r".*/ui/jobs/[0-9a-f-]+$"))
    short_job = page.url.rsplit("/", 1)[-1]
    page.locator("#verdict-title").wait_for(timeout=RUN_S * 1000)
    page.goto(f"{base}/ui/jobs")
    assert page.locator("tbody tr").count() >= 2
    page.screenshot(path=str(shots / "05_jobs.png"), full_page=True)

    # Upload the measurement by dropping it on the drop zone.
    text = measurement_from_run(base, service["key"], short_job)
    page.goto(f"{base}/ui/compare")
    _accessible(page)
    transfer = page.evaluate_handle(
        """(text) => { const dt = new DataTransfer(); const type = {type: "text/csv"};
             dt.items.add(new File([text], "b1_gauge_high.csv", type)); return dt; }""",
        text,
    )
    page.dispatch_event("#drop-zone", "drop", {"dataTransfer": transfer})
    assert page.locator(".drop-file").inner_text() == "b1_gauge_high.csv"
    page.get_by_role("button", name="Upload").click()
    page.wait_for_url(re.compile(r".*/ui/compare\?measurement=.+"))
    assert "b1_gauge_high.csv" in page.locator("#measurement_id").inner_text()

    # Compare the short run with it, with a diagnosis over two candidates.
    page.locator("#job_id").select_option(short_job)
    page.get_by_label("Diagnose: which effect is missing?").check()
    page.get_by_label("sensor_interface").check()
    page.get_by_label("armor_body_gap").check()
    page.screenshot(path=str(shots / "06_compare.png"), full_page=True)
    page.get_by_role("button", name="Run the comparison").click()
    page.wait_for_url(re.compile(r".*/ui/comparisons/[0-9a-f-]+$"))
    page.locator("#diagnosis").wait_for(timeout=RUN_S * 1000)
    page.locator('.plot-holder[data-drawn="true"]').nth(1).wait_for()
    grades = page.locator("#metrics + table tbody tr").count()
    assert grades == 2, "one metrics row per compared channel"
    page.screenshot(path=str(shots / "07_comparison.png"), full_page=True)

    # A study from it: revision 0 scored, then the recommended effect as revision 1.
    page.get_by_role("button", name="Start a study from this run and measurement").click()
    page.wait_for_url(re.compile(r".*/ui/studies/[0-9a-f-]+\?diagnosis=.+"))
    add = page.get_by_role("button", name=re.compile(r"^Add .+ as revision 1$"))
    add.wait_for(timeout=RUN_S * 1000)
    _wait_scored(page)
    assert "sensor_interface" in add.inner_text()
    page.screenshot(path=str(shots / "08_study_rev0.png"), full_page=True)
    add.click()
    page.wait_for_url(re.compile(r".*/ui/studies/.+"))
    assert page.locator("h1").inner_text().startswith("Study"), page.content()[:2000]
    _wait_scored(page)
    rows = page.locator("table").last.locator("tbody tr")
    assert rows.count() == 2 and "succeeded" in rows.nth(1).inner_text(), rows.nth(1).inner_text()
    before, after = _nrmse_row(page, 0), _nrmse_row(page, 1)
    print(f"NRMSE by channel [%]: revision 0 {before}, revision 1 {after}")
    assert len(before) == len(after) == 2
    assert sum(after) < sum(before), (before, after)
    page.locator('.plot-holder[data-drawn="true"]').first.wait_for()
    page.screenshot(path=str(shots / "09_study_rev1.png"), full_page=True)

    # A sweep (made through the API: the pages show sweeps): its table, front and Sobol' bars.
    body = {
        "name": "back layer and velocity",
        "spec": SHORT_SPEC,
        "axes": [
            {"path": "armor.layers[1].thickness_mm", "range": {"min": 8, "max": 16}},
            {"path": "projectile.velocity_m_s", "range": {"min": 800, "max": 950}},
        ],
        "design": {"kind": "sobol", "n": 4, "seed": 1},
        "outputs": ["/bfd/peak_mm", "/vc_local/vc_max_m_s"],
    }
    r = httpx.post(f"{base}/v1/sweeps", json=body, headers=auth(service["key"]), timeout=30)
    assert r.status_code == 202, r.text
    page.goto(f"{base}/ui/sweeps/{r.json()['id']}")
    _wait_scored(page)
    assert page.locator("#pareto ~ svg path").count() >= 1  # the front's diamonds
    assert page.locator("#sensitivity ~ svg rect").count() == 4  # S1 and ST per axis
    page.screenshot(path=str(shots / "10_sweep.png"), full_page=True)
    print(f"browser test took {time.monotonic() - started:.0f} s")
    os.sync()
