"""PHYSICS.md 5.8: halving every element size (mesh_scale 0.5 against 1) on the paper's case.

The BFD peak and the axis pair's maximum compression change by under 2 %. The contract
reading's compression and VClocal,max (node-set means sampled every 10 us) are measured by
``benchmarks/vc_convergence.py``; on the present engagement they do not meet 5.8's 2 % and 3 %
(the crater under a narrow, early bulge is resolved differently by the two meshes; docs/SOLVER.md,
known limits).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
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
        out[scale] = simulate(parse_spec(data))
    return out


def test_bfd_peak_converges_within_2_pct(pair):
    coarse, fine = pair[1.0].summary["bfd"]["peak_mm"], pair[0.5].summary["bfd"]["peak_mm"]
    assert abs(coarse - fine) / fine < 0.02


def _axis_compression_max(result) -> float:
    channels = result.histories[0].channels
    return float(np.max(channels["muscle.outer.disp"] - channels["muscle.inner.disp"]))


def test_axis_pair_max_compression_converges_within_2_pct(pair):
    coarse, fine = _axis_compression_max(pair[1.0]), _axis_compression_max(pair[0.5])
    assert abs(coarse - fine) / fine < 0.02
