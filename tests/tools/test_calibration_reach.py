"""The reach study of tools/calibration_reach.py on models with known answers.

A fake "solver" maps parameter values to table rows by closed forms, so the one-at-a-time
reach, the ordering of the parameters that move a row and the directed search's best point
are known exactly: the reach is the value at each range end, and a monotone row's closest
approach to a band it cannot reach is at the corner of the searched box.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))

import calibration_reach as cr  # noqa: E402
from calibration_common import bounds_of  # noqa: E402

NAMES = ["muscle_g_pa", "lung_k0_pa", "heart_curve_scale"]  # log, log, log ranges
STORED = {"muscle_g_pa": 1.0e6, "lung_k0_pa": 1.0e6, "heart_curve_scale": 1.0}


def _u(name: str, v: float) -> float:
    """The position of v in its range, 0 at min, 1 at max (on the log scale of these three)."""
    lo, hi = bounds_of(name)
    return math.log(v / lo) / math.log(hi / lo)


def fake_rows(values: dict[str, float]) -> cr.Rows:
    """Two thorax rows: compression falls with muscle G and K0; heart attenuation rises with
    the heart's scale only, never reaching its band."""
    comp = 10.0 - 4.0 * _u("muscle_g_pa", values["muscle_g_pa"])
    comp -= 2.0 * _u("lung_k0_pa", values["lung_k0_pa"])
    heart = 90.0 + 5.0 * _u("heart_curve_scale", values["heart_curve_scale"])
    return {
        "max_compression_mm": {
            "value": comp, "band": [0.854, 1.586], "setup": "thorax", "valid": True,
        },
        "heart_stress_attenuation_pct": {
            "value": heart, "band": [76.2, 88.2], "setup": "thorax", "valid": True,
        },
    }  # fmt: skip


def fake_solve(values: dict[str, float], setups: tuple[str, ...]) -> cr.Rows:
    return fake_rows(values)


@pytest.fixture(scope="module")
def sweeps():
    base = fake_rows(STORED)
    return base, cr.one_at_a_time(STORED, fake_solve, base, NAMES)


def test_band_distance_inside_outside_log_and_order():
    assert cr.band_distance("heart_stress_attenuation_pct", 80.0, [76.2, 88.2]) == 0.0
    # 6 points above a band of half-width 6: one half-width
    assert cr.band_distance("heart_stress_attenuation_pct", 94.2, [76.2, 88.2]) == pytest.approx(
        1.0
    )
    # log rows: the log ratio to the nearer edge over the band's log width
    d = cr.band_distance("max_compression_mm", 1.586 * math.e, [0.854, 1.586])
    assert d == pytest.approx(1.0 / math.log(1.586 / 0.854))
    assert cr.band_distance("stage_III_order", -20.0, [0.0, math.inf]) == pytest.approx(2.0)
    assert cr.band_distance("max_compression_mm", None, [0.854, 1.586]) == math.inf


def test_scalar_rows_turn_the_order_row_into_its_smaller_margin():
    rows = [
        {"quantity": "stage_III_order", "setup": "thorax", "value": [29, 138, 88], "band": "x",
         "note": "channels"},
        {"quantity": "max_compression_mm", "setup": "thorax", "value": 9.8, "band": [0.8, 1.6],
         "note": "; the body mesh tangled (3 elements)"},
    ]  # fmt: skip
    out = cr.scalar_rows(rows)
    assert out["stage_III_order"]["value"] == -50  # heart 50 us before the right lung
    assert out["stage_III_order"]["band"] == [0.0, math.inf]
    assert out["max_compression_mm"]["valid"] is False


def test_one_at_a_time_reach_is_the_value_at_the_range_ends(sweeps):
    base, sw = sweeps
    reach = cr.reach_of("max_compression_mm", base, sw)
    u_k0 = _u("lung_k0_pa", STORED["lung_k0_pa"])
    u_g = _u("muscle_g_pa", STORED["muscle_g_pa"])
    # lowest: muscle G at its max (10 - 4 - 2 u_k0); highest: G at its min (10 - 2 u_k0)
    assert reach["lowest"] == {
        "value": pytest.approx(10.0 - 4.0 - 2.0 * u_k0),
        "parameter": "muscle_g_pa",
        "end": "max",
    }
    assert reach["highest"]["value"] == pytest.approx(10.0 - 2.0 * u_k0)
    assert reach["highest"]["parameter"] == "muscle_g_pa"
    assert reach["stored"] == pytest.approx(10.0 - 4.0 * u_g - 2.0 * u_k0)
    assert reach["in_band_one_at_a_time"] == []


