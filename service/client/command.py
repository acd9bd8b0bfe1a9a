"""``babt submit SPEC [--wait]``: queue a spec through the client, with a progress bar.

Prints the job id on stdout; with ``--wait`` a tqdm bar on stderr while the job runs, then the
headline numbers of its result, one ``pointer value`` line each (RESULT.md pointers). The key is
``--key``, else ``BABT_API_KEY``, else the file ``.babt_key`` in the working directory; the
service is ``--url`` (default http://127.0.0.1:8000). Exit status 0 when submitted (and, with
``--wait``, succeeded); 1 when the job failed, was cancelled or the wait timed out; 2 on bad
input (no key, a spec the service refuses, no service at the URL).
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
from pathlib import Path
from typing import Any

from .base import DEFAULT_URL
from .errors import BabtError, ConnectionFailed, WaitTimeout
from .models import Job, ResultSummary
from .sync import Client

HEADLINE = (
    "/bfd/peak_mm",
    "/bfd/time_to_peak_us",
    "/vc_local/vc_max_m_s",
    "/vc_local/risk/p_ais4_plus",
    "/attenuation/sternum_back_to_front_pressure_pct",
    "/attenuation/right_lung_stress_attenuation_pct",
    "/attenuation/heart_stress_attenuation_pct",
    "/provenance/wall_s",
)
"""What ``--wait`` prints of the result."""

KEY_FILE = ".babt_key"


def add_parser(sub: Any) -> None:
    """The ``submit`` subcommand on ``babt``'s subparsers."""
    p = sub.add_parser("submit", help="queue a job spec on a running service (--wait: follow it)")
    p.add_argument("spec", metavar="SPEC", help="a job spec JSON file (SPEC.md)")
    p.add_argument("--wait", action="store_true", help="follow the job and print its result")
    p.add_argument("--name", default=None, help="the job's name (replaces the spec's)")
    p.add_argument("--url", default=None, help=f"the service (BABT_URL, default {DEFAULT_URL})")
    p.add_argument("--key", default=None, help=f"API key (default BABT_API_KEY or {KEY_FILE})")
    p.add_argument("--timeout", type=float, default=None, help="seconds --wait waits at most")


def api_key(given: str | None) -> str | None:
    if given:
        return given
    if os.environ.get("BABT_API_KEY"):
        return os.environ["BABT_API_KEY"]
    path = Path(KEY_FILE)
    if path.is_file():
        return path.read_text(encoding="utf-8").strip() or None
    return None


def headline(summary: ResultSummary) -> list[tuple[str, Any]]:
    return [(pointer, summary.at(pointer)) for pointer in HEADLINE]


def _fail(message: str, status: int) -> int:
    print(f"babt submit: {message}", file=sys.stderr)
    return status


def submit_command(args: argparse.Namespace) -> int:
    logging.getLogger("httpx").setLevel(logging.WARNING)  # not a line per poll on stderr
    key = api_key(args.key)
    if key is None:
        return _fail(f"no API key: give --key, set BABT_API_KEY or write {KEY_FILE}", 2)
    try:
        spec = json.loads(Path(args.spec).read_text(encoding="utf-8"))
    except OSError as exc:
        return _fail(f"{args.spec}: {exc.strerror}", 2)
    except ValueError as exc:
        return _fail(f"{args.spec}: not JSON ({exc})", 2)
    url = args.url or os.environ.get("BABT_URL") or DEFAULT_URL
    with Client(url, key) as babt:
        try:
            job = babt.submit(spec, name=args.name)
            print(job.id, flush=True)
            if not args.wait:
                return 0
            job = _follow(babt, job, args.timeout)
            if job.status != "succeeded":
                error = job.error or {}
                reason = error.get("message") or error.get("reason") or job.status
                return _fail(f"job {job.id} {job.status}: {reason}", 1)
            summary = babt.result(job)
        except WaitTimeout as exc:
            return _fail(str(exc), 1)
        except ConnectionFailed as exc:
            return _fail(f"no answer from {url}: {exc.detail}", 2)
        except BabtError as exc:
            fields = "; ".join(f"{e.get('field')}: {e.get('message')}" for e in exc.errors)
            return _fail(fields or exc.detail or str(exc), 2 if exc.status < 500 else 1)
    print(f"status {job.status}")
    for pointer, value in headline(summary):
        print(f"{pointer} {_number(value)}")
    return 0


def _number(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def _follow(babt: Client, job: Job, timeout: float | None) -> Job:
    from tqdm import tqdm

    with tqdm(total=100, unit="%", desc=job.id[:13], file=sys.stderr, leave=True) as bar:
        seen = {"run": 0}

        def show(j: Job) -> None:
            if j.run != seen["run"]:  # a retry starts again from 0
                seen["run"] = j.run
                bar.reset(total=100)
            bar.n = round(100 * (1.0 if j.status == "succeeded" else j.progress))
            bar.set_postfix_str(f"{j.status} {j.stage or ''}".strip(), refresh=False)
            bar.refresh()

        return babt.wait(job, progress=show, timeout=timeout)
