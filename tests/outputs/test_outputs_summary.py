"""summarize(): the RESULT.md parts from histories, JSON-ready for every set-up."""

import json
import math

import numpy as np
import pytest

from solver.outputs import summarize
from solver.result import Histories

DT_S = 0.5e-6
N = 3185  # 0 to 1592 us
T_S = DT_S * np.arange(N)


def rise_and_plateau(peak_m: float, t_peak_s: float) -> np.ndarray:
    """0 -> peak at t_peak (sin^2 rise), then held: a BFD-like curve with its max at t_peak."""
    x = np.clip(T_S / t_peak_s, 0.0, 1.0)
    y = peak_m * np.sin(0.5 * np.pi * x) ** 2
    y[T_S > t_peak_s] -= 1e-4 * (T_S[T_S > t_peak_s] - t_peak_s) / T_S[-1]  # slight relaxation
    return y


def pulse(peak: float, t_s: float, width_s: float = 15e-6) -> np.ndarray:
    return peak * np.exp(-(((T_S - t_s) / width_s) ** 2))


def thorax_histories() -> Histories:
    period = 200e-6
    d = np.where(T_S < period, 1.22e-3 * np.sin(np.pi * T_S / period) ** 2, 0.0)
    ch = {
        "bfd": rise_and_plateau(0.045, 1150e-6),
        "projectile.velocity": 865.2 * np.exp(-T_S / 20e-6),
        "muscle.outer.disp": d + 1e-3 * T_S / T_S[-1],
        "muscle.inner.disp": 1e-3 * T_S / T_S[-1],
        "sternum.front.pressure": pulse(10e6, 40e-6),
        "sternum.back.pressure": pulse(3.93e6, 50e-6),
        "costal_cartilage.front.pressure": pulse(5e6, 38e-6),
        "costal_cartilage.back.pressure": pulse(4e6, 45e-6),
        "rib.stress": pulse(20e6, 60e-6, 200e-6),
        "right_lung.pressure": pulse(16.57e6, 60e-6),
        "right_lung.stress": pulse(6.94e6, 80e-6, 200e-6),
        "heart.pressure": pulse(3e6, 85e-6),
        "heart.stress": pulse(3.56e6, 100e-6, 200e-6),
        "sternum.disp": 1e-3 * (0.02 * (T_S * 1e6) + 0.01 * np.exp(0.01 * T_S * 1e6)),
    }
    return Histories(0.0, DT_S, ch)


def test_thorax_summary_is_complete_and_json_safe():
    s = summarize(thorax_histories(), site_preset="am50_right_anterior", d0_mm=33.71)
    json.dumps(s, allow_nan=False)
    assert set(s) == {"bfd", "attenuation", "vc_local", "peaks", "stages", "fits"}
    assert s["bfd"]["peak_mm"] == pytest.approx(45.0, rel=1e-9)
    assert s["bfd"]["time_to_peak_us"] == pytest.approx(1150.0, abs=0.5)
    assert "indentation_mm" not in s["bfd"]
    assert s["bfd"]["context"]["nij_0101_06_clay_bfd_limit_mm"] == 44.0
    assert s["attenuation"]["sternum_back_to_front_pressure_pct"] == pytest.approx(39.3)
    v = s["vc_local"]
    assert v["max_compression_mm"] == pytest.approx(1.22, rel=1e-6)
    assert v["time_of_max_velocity_us"] == pytest.approx(50.0, abs=0.5)
    assert 0.0 < v["risk"]["p_ais4_plus"] < 0.25
    assert [th["exceeded"] for th in v["risk"]["thresholds"]] == [False, False]
    assert set(s["peaks"]) == set(thorax_histories().channels)
    assert s["peaks"]["right_lung.pressure"]["unit"] == "Pa"
    assert s["stages"]["IV"] == {"start_us": 72.0, "end_us": 1592.0}
    assert s["fits"]["sternum.disp"]["converged"]
    assert s["fits"]["sternum.disp"]["coefficients"]["b"]["value"] == pytest.approx(0.02, rel=1e-4)
    assert {"rib.stress", "right_lung.stress", "heart.stress"} <= set(s["fits"])


def test_free_standing_has_no_body_outputs():
    h = Histories(0.0, DT_S, {"bfd": rise_and_plateau(0.045, 1150e-6)})
    s = summarize(h, site_preset="free_standing_frame", d0_mm=None)
    assert s["attenuation"] is None and s["vc_local"] is None and s["fits"] == {}
    json.dumps(s, allow_nan=False)


def test_filling_block_reports_indentation():
    ch = {
        "bfd": rise_and_plateau(0.062, 1100e-6),
        "filling.surface.disp": rise_and_plateau(0.0585, 1200e-6),
    }
    s = summarize(Histories(0.0, DT_S, ch), site_preset="filling_block", d0_mm=None)
    assert s["bfd"]["indentation_mm"] == pytest.approx(58.5, rel=1e-9)
    assert s["bfd"]["indentation_time_us"] == pytest.approx(1200.0, abs=0.5)
    assert s["peaks"]["filling.surface.disp"]["unit"] == "m"
    s_missing = summarize(
        Histories(0.0, DT_S, {"bfd": ch["bfd"]}), site_preset="filling_block", d0_mm=None
    )
    assert s_missing["bfd"]["indentation_mm"] is None


def test_non_finite_values_become_none_and_user_windows_apply():
    h = thorax_histories()
    h.channels["heart.pressure"][10] = np.inf
    s = summarize(
        h, site_preset="am50_right_anterior", d0_mm=33.71, stage_windows_us={"III": (30, 70)}
    )
    text = json.dumps(s, allow_nan=False)
    assert "NaN" not in text and "Infinity" not in text
    assert s["peaks"]["heart.pressure"]["max"] is None
    assert s["stages"]["III"] == {"start_us": 30.0, "end_us": 70.0}
    assert s["fits"]["sternum.disp"]["window_us"] == [30.0, 70.0]
    assert all(not (isinstance(x, float) and math.isnan(x)) for x in s["bfd"].values())


def test_unknown_risk_curve_raises():
    with pytest.raises(ValueError):
        summarize(
            thorax_histories(), site_preset="am50_right_anterior", d0_mm=33.71, risk_curve="x"
        )
