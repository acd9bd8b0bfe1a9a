"""The hidden-effect protocol (VALIDATION.md 6) on scalar-only data: a measurement of numbers,
not curves, read from the paper's thorax case plus a hidden ``armor_body_gap`` (6 mm, not told
to the diagnosis), solved at mesh_scale 0.5 while the diagnosis runs at 1.0, each value with a
stated sigma (a few per cent of it) and noise of that sigma drawn with a fixed seed. The
diagnosis from the baseline must rank the hidden effect first, its interval must hold the
hidden gap, every scalar's |z| must fall to within 3 after it, and the null case (the same
numbers without the effect) must recommend nothing. Slow: about 40 solves of the thorax case.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from solver import simulate
from solver.spec import parse_spec, spec_sha256, with_effects
from solver.validation.channelset import ChannelSet
from solver.validation.diagnosis.diagnose import diagnose
from solver.validation.diagnosis.synthetic import synthetic_scalars

pytestmark = pytest.mark.slow
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
HIDDEN = ("armor_body_gap", {"gap_mm": 6.0})
CANDIDATES = ["armor_body_gap", "cavity_gaps", "trauma_pad", "tissue_viscoelasticity"]
# what a test report of the thorax gives, and the relative sigma it states [A]
REPORTED = {
    "/bfd/peak_mm": 0.03,
    "/bfd/time_to_peak_us": 0.03,
    "/vc_local/max_compression_mm": 0.05,
    "/vc_local/vc_max_m_s": 0.05,
    "/vc_local/time_of_max_compression_us": 0.03,
    "/peaks/right_lung.pressure/max": 0.05,
    "/peaks/heart.pressure/max": 0.05,
    "/peaks/sternum.accel/max": 0.05,
}
_SOLVES: dict[str, object] = {}


def spec(mesh_scale: float, effects=None):
    data = json.loads((EXAMPLES / "paper_b1.json").read_text())
    data["solver"]["mesh_scale"] = mesh_scale
    s = parse_spec(data)
    return with_effects(s, effects) if effects else s


def solve(s):
    """``simulate(s)`` (summary and histories), cached for the session by the spec's hash."""
    key = spec_sha256(s)
    if key not in _SOLVES:
        _SOLVES[key] = simulate(s)
    return _SOLVES[key]


def scalar_measurement(effects, seed: int) -> ChannelSet:
    truth = solve(spec(0.5, effects))
    source = "the model at mesh_scale 0.5" + (" with a hidden effect" if effects else "")
    targets = [
        {"name": p.strip("/").replace("/", "_"), "setup": "thorax", "pointer": p, "rel_sigma": rel}
        for p, rel in REPORTED.items()
    ]
    return synthetic_scalars({"thorax": truth}, targets, seed=seed, source=source)


def test_a_hidden_effect_is_found_from_scalars_alone():
    measurement = scalar_measurement([HIDDEN], seed=7)
    report = diagnose(spec(1.0), measurement, candidates=CANDIDATES, solve=solve)
    assert report["significant"], report["verdict"]
    assert report["n_samples"] == len(REPORTED)
    top = report["ranking"][0]
    assert top["effect"] == HIDDEN[0] and top["kind"] == "physical", report["verdict"]
    assert "physical" in report["verdict"]
    lo, hi = top["param_intervals"]["gap_mm"]
    assert lo <= HIDDEN[1]["gap_mm"] <= hi, (top["params"], top["param_intervals"])
    before = {e["name"]: e["z"] for e in report["baseline"]["scalars"]}
    after = {e["name"]: e["z"] for e in top["scalars"]}
    assert sum(z * z for z in after.values()) < 0.2 * sum(z * z for z in before.values())
    assert all(abs(z) <= 3.0 for z in after.values()), after
    assert report["unexplained"] is None


def test_no_hidden_effect_recommends_nothing():
    measurement = scalar_measurement(None, seed=8)
    report = diagnose(spec(1.0), measurement, candidates=CANDIDATES[:2], solve=solve)
    assert not report["significant"], report["verdict"]
