"""Our ISO/TS 18571 against the TU Graz reference (objective-rating-metrics 1.3) on 24 varied
pairs of 200-400 samples: |delta R| <= 0.01 required (each sub-score is checked to 0.01 too)."""

from __future__ import annotations

import numpy as np
import pytest

from solver.validation import iso18571

reference_rating = pytest.importorskip("objective_rating_metrics.rating")


def _pairs():
    rng = np.random.default_rng(18571)
    out = []
    for k in range(24):
        n = int(rng.integers(200, 401))
        t = np.linspace(0.0, 1.0, n)
        kind = k % 6
        f = rng.uniform(0.5, 4.0)
        decay = rng.uniform(0.0, 4.0)
        base = np.sin(2 * np.pi * f * t) * np.exp(-decay * t)
        if kind == 0:  # scale + noise
            ref, cmp = base, rng.uniform(0.6, 1.5) * base
        elif kind == 1:  # shift
            s = rng.uniform(-0.15, 0.15)
            ref, cmp = base, np.sin(2 * np.pi * f * (t - s)) * np.exp(-decay * t)
        elif kind == 2:  # pulse vs wider pulse
            w = rng.uniform(0.05, 0.2)
            ref = np.exp(-(((t - 0.4) / w) ** 2))
            cmp = 0.9 * np.exp(-(((t - 0.45) / (1.3 * w)) ** 2))
        elif kind == 3:  # missing oscillation
            ref = np.sin(np.pi * t) ** 2 + 0.2 * np.sin(2 * np.pi * 8 * f * t)
            cmp = np.sin(np.pi * t) ** 2
        elif kind == 4:  # offset and different decay
            ref, cmp = base, base * np.exp(-t) + 0.1
        else:  # noisy comparison
            ref = base
            cmp = base + rng.normal(0.0, 0.1, n)
        if kind != 5:
            cmp = cmp + rng.normal(0.0, 0.01, n)
        out.append((ref, cmp))
    return out


def _reference(ref, cmp):
    t = np.arange(ref.size) * 1e-4
    r = reference_rating.ISO18571(np.column_stack([t, ref]), np.column_stack([t, cmp]))
    return {
        "R": r.overall_rating(-1),
        "Z": r.corridor_rating(-1),
        "EP": r.phase_rating(-1),
        "EM": r.magnitude_rating(-1),
        "ES": r.slope_rating(-1),
    }


@pytest.mark.slow
def test_matches_the_reference_on_24_pairs():
    worst = 0.0
    for ref, cmp in _pairs():
        theirs = _reference(ref, cmp)
        ours = iso18571(ref, cmp)
        for key, value in theirs.items():
            assert abs(ours[key] - value) <= 0.01, (key, ours[key], value)
        worst = max(worst, abs(ours["R"] - theirs["R"]))
    assert worst <= 0.01
