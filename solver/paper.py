"""``babt paper``: the model against the paper's numbers for its three set-ups, side by side.

The three specs ship with the package (``solver/data/paper_specs``, copies of the paper's
set-ups); the targets are the project's own copy (``solver/data/paper_targets.json``).
"""

from __future__ import annotations

from typing import Any

from .model import simulate
from .outputs.paper_compare import PAPER_SPEC_FILES, compare_with_paper, load_paper_specs
from .spec import parse_spec

__all__ = ["PAPER_SPEC_FILES", "format_paper_table", "paper_summaries", "paper_table"]


def paper_summaries() -> dict[str, dict[str, Any]]:
    """Run the paper's three set-ups and return their summaries by set-up name."""
    return {name: simulate(parse_spec(data)).summary for name, data in load_paper_specs().items()}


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
