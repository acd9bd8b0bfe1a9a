"""The filling stage's rule (tools/calibration_tissue.py: calibrate_filling), on a constructed
block: only untangled runs count, and the best untangled one is kept.

The constructed block tangles below a threshold G* and reads a deep (tangled) indentation there;
above it the indentation falls as G rises, as the solver's block does (docs/SOLVER.md). The
stage must then return the smallest untangled G to within its bisection's resolution, never a
tangled reading however close to the target, and say in its record that the band is missed.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))

import calibration_tissue as ct  # noqa: E402

G_STAR = 1.46e6  # the constructed tangling threshold (Pa)


def constructed_reading(base, g_pa):
    valid = g_pa >= G_STAR
    # untangled: indentation falls with G (15 mm at G*); tangled: near the paper's 59 mm
    ind = 15.0 * (G_STAR / g_pa) ** 0.2 if valid else 59.0
    return {
        "g_pa": g_pa,
        "indentation_mm": ind,
        "indentation_time_us": 400.0,
        "bfd_peak_mm": 10.0,
        "tangled_elements_max": 0 if valid else 5,
        "tangled_first_seen_us": None if valid else 500.0,
        "valid": valid,
    }


def test_the_softest_untangled_filling_is_kept(monkeypatch):
    monkeypatch.setattr(ct, "filling_reading", constructed_reading)
    found, checks = ct.calibrate_filling({})
    g = found["filling_g_pa"]
    lo, hi = ct.bounds_of("filling_g_pa")
    # the grid's log step is (hi/lo)^(1/(n-1)); the bisections shrink it 2^k times
    step = math.log(hi / lo) / (ct.FILLING_GRID - 1) / 2**ct.FILLING_BISECTIONS
    assert G_STAR <= g <= G_STAR * math.exp(step) * (1 + 1e-12)
    assert checks["best_untangled"]["valid"] and checks["best_untangled"]["g_pa"] == g
    assert not checks["in_band"]  # 15 mm against 52.7-66.1
    assert len(checks["grid"]) == ct.FILLING_GRID
    assert len(checks["threshold_probes"]) == ct.FILLING_BISECTIONS
    # the tangled readings sat on the target and were not taken
    assert any(not r["valid"] and r["indentation_mm"] == 59.0 for r in checks["grid"])


def test_a_block_that_tangles_everywhere_is_an_error(monkeypatch):
    def always_tangled(base, g_pa):
        return {**constructed_reading(base, 1.0), "g_pa": g_pa}  # every G reads as tangled

    monkeypatch.setattr(ct, "filling_reading", always_tangled)
    with pytest.raises(RuntimeError, match="tangles at every G"):
        ct.calibrate_filling({})


def test_the_band_is_the_paper_tables():
    assert ct.INDENT_BAND_MM == pytest.approx((0.9 * 58.52, 1.1 * 60.08))
    assert ct.INDENT_TARGET_MM == pytest.approx(0.5 * (58.52 + 60.08))
