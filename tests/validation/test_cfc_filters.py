"""CFC filter after SAE J211-1: coefficients, -3 dB point, zero phase, ends, any class."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from solver.signal.filters import (
    cfc_coefficients,
    cfc_filter,
    j211_coefficients,
    minus_3db_frequency_hz,
)

DT = 1e-6  # 1 MHz sampling


@pytest.mark.parametrize("cfc", [60, 180, 600, 1000, 10000, 37.5])
def test_scipy_design_equals_the_j211_formula(cfc):
    b, a = cfc_coefficients(cfc, DT)
    bj, aj = j211_coefficients(cfc, DT)
    np.testing.assert_allclose(b, bj, rtol=1e-10)
    np.testing.assert_allclose(a, aj, rtol=1e-10)


def _gain(cfc, f_hz, n=400_000):
    t = np.arange(n) * DT
    x = np.sin(2 * np.pi * f_hz * t)
    y = cfc_filter(x, DT, cfc)
    core = slice(n // 4, 3 * n // 4)
    return np.sqrt(np.mean(y[core] ** 2) / np.mean(x[core] ** 2))


@pytest.mark.parametrize("cfc", [1000, 10000])
def test_minus_3db_point(cfc):
    """-3 dB at 2.0775 (sqrt2 - 1)^(1/4) CFC = 1.667 CFC (1.665 kHz at CFC 1000, 1 MHz), within
    0.5 %; -6 dB at the design frequency 2.0775 CFC. Tolerance 0.002 on the gain."""
    f3 = minus_3db_frequency_hz(cfc, DT)
    assert f3 == pytest.approx(1.6667 * cfc, rel=5e-3)
    if cfc == 1000:
        assert f3 == pytest.approx(1665.0, abs=3.0)
    assert _gain(cfc, f3) == pytest.approx(10 ** (-3 / 20), abs=2e-3)
    assert _gain(cfc, 2.0775 * cfc) == pytest.approx(0.5, abs=2e-3)
    assert _gain(cfc, 0.1 * cfc) == pytest.approx(1.0, abs=2e-3)
    # the wrong design butter(2, CFC) would be -6 dB at CFC itself: ours is far from that
    assert _gain(cfc, cfc) > 0.9


def test_wrong_design_differs():
    b_bad, a_bad = signal.butter(2, 1000, fs=1 / DT)
    b, a = cfc_coefficients(1000, DT)
    assert not np.allclose(b, b_bad)


def test_zero_phase_and_symmetry():
    n = 4001
    t = np.arange(n) * DT
    x = np.exp(-(((t - 2e-3) / 1e-4) ** 2))  # symmetric pulse at 2 ms
    y = cfc_filter(x, DT, 1000)
    assert int(np.argmax(y)) == int(np.argmax(x))
    np.testing.assert_allclose(y, y[::-1], atol=1e-8)  # symmetric input stays symmetric
    s = np.sin(2 * np.pi * 300 * t)
    ys = cfc_filter(s, DT, 1000)
    lag = np.argmax(np.correlate(ys[500:-500], s[500:-500], "full")) - (n - 1000 - 1)
    assert lag == 0


def test_end_behaviour():
    """Constant and ramp pass unchanged to 1e-9 and 1e-7 relative (odd padding); a step does not
    ring beyond the small overshoot of the two-pass Butterworth, and the ends keep their levels."""
    n = 8000
    t = np.arange(n) * DT
    np.testing.assert_allclose(cfc_filter(np.full(n, 3.0), DT, 600), 3.0, rtol=1e-9)
    ramp = 5.0 + 2e3 * t
    np.testing.assert_allclose(cfc_filter(ramp, DT, 600), ramp, rtol=1e-7)
    y = cfc_filter(np.where(t > 1e-3, 1.0, 0.0), DT, 1000)
    assert abs(y[0]) < 1e-6 and abs(y[-1] - 1.0) < 1e-6
    assert y.max() < 1.1 and y.min() > -0.1


def test_missing_samples_and_bad_classes():
    x = np.sin(np.arange(1000) / 50.0)
    x[100:110] = np.nan
    y = cfc_filter(x, DT, 10000)
    assert np.isnan(y[100:110]).all() and np.isfinite(y[:100]).all()
    with pytest.raises(ValueError, match="positive"):
        cfc_filter(x, DT, -1)
    with pytest.raises(ValueError, match="needs sampling above"):
        cfc_filter(x, DT, 300_000)  # 2.0775 CFC above Nyquist
    assert math.isfinite(minus_3db_frequency_hz(60))
