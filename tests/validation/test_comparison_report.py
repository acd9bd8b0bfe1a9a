"""compare(): the report's schema, CFC applied to the model, windows, errors; localisation of an
injected bump; trigger offset reported and not applied; noise sigma reported; a PNG plot."""

from __future__ import annotations

import json

import numpy as np
import pytest

from solver.result import Histories
from solver.signal.filters import cfc_filter
from solver.signal.resample import estimate_sigma, trigger_offset
from solver.validation import (
    ChannelSet,
    ComparisonError,
    compare,
    localize,
    make_channel,
    read_measurement_csv,
    write_histories_csv,
)
from solver.validation.plots import plot_channel, plot_error_history

DT = 0.1e-6
T_END = 200e-6


def _bfd(t):
    """A BFD-like pulse [m]: rises to 20 mm at 100 us, then a rebound and a late level."""
    x = np.clip(t / T_END, 0, 1)
    return 0.02 * np.sin(np.pi * x) ** 2 + 0.002 * np.sin(2 * np.pi * x) * (x > 0.5)


def _model():
    t = np.arange(0.0, T_END + DT / 2, DT)
    return Histories(
        0.0, DT, {"bfd": _bfd(t), "sternum.accel": 1e4 * np.sin(2 * np.pi * t / 80e-6)}
    )


def _measurement(values_fn, *, sigma=None, cfc=None, dt=1e-6, channel="bfd", t0=-20e-6):
    t = np.arange(t0, T_END + dt / 2, dt)
    cs = ChannelSet(source="synthetic", format="test")
    cs.channels[channel] = make_channel(channel, "m", t, [values_fn(t)], sigma=sigma, cfc=cfc)
    return cs


def test_identical_curves_report_schema_and_json():
    report = compare(_model(), _measurement(_bfd, sigma=1e-5))
    m = report["metrics"]["bfd"]
    for key in (
        "rmse",
        "nrmse_pct",
        "peak_error_pct",
        "peak_time_error_us",
        "iso18571",
        "sprague_geers",
        "windows",
        "noise",
        "trigger_offset",
    ):
        assert key in m
    assert m["rmse"] < 1e-12 and m["iso18571"]["R"] == pytest.approx(1.0)
    assert set(m["iso18571"]) >= {"R", "Z", "EP", "EM", "ES", "grade"}
    assert list(m["windows"]) == ["I", "II", "III", "IV"]
    assert m["windows"]["IV"]["t_start_us"] == 72.0
    assert m["windows"]["II"]["iso18571"]["R"] == pytest.approx(1.0)
    assert report["failures"] == []
    span = np.ptp(_bfd(np.arange(0, T_END + 1e-7, 1e-6)))
    assert m["noise"] == {
        "sigma": 1e-5,
        "source": "file",
        "noise_floor_nrmse_pct": pytest.approx(100 * 1e-5 / span, rel=1e-6),
    }
    assert "range" in report["conventions"]["nrmse"]
    json.dumps(report, allow_nan=False)  # strict JSON: no NaN anywhere


def test_user_windows_and_custom_stages():
    report = compare(
        _model(),
        _measurement(_bfd),
        windows_us={"rise": [20, 90]},
        stage_windows_us={"A": [0, 100], "B": [100, None]},
    )
    w = report["metrics"]["bfd"]["windows"]
    assert list(w) == ["A", "B", "rise"] and w["rise"]["kind"] == "user"
    assert w["rise"]["n_samples"] == 70
    report = compare(_model(), _measurement(_bfd), windows_us=[[10, 20]])
    assert "10-20us" in report["metrics"]["bfd"]["windows"]
    with pytest.raises(ComparisonError, match="not after"):
        compare(_model(), _measurement(_bfd), windows_us=[[20, 10]])


def test_missing_channels_give_clear_errors():
    with pytest.raises(ComparisonError, match="the model has no channel heart.pressure"):
        compare(_model(), _measurement(_bfd, channel="heart.pressure"))
    with pytest.raises(ComparisonError, match="the measurement has no channel sternum.accel"):
        compare(_model(), _measurement(_bfd), channels=["sternum.accel"])


def test_cfc_is_applied_to_the_model_like_the_test():
    model = _model()
    t_model = model.t_s
    # the test was recorded through a CFC 10000 filter; the raw model has a 200 kHz ripple
    model.channels["bfd"] = _bfd(t_model) + 1e-3 * np.sin(2 * np.pi * 2e5 * t_model)
    filtered_model = cfc_filter(model.channels["bfd"], DT, 10000)
    test = _measurement(lambda t: np.interp(t, t_model, filtered_model), cfc=10000, sigma=1e-6)
    report = compare(model, test)
    m = report["metrics"]["bfd"]
    assert m["filter"]["cfc"] == 10000 and m["nrmse_pct"] < 0.05
    unfiltered = _measurement(lambda t: np.interp(t, t_model, filtered_model), sigma=1e-6)
    assert compare(model, unfiltered)["metrics"]["bfd"]["nrmse_pct"] > 1.0


