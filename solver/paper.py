"""``babt paper``: the model against the paper's numbers for its three set-ups, side by side.

The three specs ship with the package (``solver/data/paper_specs``, copies of the paper's
set-ups); the targets are the project's own copy (``solver/data/paper_targets.json``).
"""

from __future__ import annotations

from importlib import resources
from typing import Any

from .model import simulate
from .outputs.paper_compare import compare_with_paper
from .spec import parse_spec

PAPER_SPEC_FILES = {
    "thorax": "paper_b1.json",
    "free_standing": "paper_free_standing.json",
    "filling_block": "paper_filling_block.json",
}


def paper_summaries() -> dict[str, dict[str, Any]]:
    """Run the paper's three set-ups and return their summaries by set-up name."""
    folder = resources.files("solver").joinpath("data", "paper_specs")
    return {
        name: simulate(parse_spec(folder.joinpath(file).read_text())).summary
        for name, file in PAPER_SPEC_FILES.items()
    }


def paper_table() -> list[dict[str, Any]]:
    """Rows {quantity, setup, value, paper_value, error, band, pass, ...} for the table."""
    return compare_with_paper(**paper_summaries())


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


def format_paper_table(rows: list[dict[str, Any]]) -> str:
    """The table for people: value, paper value, error, band, pass."""
    head = ("quantity", "set-up", "model", "paper", "error", "band", "pass")
    body = [
        (
            str(r["quantity"]),
            str(r.get("setup", "")),
            _fmt(r.get("value")),
            _fmt(r.get("paper_value")),
            _fmt(r.get("error")),
            _fmt(r.get("band")),
            _fmt(r.get("pass")),
        )
        for r in rows
    ]
    widths = [max(len(h), *(len(b[i]) for b in body)) for i, h in enumerate(head)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(c.ljust(w) for c, w in zip(b, widths, strict=True)) for b in body]
    passed = sum(1 for r in rows if r.get("pass"))
    lines.append(f"{passed} of {len(rows)} inside their bands")
    return "\n".join(lines)
