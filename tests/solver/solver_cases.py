"""The paper's specs for tests, and runs of them computed once per test session."""

from __future__ import annotations

import copy
import json
from pathlib import Path

from solver import simulate
from solver.spec import parse_spec

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def paper_spec(name: str = "paper_b1", **changes) -> dict:
    """The paper's spec as a dict, with nested changes given as ``section={...}``."""
    spec = json.loads((EXAMPLES / f"{name}.json").read_text())
    for section, values in changes.items():
        if isinstance(values, dict) and isinstance(spec.get(section), dict):
            spec[section].update(copy.deepcopy(values))
        else:
            spec[section] = copy.deepcopy(values)
    return spec


_CACHE: dict[str, object] = {}


def run_cached(key: str, spec: dict):
    if key not in _CACHE:
        _CACHE[key] = simulate(parse_spec(spec))
    return _CACHE[key]
