"""Curves for the pages' plots, in engineering units: what ``static/plots.js`` draws.

The histories are the API's (``jobs.service.get_histories``, SI); each plot is
``{"id", "title", "y_label", "x_us", "series": [{"label", "values", "kind"}], "bands"}`` with
time in microseconds and values converted by ``ENGINEERING`` (m -> mm, Pa -> MPa,
m/s^2 -> g). ``bands`` are shaded windows ``{"start_us", "end_us", "label", "kind"}``: the four
stage windows (RESULT.md ``/stages``), or a comparison's failure windows labelled by kind.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

STANDARD_GRAVITY_M_S2 = 9.80665
ENGINEERING: dict[str, tuple[str, float]] = {
    "m": ("mm", 1e3),
    "m/s": ("m/s", 1.0),
    "m/s^2": ("g", 1.0 / STANDARD_GRAVITY_M_S2),
    "Pa": ("MPa", 1e-6),
    "1": ("1", 1.0),
}
"""SI unit -> (the unit shown, the factor from SI)."""
RESULT_PLOTS: tuple[tuple[str, str], ...] = (
    ("bfd", "Back-face deformation (BFD)"),
    ("plate.back_velocity", "Plate back-face velocity"),
    ("right_lung.pressure", "Right-lung pressure"),
    ("sternum.accel", "Sternal acceleration"),
    ("vc_local", "Viscous criterion VC(t), axis node pair"),
)
MAX_POINTS = 2000


def engineering(unit: str) -> tuple[str, float]:
    return ENGINEERING.get(unit, (unit, 1.0))


def _values(values: np.ndarray, factor: float) -> list[float | None]:
    return [float(v) * factor if math.isfinite(float(v)) else None for v in values]


def _stride(n: int) -> int:
    return max(1, math.ceil(n / MAX_POINTS))


def stage_bands(stages: dict[str, Any] | None) -> list[dict[str, Any]]:
    """RESULT.md's four stage windows as shaded bands."""
    bands = []
    for name, window in (stages or {}).items():
        if isinstance(window, dict):
            bands.append(
                {
                    "start_us": window.get("start_us"),
                    "end_us": window.get("end_us"),
                    "label": f"stage {name}",
                    "kind": "stage",
                }
            )
    return bands


def result_plots(hist: Any, stages: dict[str, Any] | None) -> list[dict[str, Any]]:
    """One plot per channel of ``RESULT_PLOTS`` that the run has, with the stage windows."""
    t_s = np.asarray(hist.t_s)
    step = _stride(t_s.size)
    x_us = [float(t) * 1e6 for t in t_s[::step]]
    bands = stage_bands(stages)
    plots = []
    for channel, title in RESULT_PLOTS:
        if channel not in hist.channels:
            continue
        unit, factor = engineering(hist.units.get(channel, ""))
        plots.append(
            {
                "id": "plot-" + channel.replace(".", "-"),
                "title": title,
                "channel": channel,
                "y_label": f"{channel} [{unit}]",
                "x_us": x_us,
                "series": [
                    {
                        "label": f"model [{unit}]",
                        "values": _values(hist.channels[channel][::step], factor),
                        "kind": "model",
                    }
                ],
                "bands": bands,
            }
        )
    return plots


def comparison_plot(
    channel: str,
    model: Any,
    measured: Any,
    failures: list[dict[str, Any]],
    stages: dict[str, Any] | None,
) -> dict[str, Any]:
    """Model against test for one compared channel on the model's time grid (the test
    interpolated onto it, null outside its span), with the failure windows labelled by kind."""
    t_s = np.asarray(model.t_s)
    step = _stride(t_s.size)
    t = t_s[::step]
    unit, factor = engineering(model.units.get(channel, measured.unit))
    test = np.interp(t, measured.time_s, measured.values, left=np.nan, right=np.nan)
    series = [
        {
            "label": f"model [{unit}]",
            "values": _values(model.channels[channel][::step], factor),
            "kind": "model",
        },
        {"label": f"test [{unit}]", "values": _values(test, factor), "kind": "test"},
    ]
    bands = [
        {
            "start_us": f.get("t_start_us"),
            "end_us": f.get("t_end_us"),
            "label": str(f.get("kind", "failure")).replace("_", " "),
            "kind": "failure",
        }
        for f in failures
        if f.get("channel") == channel
    ]
    return {
        "id": "cmp-" + channel.replace(".", "-"),
        "title": channel,
        "channel": channel,
        "y_label": f"{channel} [{unit}]",
        "x_us": [float(v) * 1e6 for v in t],
        "series": series,
        "bands": stage_bands(stages) + bands,
    }


def error_history_plot(history: Any, labels: dict[int, str]) -> dict[str, Any]:
    """NRMSE [%] per channel against revision, each revision labelled by its effects."""
    rows = history.rows
    return {
        "id": "error-history",
        "title": "Error history: NRMSE per channel by revision",
        "y_label": "NRMSE [%]",
        "x_label": "revision",
        "x_us": [float(r.n) for r in rows],
        "x_labels": {str(r.n): labels.get(r.n, str(r.n)) for r in rows},
        "series": [
            {
                "label": f"{ch} NRMSE [%]",
                "values": [r.nrmse_pct.get(ch) for r in rows],
                "kind": "error",
            }
            for ch in history.channels
        ],
        "bands": [],
        "points": True,
        "x_pad": 0.5,
    }
