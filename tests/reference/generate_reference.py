"""Generate the solver's stored reference: summaries and histories of the shipped cases.

The reference holds, for each case in ``CASES`` (the paper's thorax, the insert alone in its
frame, the insert on the filling block and the five-shot group), every numeric leaf of the
result's summary and every history channel at every output sample, and the paper's table on
the three set-ups (``paper_rows``: each row's value and whether it is in its band).
``test_reference.py``
compares a fresh run with it: histories to ``HISTORY_TOL`` of each channel's range, summary
numbers to ``SUMMARY_RTOL`` relative. Rerun this generator when the physics changes on purpose
and review the diff of the file it writes:

    .venv/bin/python tests/reference/generate_reference.py
"""

from __future__ import annotations

import gzip
import json
import math
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
REFERENCE_FILE = Path(__file__).with_name("solver_reference.json.gz")
CASES = {
    "thorax": "paper_b1.json",
    "free_standing": "paper_free_standing.json",
    "filling_block": "paper_filling_block.json",
    "five_shot_group": "paper_b1_five_shots.json",
}
PAPER_SETUPS = ("thorax", "free_standing", "filling_block")
# Summary leaves that measure the machine, not the physics.
VOLATILE_KEYS = frozenset({"wall_s", "solver_version"})


def summary_leaves(node: Any, prefix: str = "") -> dict[str, Any]:
    """Flatten a summary into ``{json_pointer: value}`` for its numbers, strings and booleans."""
    leaves: dict[str, Any] = {}
    if isinstance(node, dict):
        for key, value in node.items():
            if key in VOLATILE_KEYS:
                continue
            leaves.update(summary_leaves(value, f"{prefix}/{key}"))
    elif isinstance(node, list):
        for k, value in enumerate(node):
            leaves.update(summary_leaves(value, f"{prefix}/{k}"))
    elif isinstance(node, float):
        leaves[prefix] = node if math.isfinite(node) else repr(node)
    else:
        leaves[prefix] = node
    return leaves


def run_case(spec_file: str, summaries: dict[str, Any] | None = None) -> dict[str, Any]:
    """One case's summary leaves and histories (``shots[k].channels[name] = [values]``);
    ``summaries``, when given, receives the whole summary under the spec file's name."""
    from solver import parse_spec, simulate

    spec = parse_spec(json.loads((ROOT / "examples" / spec_file).read_text()))
    result = simulate(spec)
    if summaries is not None:
        summaries[spec_file] = result.summary
    return {
        "spec_file": spec_file,
        "summary": summary_leaves(result.summary),
        "shots": [
            {
                "t0_s": h.t0_s,
                "dt_s": h.dt_s,
                "channels": {name: values.tolist() for name, values in h.channels.items()},
            }
            for h in result.histories
        ],
    }


def paper_rows(summaries: dict[str, Any]) -> dict[str, Any]:
    """The paper's table (``babt paper``) from the three set-ups' summaries: value and pass."""
    from solver.outputs.paper_compare import compare_with_paper

    rows = compare_with_paper(**{name: summaries[CASES[name]] for name in PAPER_SETUPS})
    return {r["quantity"]: {"value": r["value"], "pass": r["pass"]} for r in rows}


def main(argv: list[str]) -> int:
    names = argv or list(CASES)
    reference: dict[str, Any] = {"cases": {}}
    if REFERENCE_FILE.exists() and argv:
        reference = json.loads(gzip.decompress(REFERENCE_FILE.read_bytes()))
    summaries: dict[str, Any] = {}
    for name in names:
        reference["cases"][name] = run_case(CASES[name], summaries)
        print(f"{name}: {len(reference['cases'][name]['summary'])} summary leaves")
    if all(CASES[name] in summaries for name in PAPER_SETUPS):
        reference["paper_rows"] = paper_rows(summaries)
    text = json.dumps(reference, sort_keys=True, separators=(",", ":"))
    REFERENCE_FILE.write_bytes(gzip.compress(text.encode(), mtime=0))
    print(f"wrote {REFERENCE_FILE.relative_to(ROOT)} ({REFERENCE_FILE.stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    raise SystemExit(main(sys.argv[1:]))
