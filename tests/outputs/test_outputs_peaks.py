"""Peaks and first peak on constructed curves."""

import numpy as np
import pytest

from solver.outputs.peaks import channel_peaks, first_peak_index, local_maxima

T_US = np.arange(0.0, 100.0, 0.5)


def bump(height: float, t_us: float, width_us: float = 3.0) -> np.ndarray:
    return height * np.exp(-(((T_US - t_us) / width_us) ** 2))


def test_first_peak_skips_small_ripples_and_precedes_the_max():
    # ripple at 10 us (5 % of max: below the 10 % threshold), first peak 0.5 at 30 us,
    # maximum 1.0 at 60 us, minimum -0.3 at 80 us
    y = bump(0.05, 10.0) + bump(0.5, 30.0) + bump(1.0, 60.0) - bump(0.3, 80.0)
    p = channel_peaks(T_US, y, "Pa")
    assert p["max"] == pytest.approx(1.0, rel=1e-6) and p["t_max_us"] == 60.0
    assert p["min"] == pytest.approx(-0.3, rel=1e-6) and p["t_min_us"] == 80.0
    assert p["first_peak"] == pytest.approx(0.5, rel=1e-6) and p["t_first_peak_us"] == 30.0
    assert p["unit"] == "Pa"
    # onset: first sample above 10 % of the max, on the rise of the 30 us bump
    t_on = 30.0 - 3.0 * np.sqrt(np.log(0.5 / 0.1))
    assert p["t_onset_us"] == pytest.approx(t_on, abs=0.5)


def test_a_ripple_just_above_threshold_is_the_first_peak():
    y = bump(0.11, 10.0) + bump(1.0, 60.0)
    p = channel_peaks(T_US, y, "m")
    assert p["t_first_peak_us"] == 10.0


def test_plateau_counts_once_at_its_start():
    y = np.array([0.0, 1.0, 2.0, 2.0, 2.0, 1.0, 3.0, 0.0])
    assert list(local_maxima(y)) == [2, 6]
    assert first_peak_index(y) == 2


def test_monotonic_rise_has_its_first_peak_at_the_max():
    y = np.linspace(0.0, 1.0, 50)
    assert first_peak_index(y) == 49
    y_fall = np.linspace(1.0, 0.0, 50)
    assert first_peak_index(y_fall) == 0


def test_non_positive_channel_has_no_first_peak():
    p = channel_peaks(T_US, -bump(1.0, 50.0) - 0.1, "Pa")
    assert p["first_peak"] is None and p["t_first_peak_us"] is None and p["t_onset_us"] is None
    assert p["min"] == pytest.approx(-1.1, rel=1e-6) and p["t_min_us"] == 50.0


def test_non_finite_channel_reports_none():
    y = bump(1.0, 50.0)
    y[3] = np.nan
    p = channel_peaks(T_US, y, "Pa")
    assert all(p[k] is None for k in ("max", "t_max_us", "min", "first_peak"))
