"""The paper's two fitted forms and the report every fit returns (PHYSICS.md section 4).

Gui, Zhu et al., CMES 148(1) 2026, Tables 7-8: stage III displacement ``y = a + b t + c exp(d t)``
and stage IV stress ``s = A (t/tr)^p / (1 + (t/tr)^p) exp(-t/td) + C (1 - exp(-t/tc))``. The
paper's exact stress formula is not in the text we have: this power-exponential composite with
its named coefficients is our reading. t in us from the window start, y in mm, s in MPa.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.optimize import OptimizeWarning
from scipy.special import expit

from .json_safe import finite_or_none

DISPLACEMENT_FORM = "y = a + b t + c exp(d t)"
STRESS_FORM = "s = A (t/tr)^p / (1 + (t/tr)^p) exp(-t/td) + C (1 - exp(-t/tc))"
STRESS_NOTE = (
    "The paper's exact stress formula is not in the text we have; this power-exponential "
    "composite with its named coefficients (A, tr, p, td, C, tc) is our reading."
)
DISPLACEMENT_UNITS = {"a": "mm", "b": "mm/us", "c": "mm", "d": "1/us"}
STRESS_UNITS = {"A": "MPa", "tr": "us", "p": "1", "td": "us", "C": "MPa", "tc": "us"}
FIT_ERRORS = (RuntimeError, ValueError, FloatingPointError, np.linalg.LinAlgError, OptimizeWarning)


def displacement_form(t_us: np.ndarray, a: float, b: float, c: float, d: float) -> np.ndarray:
    """Stage III displacement (mm): ``a + b t + c exp(d t)``, t in us (the paper's Table 7)."""
    return a + b * t_us + c * np.exp(d * t_us)


def stress_rise(t_us: np.ndarray, tr: float, p: float) -> np.ndarray:
    """``x^p / (1 + x^p)`` with ``x = t/tr``, evaluated as ``expit(p ln x)`` (no overflow)."""
    t = np.asarray(t_us, dtype=float)
    with np.errstate(divide="ignore"):
        return expit(p * np.log(t / tr))


def stress_form(
    t_us: np.ndarray, A: float, tr: float, p: float, td: float, C: float, tc: float
) -> np.ndarray:
    """Stage IV stress (MPa): ``A (t/tr)^p/(1+(t/tr)^p) exp(-t/td) + C (1 - exp(-t/tc))``.

    Our reading of the paper's power-exponential composite (Table 8), t in us.
    """
    t = np.asarray(t_us, dtype=float)
    return A * stress_rise(t, tr, p) * np.exp(-t / td) - C * np.expm1(-t / tc)


def goodness(y: np.ndarray, y_fit: np.ndarray) -> tuple[float | None, float | None]:
    """Coefficient of determination R^2 (None for a constant y) and RMSE of a fit."""
    res = y - y_fit
    ss_res = float(np.sum(res**2))
    ss_tot = float(np.sum((y - np.mean(y)) ** 2))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0.0 else None
    return finite_or_none(r2), finite_or_none(np.sqrt(ss_res / y.size))


def coefficients(
    names: tuple[str, ...], units: dict[str, str], values: np.ndarray | None, cov: np.ndarray | None
) -> dict[str, dict[str, Any]]:
    """``{name: {"value", "stderr", "unit"}}``; stderr = sqrt(diag(cov)) where defined."""
    out = {}
    for i, name in enumerate(names):
        value = None if values is None else finite_or_none(values[i])
        se = None
        if cov is not None and value is not None and cov[i, i] >= 0.0:
            se = finite_or_none(np.sqrt(cov[i, i]))
        out[name] = {"value": value, "stderr": se, "unit": units[name]}
    return out


def empty_report(
    form: str, y_unit: str, names: tuple[str, ...], units: dict[str, str], n: int
) -> dict[str, Any]:
    """The report of a fit not (yet) made: ``converged`` False, every value None."""
    return {
        "form": form,
        "t": "us from the window start",
        "y_unit": y_unit,
        "n_points": n,
        "converged": False,
        "message": "",
        "coefficients": coefficients(names, units, None, None),
        "r_squared": None,
        "rmse": None,
        "rmse_unit": y_unit,
    }


def unfittable_reason(t: np.ndarray, y: np.ndarray, n_params: int) -> str | None:
    """Why a window cannot be fitted (too few or non-finite samples, constant data), or None."""
    if t.size < n_params + 2:
        return f"too few samples in the window ({t.size})"
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        return "non-finite samples in the window"
    if np.ptp(y) == 0.0:
        return "constant in the window: the form is not identifiable"
    return None
