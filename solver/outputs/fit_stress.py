"""Fit of the stage IV stress form (see :mod:`solver.outputs.fit_forms`).

The form ``s = A (t/tr)^p/(1+(t/tr)^p) exp(-t/td) + C (1 - exp(-t/tc))`` has many local minima
when its time scales overlap, so the fit is global-then-local:

1. grid over (tr, p, td, tc) with A and C solved by linear least squares at each point;
2. from the best grid point of each (tr, tc) pair (the dozen best pairs), a variable-projection
   least-squares search over log(tr, p, td, tc) on at most ~500 samples;
3. ``scipy.optimize.curve_fit`` (trust-region reflective, positivity bounds) on all samples from
   the best few searches, in the coefficients themselves, for the covariance.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from scipy.optimize import OptimizeWarning, curve_fit, least_squares

from .fit_forms import (
    FIT_ERRORS,
    STRESS_FORM,
    STRESS_NOTE,
    STRESS_UNITS,
    coefficients,
    empty_report,
    goodness,
    stress_form,
    stress_rise,
    unfittable_reason,
)

NAMES = ("A", "tr", "p", "td", "C", "tc")
VP_STARTS = 12  # searches from the best (tr, tc) grid pairs
VP_MAX_NFEV = 30  # per search; the final curve_fit polishes
_TR = np.array([0.003, 0.01, 0.03, 0.1, 0.3])
_P = np.array([0.5, 1.0, 2.0, 4.0, 10.0, 30.0])
_TD = np.array([0.03, 0.1, 0.3, 1.0, 3.0, 10.0])
_TC = np.array([0.01, 0.03, 0.1, 0.3, 1.0, 3.0])


def _linear_amplitudes(b1: np.ndarray, b2: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Least-squares (A, C) of ``y ~ A b1 + C b2`` by the 2x2 normal equations."""
    s11, s12, s22 = b1 @ b1, b1 @ b2, b2 @ b2
    det = s11 * s22 - s12 * s12
    if not abs(det) > 1e-12 * (s11 * s22 + 1e-300):
        return 0.0, 0.0
    r1, r2 = b1 @ y, b2 @ y
    return (r1 * s22 - s12 * r2) / det, (s11 * r2 - s12 * r1) / det


def _grid_starts(t: np.ndarray, y: np.ndarray, keep: int) -> list[np.ndarray]:
    """The best grid point (tr, p, td, tc) of each (tr, tc) pair, best pairs first."""
    span = max(float(t[-1]), 1e-12)
    rise_c = -np.expm1(-t[None, :] / (span * _TC[:, None]))  # (n_tc, N)
    s22 = np.einsum("ij,ij->i", rise_c, rise_c)
    r2 = rise_c @ y
    yy = float(y @ y)
    best: dict[tuple[int, int], tuple[float, np.ndarray]] = {}
    for i_tr, tr in enumerate(span * _TR):
        for p in _P:
            rise = stress_rise(t, tr, p)
            for td in span * _TD:
                f1 = rise * np.exp(-t / td)
                s11, r1 = f1 @ f1, f1 @ y
                s12 = rise_c @ f1
                det = s11 * s22 - s12**2
                ok = np.abs(det) > 1e-12 * (s11 * s22 + 1e-300)
                A = np.where(ok, (r1 * s22 - s12 * r2) / np.where(ok, det, 1.0), 0.0)
                C = np.where(ok, (s11 * r2 - s12 * r1) / np.where(ok, det, 1.0), 0.0)
                # SSR = y.y - 2 (A r1 + C r2) + A^2 s11 + 2 A C s12 + C^2 s22
                ssr = yy - 2 * (A * r1 + C * r2) + A**2 * s11 + 2 * A * C * s12 + C**2 * s22
                for i_tc in range(_TC.size):
                    key = (i_tr, i_tc)
                    if key not in best or ssr[i_tc] < best[key][0]:
                        best[key] = (float(ssr[i_tc]), np.array([tr, p, td, span * _TC[i_tc]]))
    ranked = sorted(best.values(), key=lambda item: item[0])
    return [q for _, q in ranked[:keep]]


