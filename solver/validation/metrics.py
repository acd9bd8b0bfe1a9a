"""Error metrics of a model curve against a test curve on one uniform grid (VALIDATION.md 3).

- RMSE (channel unit); NRMSE = RMSE / (max - min of the test curve) in percent.
- Peak: 100 (max model - max test) / |max test|; negative peak: 100 (min test - min model) /
  |min test|, positive when the model's negative peak is deeper; peak time error:
  t(max model) - t(max test) in us (the negative peak's likewise).
- ISO/TS 18571 rating (``iso18571.py``).
- Sprague & Geers (Sprague and Geers, Commun. Numer. Meth. Engng 20 (2004) 285; Schwer,
  Eng. Comput. 23 (2007) 295): with I_mm = int m^2, I_cc = int c^2, I_mc = int m c
  (m measured, c computed), M = sqrt(I_cc / I_mm) - 1, P = arccos(I_mc / sqrt(I_mm I_cc)) / pi,
  C = sqrt(M^2 + P^2). On a uniform grid the integrals' dt cancels; sums are used.
"""

from __future__ import annotations

import math

import numpy as np

from .iso18571 import iso18571

MIN_ISO_SAMPLES = 10


def rmse(model: np.ndarray, test: np.ndarray) -> float:
    return float(np.sqrt(np.mean((model - test) ** 2)))


def nrmse_pct(model: np.ndarray, test: np.ndarray) -> float:
    """100 RMSE / (max - min) of the test curve (NaN for a flat test curve)."""
    span = float(np.max(test) - np.min(test))
    return 100.0 * rmse(model, test) / span if span > 0 else float("nan")


def _rel_pct(a: float, b: float) -> float:
    return 100.0 * (a - b) / abs(b) if b != 0 else float("nan")


def peak_errors(t_s: np.ndarray, model: np.ndarray, test: np.ndarray) -> dict:
    """Peak and negative-peak value errors [%] and peak time error [us], with the peaks."""
    im, it = int(np.argmax(model)), int(np.argmax(test))
    jm, jt = int(np.argmin(model)), int(np.argmin(test))
    return {
        "peak_error_pct": _rel_pct(float(model[im]), float(test[it])),
        "peak_time_error_us": float((t_s[im] - t_s[it]) * 1e6),
        "negative_peak_error_pct": -_rel_pct(float(model[jm]), float(test[jt])),
        "negative_peak_time_error_us": float((t_s[jm] - t_s[jt]) * 1e6),
        "model_peak": float(model[im]),
        "test_peak": float(test[it]),
        "model_min": float(model[jm]),
        "test_min": float(test[jt]),
    }


def sprague_geers(model: np.ndarray, test: np.ndarray) -> dict:
    """Sprague & Geers magnitude M, phase P and combined C (see module doc)."""
    imm = float(np.dot(test, test))
    icc = float(np.dot(model, model))
    imc = float(np.dot(test, model))
    if imm == 0.0 or icc == 0.0:
        return {"M": float("nan"), "P": float("nan"), "C": float("nan")}
    m = math.sqrt(icc / imm) - 1.0
    p = math.acos(max(-1.0, min(1.0, imc / math.sqrt(imm * icc)))) / math.pi
    return {"M": m, "P": p, "C": math.hypot(m, p)}


def curve_metrics(t_s: np.ndarray, model: np.ndarray, test: np.ndarray) -> dict:
    """All metrics of one model/test pair on a common uniform grid ``t_s``."""
    out = {
        "n_samples": int(t_s.size),
        "rmse": rmse(model, test),
        "nrmse_pct": nrmse_pct(model, test),
        "nrmse_normalisation": "range (max - min) of the test curve",
    }
    out.update(peak_errors(t_s, model, test))
    if t_s.size >= MIN_ISO_SAMPLES:
        iso = iso18571(test, model)
        iso["shift_us"] = float(iso["shift_samples"] * (t_s[1] - t_s[0]) * 1e6)
        out["iso18571"] = iso
    else:
        out["iso18571"] = None
    out["sprague_geers"] = sprague_geers(model, test)
    return out
