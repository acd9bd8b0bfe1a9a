"""Metrics on curves with known answers: RMSE, NRMSE, peaks, Sprague-Geers, ISO/TS 18571."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver.validation import curve_metrics, iso18571, sprague_geers
from solver.validation.iso18571 import grade
from solver.validation.metrics import nrmse_pct, peak_errors, rmse


def _t(n=400):
    return np.linspace(0.0, 400e-6, n)


def _curve(t):
    return np.sin(np.pi * t / t[-1]) ** 2 * np.exp(-t / 3e-4)


def test_rmse_nrmse_and_peaks_known_values():
    t = _t()
    test = _curve(t)
    model = test + 0.1
    assert rmse(model, test) == pytest.approx(0.1, rel=1e-12)
    span = test.max() - test.min()
    assert nrmse_pct(model, test) == pytest.approx(10.0 / span, rel=1e-12)
    scaled = 1.2 * test
    pk = peak_errors(t, scaled, test)
    assert pk["peak_error_pct"] == pytest.approx(20.0, rel=1e-12)
    assert pk["peak_time_error_us"] == 0.0
    neg = -test
    pk = peak_errors(t, -1.5 * test, neg)  # model's negative peak 50 % deeper
    assert pk["negative_peak_error_pct"] == pytest.approx(50.0, rel=1e-12)
    assert peak_errors(t, -0.5 * test, neg)["negative_peak_error_pct"] == pytest.approx(-50.0)
    shifted = np.roll(test, 10)
    assert peak_errors(t, shifted, test)["peak_time_error_us"] == pytest.approx(
        10 * (t[1] - t[0]) * 1e6, rel=1e-9
    )


def test_sprague_geers_known_answers():
    t = _t()
    m = _curve(t)
    sg = sprague_geers(m, m)
    assert sg["M"] == pytest.approx(0.0, abs=1e-12) and sg["P"] == pytest.approx(0.0, abs=1e-6)
    sg = sprague_geers(1.3 * m, m)  # pure scale: M = 0.3, P = 0
    assert sg["M"] == pytest.approx(0.3, rel=1e-12) and sg["P"] == pytest.approx(0.0, abs=1e-6)
    assert sg["C"] == pytest.approx(0.3, rel=1e-6)
    # quarter-period shift of a whole number of sine periods: cos(phase) = 0 -> P = 1/2
    x = np.linspace(0, 4 * np.pi, 4000, endpoint=False)
    sg = sprague_geers(np.cos(x), np.sin(x))
    assert sg["M"] == pytest.approx(0.0, abs=1e-9) and sg["P"] == pytest.approx(0.5, abs=1e-9)


def test_iso_identical_curves_score_one():
    t = _t()
    r = iso18571(_curve(t), _curve(t))
    assert r["R"] == 1.0 and r["Z"] == 1.0 and r["EP"] == 1.0 and r["EM"] == 1.0
    assert r["ES"] == 1.0 and r["grade"] == "excellent" and r["shift_samples"] == 0


def test_iso_pure_shift_is_caught_by_the_phase_search():
    n = 400
    t = _t(n)
    ref = _curve(t)
    lag = 12
    cmp = np.concatenate([np.zeros(lag), ref[:-lag]])  # the model is 12 samples late
    r = iso18571(ref, cmp)
    assert r["shift_samples"] == lag
    assert r["EP"] == pytest.approx((0.2 * n - lag) / (0.2 * n), rel=1e-12)
    assert r["EM"] > 0.99 and r["ES"] > 0.98  # after the shift the curves coincide
    early = iso18571(ref, np.concatenate([ref[lag:], np.zeros(lag)]))
    assert early["shift_samples"] == -lag


def test_iso_pure_scale_is_caught_by_the_magnitude_term():
    # a step: time warping cannot help a scaled plateau, so eps_mag = 0.2 exactly and
    # EM = (0.5 - 0.2) / 0.5 = 0.6; the slope scales too: ES = (2 - 0.2) / 2 = 0.9
    step = np.where(np.arange(300) >= 150, 1.0, 0.0)
    r = iso18571(step, 1.2 * step)
    assert r["EP"] == 1.0 and r["shift_samples"] == 0
    assert r["EM"] == pytest.approx(0.6, abs=1e-12)
    assert r["ES"] == pytest.approx(0.9, abs=1e-12)
    # a smooth pulse: warping helps a little, but the magnitude score still falls with the scale
    t = _t()
    ref = _curve(t)
    ems = [iso18571(ref, s * ref)["EM"] for s in (1.0, 1.1, 1.2, 1.4)]
    assert ems[0] == 1.0 and all(a > b for a, b in zip(ems, ems[1:], strict=False))
    r = iso18571(ref, 1.2 * ref)
    assert r["EP"] == 1.0
    # corridor: |d| = 0.2 |ref| <= 0.5 max|ref|; score ((0.5 M - 0.2|r|)/(0.45 M))^2 per sample
    m = ref.max()
    d = 0.2 * np.abs(ref)
    z = np.where(d < 0.05 * m, 1.0, ((0.5 * m - d) / (0.45 * m)) ** 2).mean()
    assert r["Z"] == pytest.approx(z, rel=1e-12)


def test_grades():
    assert [grade(x) for x in (0.95, 0.94, 0.81, 0.8, 0.59, 0.58)] == [
        "excellent",
        "good",
        "good",
        "fair",
        "fair",
        "poor",
    ]


def test_curve_metrics_has_everything():
    t = _t()
    out = curve_metrics(t, 1.1 * _curve(t), _curve(t))
    for key in (
        "rmse",
        "nrmse_pct",
        "peak_error_pct",
        "peak_time_error_us",
        "negative_peak_error_pct",
        "iso18571",
        "sprague_geers",
    ):
        assert key in out
    assert set(out["iso18571"]) >= {"R", "Z", "EP", "EM", "ES", "grade"}
    assert math.isclose(out["sprague_geers"]["M"], 0.1, rel_tol=1e-12)
