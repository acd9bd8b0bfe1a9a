"""A result as one CSV row: every leaf of the summary JSON, the header its JSON pointer."""

from __future__ import annotations

import csv
import io
import json
from typing import Any

RESULT_FORMATS = ("json", "csv")


def _escape(key: str) -> str:
    return key.replace("~", "~0").replace("/", "~1")  # RFC 6901


def leaves(node: Any, pointer: str = "") -> list[tuple[str, Any]]:
    """``(JSON pointer, value)`` of every leaf (number, string, bool, null, empty container)."""
    if isinstance(node, dict) and node:
        return [kv for k, v in node.items() for kv in leaves(v, f"{pointer}/{_escape(str(k))}")]
    if isinstance(node, list) and node:
        return [kv for i, v in enumerate(node) for kv in leaves(v, f"{pointer}/{i}")]
    return [(pointer, node)]


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return value
    if isinstance(value, (dict, list)):
        return json.dumps(value)
    return repr(value) if isinstance(value, float) else str(value)


def summary_csv(summary: dict[str, Any]) -> str:
    """A header row of JSON pointers and one row of values (null: an empty cell)."""
    pairs = leaves(summary)
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow([p for p, _ in pairs])
    writer.writerow([_cell(v) for _, v in pairs])
    return out.getvalue()