def test_movers_rank_parameters_by_how_much_their_better_end_closes_the_gap(sweeps):
    base, sw = sweeps
    ranked = cr.movers("max_compression_mm", base, sw)
    assert [(n, e) for g, n, e in ranked[:2]] == [("muscle_g_pa", "max"), ("lung_k0_pa", "max")]
    assert ranked[0][0] > ranked[1][0] > 0.0
    assert ranked[2][0] == pytest.approx(0.0)  # the heart's scale does not move compression


def test_directed_search_ends_at_the_corner_when_the_band_is_out_of_reach(sweeps):
    base, sw = sweeps

    out = cr.directed_search(
        "max_compression_mm", STORED, base, sw, fake_rows, dims=2, popsize=6, maxiter=40
    )
    assert out["searched"] == ["muscle_g_pa", "lung_k0_pa"]
    assert not out["in_band"]
    # the closest approach is the box's corner, G and K0 at their maxima: 10 - 4 - 2 = 4 mm
    assert out["best_value"] == pytest.approx(4.0, abs=0.05)
    assert sorted(out["at_range_end"]) == ["lung_k0_pa=max", "muscle_g_pa=max"]
    # what the row's best costs the set-up's other rows: the heart row there, unchanged
    heart = 90.0 + 5.0 * _u("heart_curve_scale", STORED["heart_curve_scale"])
    assert out["others_at_best"] == {
        "heart_stress_attenuation_pct": {"value": pytest.approx(heart), "in_band": False}
    }


def test_directed_search_finds_a_band_the_box_contains(sweeps):
    base, sw = sweeps

    def value(v):  # a compression that reaches 1.2 mm inside the box
        g, k0 = _u("muscle_g_pa", v["muscle_g_pa"]), _u("lung_k0_pa", v["lung_k0_pa"])
        return 3.0 - 2.5 * g - 0.5 * k0, True

    def solve(values, setups):
        rows = fake_rows(values)
        rows["max_compression_mm"]["value"] = value(values)[0]
        return rows

    b = solve(STORED, ())
    s = cr.one_at_a_time(STORED, solve, b, NAMES)
    out = cr.directed_search(
        "max_compression_mm", STORED, b, s, lambda v: solve(v, ()), dims=2, maxiter=10
    )
    assert out["in_band"]
    assert 0.854 <= out["best_value"] <= 1.586


def test_a_tangled_reading_is_never_in_band(sweeps):
    base, sw = sweeps

    def tangled(v):  # in the band by value, but read from a tangled mesh
        rows = fake_rows(v)
        rows["max_compression_mm"].update(value=1.2, valid=False)
        return rows

    out = cr.directed_search("max_compression_mm", STORED, base, sw, tangled, dims=1, maxiter=1)
    assert not out["in_band"]
    assert out["best_distance"] == math.inf


def test_the_record_is_strict_json(tmp_path, monkeypatch):
    monkeypatch.setattr(cr, "RECORD", tmp_path / "reach.json")
    cr.write_record({"band": [0.0, math.inf], "x": float("nan"), "n": [1, np.float64(2.5)]})

    def refuse(name):
        raise ValueError(name)  # NaN / Infinity are not JSON (RFC 8259)

    rec = json.loads(cr.RECORD.read_text(), parse_constant=refuse)
    assert rec == {"band": [0.0, None], "x": None, "n": [1, 2.5]}


def test_a_peak_is_real_only_if_the_bfd_springs_back_after_it():
    t = np.arange(0.0, 3000.0, 1.0)
    pulse = 45.0 * np.sin(np.pi * np.minimum(t, 2200.0) / 2200.0)  # peak at 1100, then falls
    assert cr.springs_back(pulse, t)
    rising = 40.0 + 2e-3 * t  # still rising at the window's end
    assert not cr.springs_back(rising, t)
    plateau = np.minimum(t, 1100.0) * 0.04 - 0.001 * np.maximum(t - 1100.0, 0.0)
    # 44 mm at 1100 us, then 0.5 mm (1.1 %) down in 500 us: a plateau, not the test's spring-back
    assert not cr.springs_back(plateau, t)
