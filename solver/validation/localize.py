"""Where a model fails: windows where the residual is significant against the noise, by kind.

Detection [A: thresholds are choices, stated here]: the residual r = model - test is significant
where its sliding RMS over ``w = max(5, N/50)`` samples exceeds ``max(3 sigma, 1 % of the test's
range)``; each such stretch is trimmed to where the lightly smoothed |r| (5 samples) is above the
threshold, stretches closer than w samples are merged, and stretches under 3 samples dropped.
Kinds, tried in this order for each window (VALIDATION.md 4):
- ``wrong_late_level``: the window reaches the end of the record, starts in its last third, and
  the residual is mostly one-signed (|mean| > 0.6 RMS); size: mean residual [channel unit];
- ``time_lag``: shifting the model by the best lag over the window extended by its own length on
  each side leaves at most 35 % of the residual RMS there; size: lag [us], > 0 when the model is
  late;
- ``wrong_rebound``: a one-signed residual in the rebound (the window starts after the test's
  main peak) or in a negative phase (test or model below zero over most of the window);
  size: mean residual [channel unit];
- ``amplitude_bias``: the residual is mostly one-signed; size: mean residual [channel unit];
- ``missing_oscillation`` / ``extra_oscillation``: a residual that changes sign; the test's
  oscillation (its detrended, high-passed part: the curve minus a moving average of the window's
  quarter length) is compared with the model's; size: RMS of the oscillation the model lacks
  (or adds) [channel unit].
"""

from __future__ import annotations

import numpy as np

BIAS_FRACTION = 0.6
SIGMA_MULTIPLE = 3.0
RANGE_FLOOR = 0.01
LAG_EXPLAINS = 0.35


def _moving_average(x: np.ndarray, w: int) -> np.ndarray:
    if w <= 1:
        return x.copy()
    kernel = np.ones(w) / w
    pad = w // 2
    xp = np.pad(x, (pad, w - 1 - pad), mode="edge")
    return np.convolve(xp, kernel, mode="valid")


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Inclusive index ranges of True runs."""
    if not mask.any():
        return []
    d = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1) - 1
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def significant_windows(residual: np.ndarray, threshold: float) -> list[tuple[int, int]]:
    """Index ranges (inclusive) where the residual is significant (see module doc)."""
    n = residual.size
    w = max(5, n // 50)
    local_rms = np.sqrt(_moving_average(residual**2, w))
    smooth_abs = np.abs(_moving_average(residual, 5))
    out: list[tuple[int, int]] = []
    for i0, i1 in _runs(local_rms > threshold):
        inside = np.flatnonzero(smooth_abs[i0 : i1 + 1] > threshold)
        if inside.size:
            i0, i1 = i0 + int(inside[0]), i0 + int(inside[-1])
        if out and i0 - out[-1][1] <= w:
            out[-1] = (out[-1][0], max(out[-1][1], i1))
        else:
            out.append((i0, i1))
    return [(a, b) for a, b in out if b - a + 1 >= 3]


def _best_local_lag(model: np.ndarray, test: np.ndarray, i0: int, i1: int) -> tuple[int, float]:
    """Lag (samples, > 0: model late) minimising the residual RMS in [i0, i1], and that RMS."""
    n = model.size
    length = i1 - i0 + 1
    max_lag = max(1, min(length, n // 5))
    idx = np.arange(i0, i1 + 1)
    best_lag, best = 0, float(np.sqrt(np.mean((model[idx] - test[idx]) ** 2)))
    for lag in range(-max_lag, max_lag + 1):
        j = idx + lag  # model sample j matches test sample idx when the model is late by lag
        ok = (j >= 0) & (j < n)
        if ok.sum() < max(3, length // 2):
            continue
        value = float(np.sqrt(np.mean((model[j[ok]] - test[idx[ok]]) ** 2)))
        if value < best - 1e-15:
            best_lag, best = lag, value
    return best_lag, best


def classify(t_s: np.ndarray, model: np.ndarray, test: np.ndarray, i0: int, i1: int) -> dict:
    """Kind and size of one failing window (see module doc)."""
    n = t_s.size
    dt = float(t_s[1] - t_s[0])
    seg = slice(i0, i1 + 1)
    r = model[seg] - test[seg]
    rms = float(np.sqrt(np.mean(r**2)))
    mean = float(np.mean(r))
    one_signed = abs(mean) > BIAS_FRACTION * rms
    if i1 >= n - 2 and i0 >= (2 * n) // 3 and one_signed:
        return {"kind": "wrong_late_level", "size": mean, "size_unit": "channel"}
    # a lag must explain the window and its neighbourhood (one window length each side): a
    # local bump on a slope is partly "explained" by a shift inside the window only
    length = i1 - i0 + 1
    e0, e1 = max(0, i0 - length), min(n - 1, i1 + length)
    lag, lag_rms = _best_local_lag(model, test, e0, e1)
    ext_rms = float(np.sqrt(np.mean((model[e0 : e1 + 1] - test[e0 : e1 + 1]) ** 2)))
    if lag != 0 and lag_rms <= LAG_EXPLAINS * ext_rms:
        return {"kind": "time_lag", "size": lag * dt * 1e6, "size_unit": "us"}
    i_peak = int(np.argmax(test))
    negative_phase = np.mean(test[seg] < 0) > 0.5 or np.mean(model[seg] < 0) > 0.5
    if one_signed and (i0 > i_peak or negative_phase):
        return {"kind": "wrong_rebound", "size": mean, "size_unit": "channel"}
    if one_signed:
        return {"kind": "amplitude_bias", "size": mean, "size_unit": "channel"}
    w = max(3, (i1 - i0 + 1) // 4)
    osc_test = test[seg] - _moving_average(test, w)[seg]
    osc_model = model[seg] - _moving_average(model, w)[seg]
    e_test = float(np.sqrt(np.mean(osc_test**2)))
    e_model = float(np.sqrt(np.mean(osc_model**2)))
    size = float(np.sqrt(np.mean((osc_test - osc_model) ** 2)))
    kind = "missing_oscillation" if e_test >= e_model else "extra_oscillation"
    return {"kind": kind, "size": size, "size_unit": "channel"}


def localize(
    channel: str,
    t_s: np.ndarray,
    model: np.ndarray,
    test: np.ndarray,
    sigma: float,
    *,
    unit: str = "",
) -> list[dict]:
    """Failing windows of one channel: ``[{channel, t_start_us, t_end_us, kind, size, ...}]``."""
    span = float(np.max(test) - np.min(test))
    threshold = max(SIGMA_MULTIPLE * sigma, RANGE_FLOOR * span)
    if threshold <= 0:
        threshold = np.finfo(float).tiny
    residual = model - test
    out = []
    for i0, i1 in significant_windows(residual, threshold):
        info = classify(t_s, model, test, i0, i1)
        if info["size_unit"] == "channel":
            info["size_unit"] = unit
        r = residual[i0 : i1 + 1]
        out.append(
            {
                "channel": channel,
                "t_start_us": float(t_s[i0] * 1e6),
                "t_end_us": float(t_s[i1] * 1e6),
                **info,
                "residual_rms": float(np.sqrt(np.mean(r**2))),
                "threshold": float(threshold),
            }
        )
    return out
