"""The paper's table: the model against the paper for its three set-ups, side by side.

Run from the repository root: ``.venv/bin/python benchmarks/paper_table.py [--json]``. Prints
what ``babt paper`` prints (value, paper value, error, band, pass per row; the three specs in
``solver/data/paper_specs``, the targets in ``solver/data/paper_targets.json``) and the wall
time of each set-up's run. Asserts nothing; the bands are tested in
``tests/solver/test_paper_bands.py``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from importlib import resources
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from solver import parse_spec, simulate  # noqa: E402
from solver.outputs.paper_compare import compare_with_paper  # noqa: E402
from solver.paper import PAPER_SPEC_FILES, format_paper_table  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description="The model against the paper, side by side")
    ap.add_argument("--json", action="store_true", help="also print the rows as JSON")
    args = ap.parse_args()
    folder = resources.files("solver").joinpath("data", "paper_specs")
    summaries, walls = {}, {}
    for name, file in PAPER_SPEC_FILES.items():
        spec = parse_spec(folder.joinpath(file).read_text())
        simulate(spec)  # warm (numba cache, first-call costs)
        t0 = time.perf_counter()
        summaries[name] = simulate(spec).summary
        walls[name] = time.perf_counter() - t0
    rows = compare_with_paper(**summaries)
    print(format_paper_table(rows))
    print("wall s per set-up (warm): " + ", ".join(f"{k} {v:.2f}" for k, v in walls.items()))
    if args.json:
        print(json.dumps(rows, indent=2, allow_nan=False))


if __name__ == "__main__":
    main()