def _vp_residual(log_q: np.ndarray, t: np.ndarray, y: np.ndarray) -> np.ndarray:
    tr, p, td, tc = np.exp(log_q)
    b1 = stress_rise(t, tr, p) * np.exp(-t / td)
    b2 = -np.expm1(-t / tc)
    A, C = _linear_amplitudes(b1, b2, y)
    return A * b1 + C * b2 - y


def _vp_search(
    t: np.ndarray, y: np.ndarray, q0: np.ndarray, bounds: tuple[np.ndarray, np.ndarray]
) -> tuple[float, np.ndarray] | None:
    """Variable-projection search from q0 = (tr, p, td, tc); returns (SSR, full coefficients)."""
    try:
        with np.errstate(over="ignore", invalid="ignore", under="ignore"):
            res = least_squares(
                _vp_residual, np.log(q0), args=(t, y), bounds=bounds, max_nfev=VP_MAX_NFEV
            )
    except FIT_ERRORS:
        return None
    if not np.all(np.isfinite(res.x)):
        return None
    tr, p, td, tc = np.exp(np.clip(res.x, -700.0, 700.0))
    b1 = stress_rise(t, tr, p) * np.exp(-t / td)
    A, C = _linear_amplitudes(b1, -np.expm1(-t / tc), y)
    return 2.0 * float(res.cost), np.array([A, tr, p, td, C, tc])


def fit_stress(t_us: np.ndarray, s_mpa: np.ndarray) -> dict[str, Any]:
    """Fit the stage IV stress form (t in us from the window start, s in MPa); see module doc."""
    t = np.asarray(t_us, dtype=float)
    y = np.asarray(s_mpa, dtype=float)
    out = empty_report(STRESS_FORM, "MPa", NAMES, STRESS_UNITS, int(t.size))
    out["note"] = STRESS_NOTE
    reason = unfittable_reason(t, y, len(NAMES))
    if reason:
        out["message"] = reason
        return out
    span = max(float(t[-1]), 1e-12)
    lower = np.array([-np.inf, 1e-6 * span, 0.05, 1e-4 * span, -np.inf, 1e-4 * span])
    upper = np.array([np.inf, 100.0 * span, 200.0, 1e4 * span, np.inf, 1e4 * span])
    stride = max(1, t.size // 500)
    ts, ys = t[::stride], y[::stride]
    nonlinear = [1, 2, 3, 5]
    log_bounds = (np.log(lower[nonlinear]), np.log(upper[nonlinear]))
    starts = _grid_starts(ts, ys, keep=VP_STARTS)
    searches = [_vp_search(ts, ys, q0, log_bounds) for q0 in starts]
    found = sorted((s for s in searches if s is not None), key=lambda item: item[0])
    best: tuple[float, np.ndarray, np.ndarray] | None = None
    last_error = "no starting point"
    for _, p0 in found[:3]:
        p0 = np.clip(p0, lower * (1.0 + 1e-9), upper * (1.0 - 1e-9))  # finite lower > 0
        try:
            with warnings.catch_warnings(), np.errstate(over="ignore", invalid="ignore"):
                warnings.simplefilter("ignore", OptimizeWarning)
                popt, pcov = curve_fit(
                    stress_form, t, y, p0=p0, bounds=(lower, upper), x_scale="jac", maxfev=5000
                )
        except FIT_ERRORS as exc:
            last_error = str(exc)
            continue
        ssr = float(np.sum((stress_form(t, *popt) - y) ** 2))
        if np.isfinite(ssr) and (best is None or ssr < best[0]):
            best = (ssr, popt, pcov)
    if best is None:
        out["message"] = f"curve_fit failed: {last_error}"
        return out
    _, popt, pcov = best
    cov = pcov if np.all(np.isfinite(pcov)) else None
    out["coefficients"] = coefficients(NAMES, STRESS_UNITS, popt, cov)
    out["r_squared"], out["rmse"] = goodness(y, stress_form(t, *popt))
    out["converged"] = True
    out["message"] = "ok" if cov is not None else "ok; covariance not estimable"
    return out
