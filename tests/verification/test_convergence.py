"""PHYSICS.md 5.8: halving every element size (mesh_scale 0.5 against 1) on the paper's case.

BFD peak and the muscle layer's maximum compression change by under 2 %. VClocal,max is
reported beside them (it is a product of a derivative and a small compression, and does not
yet converge to 2 %: docs/SOLVER.md, known limits).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from solver import parse_spec, simulate

pytestmark = pytest.mark.slow  # the paper case at mesh_scale 0.5

SPEC = Path(__file__).resolve().parents[2] / "examples" / "paper_b1.json"


@pytest.fixture(scope="module")
def pair():
    out = {}
    for scale in (1.0, 0.5):
        data = json.loads(SPEC.read_text())
        data["solver"]["mesh_scale"] = scale
        out[scale] = simulate(parse_spec(data)).summary
    return out


def test_bfd_peak_converges_within_2_pct(pair):
    coarse, fine = pair[1.0]["bfd"]["peak_mm"], pair[0.5]["bfd"]["peak_mm"]
    assert abs(coarse - fine) / fine < 0.02


def test_max_compression_converges_within_2_pct(pair):
    coarse = pair[1.0]["vc_local"]["max_compression_mm"]
    fine = pair[0.5]["vc_local"]["max_compression_mm"]
    assert abs(coarse - fine) / fine < 0.02
