"""Peak memory of the API process for one large measurement CSV upload (prints figures).

``babt serve --workers 0`` on a fresh SQLite file; a CSV of about ``--mib`` MiB (``time_s`` and
three repeats of ``bfd`` in mm, 9 significant digits) is posted as multipart from this process,
streamed from disk. The API process's resident set is read from ``/proc/<pid>/status``: its
``VmRSS`` after a small warm-up upload, then its high-water mark ``VmHWM`` over the large upload
(reset first through ``/proc/<pid>/clear_refs`` where the kernel allows it). Linux only.

Then ``--concurrent`` uploads are posted at once: those past ``BABT_MAX_CONCURRENT_UPLOADS``
(default 2) are refused with a 503, the others read side by side.

    .venv/bin/python benchmarks/bench_upload_memory.py [--mib 45] [--repeat 1] [--concurrent 3]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_service import Serve  # noqa: E402

ROW_BLOCK = 10_000


def write_csv(path: Path, mib: float) -> int:
    """A measurement CSV of about ``mib`` MiB; returns its number of data rows."""
    rng = np.random.default_rng(0)
    target = int(mib * 2**20)
    rows = 0
    with path.open("w") as out:
        out.write("time_s,bfd#1 [mm],bfd#2 [mm],bfd#3 [mm]\n")
        while out.tell() < target:
            k = np.arange(rows, rows + ROW_BLOCK)
            t = k * 1e-7
            base = 20.0 * np.sin(k / 50_000.0)
            table = np.column_stack([t] + [base + rng.normal(0, 0.1, k.size) for _ in range(3)])
            np.savetxt(out, table, fmt="%.9e", delimiter=",")
            rows += ROW_BLOCK
    return rows


def status_kib(pid: int, field: str) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1])
    raise KeyError(field)


def reset_peak(pid: int) -> bool:
    try:
        Path(f"/proc/{pid}/clear_refs").write_text("5")
    except OSError:
        return False
    return True


def post_file(http: httpx.Client, csv: Path) -> httpx.Response:
    with csv.open("rb") as f:
        return http.post("/v1/measurements", files={"file": ("big.csv", f, "text/csv")})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mib", type=float, default=45.0)
    parser.add_argument("--repeat", type=int, default=1, help="large uploads, one after another")
    parser.add_argument(
        "--concurrent", type=int, default=3, help="then this many at once (0: none)"
    )
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp_dir:
        tmp = Path(tmp_dir)
        csv = tmp / "big.csv"
        rows = write_csv(csv, args.mib)
        size = csv.stat().st_size
        srv = Serve(f"sqlite:///{tmp / 'babt.db'}", 0, tmp / "serve.log")
        pid = srv.proc.pid
        try:
            with httpx.Client(base_url=srv.url, headers=srv.headers, timeout=600) as http:
                small = "time_s,bfd [mm]\n0,0\n1e-6,0.1\n2e-6,0.2\n"
                r = http.post("/v1/measurements", files={"file": ("small.csv", small)})
                assert r.status_code == 201, r.text
                rss = status_kib(pid, "VmRSS") / 1024
                print(f"CSV: {size / 2**20:.1f} MiB, {rows} rows, 4 columns")
                print(f"API process RSS after a warm-up upload: {rss:.0f} MiB")
                runs = [(f"upload {k + 1}", 1) for k in range(args.repeat)]
                if args.concurrent:
                    runs.append((f"{args.concurrent} uploads at once", args.concurrent))
                for label, n in runs:
                    before = status_kib(pid, "VmRSS")
                    cleared = reset_peak(pid)
                    t0 = time.perf_counter()
                    with ThreadPoolExecutor(n) as pool:
                        answers = list(pool.map(lambda _: post_file(http, csv), range(n)))
                    wall = time.perf_counter() - t0
                    codes = sorted(a.status_code for a in answers)
                    assert set(codes) <= {201, 503}, [a.text[:300] for a in answers]
                    peak = status_kib(pid, "VmHWM")
                    after = status_kib(pid, "VmRSS")
                    what = "peak RSS" if cleared else "peak RSS since start (clear_refs refused)"
                    print(
                        f"{label}: {codes} in {wall:.1f} s; RSS before {before / 1024:.0f} MiB, "
                        f"{what} {peak / 1024:.0f} MiB (+{(peak - before) / 1024:.0f} MiB), "
                        f"after {after / 1024:.0f} MiB"
                    )
        finally:
            srv.stop()


if __name__ == "__main__":
    main()
