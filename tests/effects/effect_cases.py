"""Small, fast runs of the paper's thorax case for the effect mechanism tests."""

from __future__ import annotations

import json
from pathlib import Path

from solver import simulate
from solver.spec import parse_spec, with_effects

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
FAST_SOLVER = {"t_end_us": 800.0, "output_interval_us": 1.0, "mesh_scale": 2.0}
DIAGNOSTIC_CHANNELS = ("bfd", "right_lung.pressure", "heart.pressure", "sternum.accel")

_RUNS: dict[str, object] = {}


def fast_spec(**solver):
    data = json.loads((EXAMPLES / "paper_b1.json").read_text())
    data["solver"].update(FAST_SOLVER, **solver)
    return parse_spec(data)


def run_fast(effects: list[tuple[str, dict[str, float]]] | None = None):
    """The fast thorax case with effects, cached for the session by the effects' JSON."""
    key = json.dumps(effects or [], sort_keys=True)
    if key not in _RUNS:
        spec = fast_spec()
        if effects:
            spec = with_effects(spec, effects)
        _RUNS[key] = simulate(spec)
    return _RUNS[key]


def probe_params(effect, fraction: float = 0.25) -> dict[str, float]:
    """Each parameter whose default is at a bound moved ``fraction`` of its range from it."""
    out = {}
    for p in effect.params:
        if p.default == p.min:
            out[p.name] = p.default + fraction * (p.max - p.min)
        elif p.default == p.max:
            out[p.name] = p.default - fraction * (p.max - p.min)
    return out
