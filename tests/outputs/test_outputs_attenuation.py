"""Attenuation percentages on synthetic pulses with known peak ratios (exact to 1e-9)."""

import json

import numpy as np
import pytest

from solver.outputs.attenuation import ATTENUATION_QUANTITIES, attenuation_summary

T_US = np.arange(0.0, 400.0, 0.5)


def pulse(peak: float, t_peak_us: float, width_us: float = 15.0) -> np.ndarray:
    """A positive Gaussian lobe of height ``peak`` followed by a smaller negative lobe."""
    pos = np.exp(-(((T_US - t_peak_us) / width_us) ** 2))
    neg = -0.3 * np.exp(-(((T_US - t_peak_us - 3 * width_us) / width_us) ** 2))
    return peak * (pos + neg)


def body_channels() -> dict[str, np.ndarray]:
    return {
        "sternum.front.pressure": pulse(10e6, 40.0),
        "sternum.back.pressure": pulse(3.93e6, 50.0),
        "costal_cartilage.front.pressure": pulse(5e6, 38.0),
        "costal_cartilage.back.pressure": pulse(4e6, 45.0),
        "sternum_soft.front.pressure": pulse(2e6, 30.0),
        "sternum_soft.back.pressure": pulse(1.5e6, 35.0),
        "costal_soft.front.pressure": pulse(3e6, 30.0),
        "costal_soft.back.pressure": pulse(2.7e6, 35.0),
        "rib.stress": np.abs(pulse(20e6, 60.0)),
        "right_lung.stress": np.abs(pulse(20e6 * (1 - 0.653), 80.0)),
        "heart.stress": np.abs(pulse(20e6 * (1 - 0.822), 100.0)),
    }


def test_known_peak_ratios():
    a = attenuation_summary(body_channels())
    assert a["sternum_back_to_front_pressure_pct"] == pytest.approx(39.3, abs=1e-9)
    assert a["costal_cartilage_pressure_attenuation_pct"] == pytest.approx(20.0, abs=1e-9)
    assert a["sternum_soft_tissue_back_to_front_pressure_pct"] == pytest.approx(75.0, abs=1e-9)
    assert a["costal_soft_tissue_back_to_front_pressure_pct"] == pytest.approx(90.0, abs=1e-9)
    assert a["right_lung_stress_attenuation_pct"] == pytest.approx(65.3, abs=1e-9)
    assert a["heart_stress_attenuation_pct"] == pytest.approx(82.2, abs=1e-9)
    assert set(a["definitions"]) == set(ATTENUATION_QUANTITIES)
    json.dumps(a, allow_nan=False)


def test_missing_body_channels_give_none():
    assert attenuation_summary({"bfd": np.zeros(5), "projectile.velocity": np.ones(5)}) is None


def test_partly_missing_channels_give_none_for_those_quantities():
    ch = body_channels()
    del ch["heart.stress"]
    a = attenuation_summary(ch)
    assert a["heart_stress_attenuation_pct"] is None
    assert a["right_lung_stress_attenuation_pct"] == pytest.approx(65.3, abs=1e-9)


def test_no_compressive_front_pressure_is_undefined_and_no_back_pressure_is_zero():
    ch = body_channels()
    ch["sternum.front.pressure"] = -np.abs(ch["sternum.front.pressure"])
    ch["costal_cartilage.back.pressure"] = np.zeros_like(T_US)
    a = attenuation_summary(ch)
    assert a["sternum_back_to_front_pressure_pct"] is None
    assert a["costal_cartilage_pressure_attenuation_pct"] == pytest.approx(100.0)
