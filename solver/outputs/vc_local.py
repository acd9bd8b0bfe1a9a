"""The local viscous criterion VClocal from the muscle layer's compression (PHYSICS.md 4).

Gui, Zhu et al., CMES 148(1) 2026, after the viscous criterion of Lau & Viano (1986):

    D_local(t) = u_outer(t) - u_inner(t)     (muscle.outer.disp - muscle.inner.disp, m)
    C(t)       = D_local(t) / D0
    VC(t)      = dD_local/dt (t) * C(t)      (m/s)

dD_local/dt is taken by central differences at the output interval (``numpy.gradient``: second
order inside, one-sided first order at the two ends), with no filter, unless the spec asks for
one (``impact_site.vc_filter_cfc``, PHYSICS.md 4: "no filter unless the spec asks"): then
D_local is first passed through that SAE J211-1 / ISO 6487 channel-frequency-class filter
(``signal.filters.cfc_filter``, the forward-backward Butterworth), and the compression, its
rate and VC all come from the filtered D_local, as an ATD's thorax deflection is filtered (at
CFC 600) before its VC [L: SAE J211-1 recommended channel classes, thorax deflection CFC 600;
SAE J1727 (2015) calculation guideline, VC from the CFC 600 deflection]. On the paper's case
most of the raw compression peak lies at high frequency, so the filter changes the numbers a
lot (docs/SOLVER.md gives the figures). The paper: D0 33.71 mm, max compression 1.22 mm
(3.62 %), peak compression velocity 17.24 m/s at 62 us on our clock, VClocal,max 0.249 m/s.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..result import Histories
from .json_safe import finite_or_none
from .risk import risk_summary

OUTER_CHANNEL = "muscle.outer.disp"
INNER_CHANNEL = "muscle.inner.disp"


def compression_history(histories: Histories, filter_cfc: float | None = None) -> np.ndarray:
    """D_local(t) = muscle.outer.disp - muscle.inner.disp (m), CFC-filtered when ``filter_cfc``
    is given (module docstring); KeyError if a channel is missing."""
    outer = np.asarray(histories.channels[OUTER_CHANNEL], dtype=float)
    inner = np.asarray(histories.channels[INNER_CHANNEL], dtype=float)
    d = outer - inner
    if filter_cfc is None or d.size < 2:
        return d
    # imported here: solver.validation's package import pulls in its readers and comparison
    # (about 230 modules) for every run, and only a spec asking for a filter needs it
    from ..signal.filters import cfc_filter

    return cfc_filter(d, histories.dt_s, float(filter_cfc))


def compression_rate(d_local_m: np.ndarray, dt_s: float) -> np.ndarray:
    """dD_local/dt (m/s) by central differences at the output interval, no filter."""
    d = np.asarray(d_local_m, dtype=float)
    if d.size < 2:
        return np.zeros_like(d)
    return np.gradient(d, dt_s)


def vc_local_history(
    histories: Histories, d0_mm: float, filter_cfc: float | None = None
) -> np.ndarray:
    """VC(t) = dD_local/dt * D_local/D0 (m/s), the ``vc_local`` channel (PHYSICS.md 4), from
    D_local filtered at ``filter_cfc`` when given."""
    if d0_mm is None or not float(d0_mm) > 0.0:
        raise ValueError(f"d0_mm must be a positive thickness, got {d0_mm!r}")
    d = compression_history(histories, filter_cfc)
    return compression_rate(d, histories.dt_s) * d / (1e-3 * float(d0_mm))


def _argmax_or_none(y: np.ndarray) -> int | None:
    if y.size == 0 or not np.all(np.isfinite(y)):
        return None
    return int(np.argmax(y))


@dataclass(frozen=True)
class CompressionSamples:
    """D_local as the solver sampled it (``solver.vc_sampling``) and how it was read.

    ``reading`` is RESULT.md's ``/vc_local/reading``. With a CFC filter in the reading the
    samples are at the output interval from t = 0 (the filter acts before sampling)."""

    t_s: np.ndarray
    d_local_m: np.ndarray
    reading: dict[str, Any]


def contract_samples(samples: CompressionSamples) -> tuple[np.ndarray, np.ndarray]:
    """(t_s, D_local) on the reading's grid ``phase + k sample_us`` (PHYSICS.md 4): the solver's
    samples as they are, or, with a CFC filter, the fine samples filtered and then sampled."""
    t, d = np.asarray(samples.t_s, dtype=float), np.asarray(samples.d_local_m, dtype=float)
    cfc = samples.reading.get("filter_cfc")
    if cfc is None or d.size < 2:
        return t, d
    from ..signal.filters import cfc_filter

    filtered = cfc_filter(d, float(t[1] - t[0]), float(cfc))
    step = samples.reading["sample_us"] * 1e-6
    phase = samples.reading["sample_phase_us"] * 1e-6
    grid = phase + step * np.arange(int(np.floor((t[-1] - phase) / step + 1e-9)) + 1)
    return grid, np.interp(grid, t, filtered)


def compression_summary(
    t_s: np.ndarray, d_local_m: np.ndarray, d0_mm: float | None
) -> dict[str, Any]:
    """Maxima of D_local, its rate and VC on one series of samples (PHYSICS.md 4).

    Rate V by central differences on the samples (``numpy.gradient``: second order inside,
    one-sided at the ends); C = D_local/D0; VC = V C; VClocal,max is the maximum of VC over
    the samples where the layer is compressing (V > 0 and C > 0), 0 when it never does.
    """
    t_us = np.round(np.asarray(t_s, dtype=float) * 1e6, 9)
    d = np.asarray(d_local_m, dtype=float)
    rate = np.gradient(d, np.asarray(t_s, dtype=float)) if d.size >= 2 else np.zeros_like(d)
    i_d = _argmax_or_none(d)
    i_rate = _argmax_or_none(rate)
    out: dict[str, Any] = {
        "max_compression_mm": None if i_d is None else finite_or_none(1e3 * d[i_d]),
        "time_of_max_compression_us": None if i_d is None else finite_or_none(t_us[i_d]),
        "max_compression_ratio_pct": None,
        "max_compression_velocity_m_s": None if i_rate is None else finite_or_none(rate[i_rate]),
        "time_of_max_velocity_us": None if i_rate is None else finite_or_none(t_us[i_rate]),
        "time_of_vc_max_us": None,
        "vc_max_m_s": None,
    }
    if d0_mm is not None and float(d0_mm) > 0.0 and i_d is not None:
        d0_m = 1e-3 * float(d0_mm)
        vc = np.where((rate > 0.0) & (d > 0.0), rate * d / d0_m, 0.0)
        out["max_compression_ratio_pct"] = finite_or_none(100.0 * d[i_d] / d0_m)
        i_vc = _argmax_or_none(vc)
        if i_vc is not None:
            out["vc_max_m_s"] = finite_or_none(vc[i_vc])
            out["time_of_vc_max_us"] = finite_or_none(t_us[i_vc]) if vc[i_vc] > 0.0 else None
    return out


def raw_axis_vc_max(histories: Histories, d0_mm: float | None) -> float | None:
    """Diagnostic only: the maximum of VC(t) from the axis node pair at the output interval,
    unfiltered (the reading that does not converge under refinement, PHYSICS.md 4)."""
    if d0_mm is None or not float(d0_mm) > 0.0 or histories.n < 2:
        return None
    vc = vc_local_history(histories, d0_mm)
    return finite_or_none(float(np.max(vc))) if np.all(np.isfinite(vc)) else None


def vc_local_summary(
    histories: Histories,
    d0_mm: float | None,
    risk_curve_name: str,
    filter_cfc: float | None = None,
    samples: CompressionSamples | None = None,
) -> dict[str, Any] | None:
    """RESULT.md ``/vc_local``; None when the muscle channels are missing (no body).

    With ``samples`` (the solver's reading) every number comes from them; without (a history
    alone, e.g. a measurement) the reading is the axis pair at the output interval, filtered
    at ``filter_cfc`` when given, and ``reading`` says so. Without ``d0_mm`` the compression and
    its rate are still given; the ratio, VC and risk are None.
    """
    if OUTER_CHANNEL not in histories.channels or INNER_CHANNEL not in histories.channels:
        return None
    if samples is not None:
        t_s, d = contract_samples(samples)
        reading = dict(samples.reading)
    else:
        t_s = histories.t0_s + histories.dt_s * np.arange(histories.n)
        d = compression_history(histories, filter_cfc)
        reading = {
            "region_radius_mm": 0.0,
            "sample_us": histories.dt_s * 1e6,
            "sample_phase_us": histories.t0_s * 1e6,
            "filter_cfc": filter_cfc,
        }
    out: dict[str, Any] = {
        "d0_mm": finite_or_none(d0_mm),
        "d_local_filter_cfc": finite_or_none(reading["filter_cfc"])
        if reading["filter_cfc"] is not None
        else None,
        "reading": reading,
        **compression_summary(t_s, d, d0_mm),
        "raw_axis_vc_max_m_s": raw_axis_vc_max(histories, d0_mm),
    }
    out["risk"] = risk_summary(out["vc_max_m_s"], risk_curve_name)
    out["risk"]["reading"] = dict(reading)
    return out