def test_bump_is_flagged_in_its_window_and_nowhere_else():
    rng = np.random.default_rng(3)
    sigma = 5e-5

    def test_curve(t):
        bump = 1.5e-3 * np.exp(-(((t - 45e-6) / 4e-6) ** 2))  # inside stage III [31, 72) us
        return _bfd(t) + bump + rng.normal(0.0, sigma, t.size)

    report = compare(_model(), _measurement(test_curve, sigma=sigma))
    fails = report["failures"]
    assert len(fails) == 1, fails
    f = fails[0]
    assert 31.0 <= f["t_start_us"] < f["t_end_us"] < 72.0
    assert f["t_start_us"] <= 45.0 <= f["t_end_us"]
    assert f["kind"] == "amplitude_bias" and f["size"] < 0  # model below the test
    assert set(f) >= {"channel", "t_start_us", "t_end_us", "kind", "size"}
    w = report["metrics"]["bfd"]["windows"]
    assert w["III"]["nrmse_pct"] > 3 * w["II"]["nrmse_pct"]


def test_localize_kinds():
    t = np.linspace(0, 200e-6, 2001)
    test = _bfd(t)
    lag = localize("bfd", t, np.interp(t - 5e-6, t, test), test, 1e-6)
    assert lag and all(f["kind"] == "time_lag" for f in lag)
    assert lag[0]["size"] == pytest.approx(5.0, abs=0.2)
    ring = 1e-3 * np.sin(2 * np.pi * t / 10e-6) * ((t > 20e-6) & (t < 60e-6))
    miss = localize("bfd", t, test, test + ring, 1e-6)
    assert [f["kind"] for f in miss] == ["missing_oscillation"]
    extra = localize("bfd", t, test + ring, test, 1e-6)
    assert [f["kind"] for f in extra] == ["extra_oscillation"]
    late = localize("bfd", t, test + 2e-3 * (t > 170e-6), test, 1e-6)
    assert [f["kind"] for f in late] == ["wrong_late_level"]
    assert late[0]["size"] == pytest.approx(2e-3, rel=0.05)
    rebound = test + np.where(
        (t > 120e-6) & (t < 150e-6), -2e-3 * np.sin(np.pi * (t - 120e-6) / 30e-6), 0.0
    )
    assert [f["kind"] for f in localize("bfd", t, rebound, test, 1e-6)] == ["wrong_rebound"]


def test_trigger_offset_is_reported_not_applied():
    shift = 3e-6
    report = compare(_model(), _measurement(lambda t: _bfd(t - shift), sigma=1e-6))
    off = report["metrics"]["bfd"]["trigger_offset"]
    assert off["applied"] is False
    assert off["lag_us"] == pytest.approx(-3.0, abs=0.1)  # model early by 3 us
    assert report["metrics"]["bfd"]["peak_time_error_us"] == pytest.approx(-3.0, abs=1.0)
    t = np.arange(500) * 1e-6
    x = np.sin(2 * np.pi * t / 200e-6)
    assert trigger_offset(np.roll(x, 4), x, 1e-6)["lag_us"] == pytest.approx(4.0, abs=0.05)


def test_noise_sigma_estimate_is_reported():
    rng = np.random.default_rng(1)
    sigma = 2e-5
    t = np.arange(-50e-6, T_END, 0.5e-6)
    noisy = _bfd(t) + rng.normal(0, sigma, t.size)
    est, how = estimate_sigma(t, noisy)
    assert est == pytest.approx(sigma, rel=0.25) and "pre-trigger" in how
    est, how = estimate_sigma(t[t >= 0], noisy[t >= 0])
    assert est == pytest.approx(sigma, rel=0.25) and "second-difference" in how
    report = compare(
        _model(), _measurement(lambda tt: np.interp(tt, t, noisy), dt=0.5e-6, t0=-50e-6)
    )
    noise = report["metrics"]["bfd"]["noise"]
    assert noise["source"].startswith("estimated") and noise["sigma"] == pytest.approx(
        sigma, rel=0.3
    )


def test_repeats_csv_to_compare_and_plot(tmp_path):
    model = _model()
    t = np.arange(0, T_END, 1e-6)
    rows = ["# cfc bfd 20000", "# sigma bfd 0.01", "time_s,bfd#1 [mm],bfd#2 [mm],bfd#3 [mm]"]
    for tt in t:
        v = _bfd(tt) * 1e3
        rows.append(f"{tt:.9e},{v * 0.97:.6e},{v:.6e},{v * 1.03:.6e}")
    path = tmp_path / "m.csv"
    path.write_text("\n".join(rows) + "\n")
    cs = read_measurement_csv(path)
    report = compare(model, cs)
    assert report["metrics"]["bfd"]["repeats"] == 3
    png = plot_channel(model, cs, "bfd", failures=report["failures"])
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000
    assert plot_error_history([0, 1, 2], {"bfd": [12.0, 6.0, 2.5]})[:4] == b"\x89PNG"
    out = tmp_path / "h.csv"
    write_histories_csv(model, out, channels=["bfd"])
    assert compare(model, read_measurement_csv(out))["metrics"]["bfd"]["nrmse_pct"] < 1e-7
