"""What the sweep page draws as server-side SVG: the designs on two objectives with the
non-dominated set marked, and the Sobol' indices as bars with their confidence half-widths."""

from __future__ import annotations

import math
from typing import Any

PLOT_W, PLOT_H = 640.0, 360.0
MARGIN = {"left": 80.0, "right": 20.0, "top": 20.0, "bottom": 56.0}


def _number(v: Any) -> float | None:
    if isinstance(v, bool) or not isinstance(v, int | float):
        return None
    return float(v) if math.isfinite(float(v)) else None


def _value(row: Any, name: str) -> float | None:
    outputs, inputs = row.outputs, row.inputs
    return _number(outputs[name] if name in outputs else inputs.get(name))


def _ticks(lo: float, hi: float, n: int = 5) -> list[float]:
    if hi <= lo:
        return [lo]
    raw = (hi - lo) / n
    step = 10 ** math.floor(math.log10(raw))
    for m in (1, 2, 5, 10):
        if raw <= m * step:
            step *= m
            break
    start = math.ceil(lo / step) * step
    return [start + k * step for k in range(int((hi - start) / step + 1e-9) + 1)]


def pareto_svg(
    rows: list[Any], objectives: list[dict[str, Any]], front_designs: set[int]
) -> dict[str, Any] | None:
    """Points of the succeeded designs on the first two objectives, in SVG coordinates, the
    front's marked and joined in order of the first objective; None without two objectives."""
    if len(objectives) < 2:
        return None
    xn, yn = objectives[0]["pointer"], objectives[1]["pointer"]
    pts: list[tuple[int, float, float]] = []
    for r in rows:
        x, y = _value(r, xn), _value(r, yn)
        if r.status == "succeeded" and x is not None and y is not None:
            pts.append((r.design, x, y))
    if not pts:
        return None
    xs, ys = [p[1] for p in pts], [p[2] for p in pts]
    x0, x1 = min(xs), max(xs)
    y0, y1 = min(ys), max(ys)
    pad_x = (x1 - x0) * 0.05 or abs(x0) * 0.05 or 1.0
    pad_y = (y1 - y0) * 0.05 or abs(y0) * 0.05 or 1.0
    x0, x1, y0, y1 = x0 - pad_x, x1 + pad_x, y0 - pad_y, y1 + pad_y
    left, top = MARGIN["left"], MARGIN["top"]
    w = PLOT_W - MARGIN["left"] - MARGIN["right"]
    h = PLOT_H - MARGIN["top"] - MARGIN["bottom"]

    def sx(v: float) -> float:
        return left + (v - x0) / (x1 - x0) * w

    def sy(v: float) -> float:
        return top + h - (v - y0) / (y1 - y0) * h

    points = [
        {"design": d, "x": x, "y": y, "cx": sx(x), "cy": sy(y), "front": d in front_designs}
        for d, x, y in pts
    ]
    front = sorted((p for p in points if p["front"]), key=lambda p: p["x"])
    return {
        "width": PLOT_W,
        "height": PLOT_H,
        "box": {"x": left, "y": top, "w": w, "h": h},
        "x_label": f"{xn} ({objectives[0]['sense']})",
        "y_label": f"{yn} ({objectives[1]['sense']})",
        "x_ticks": [{"v": v, "pos": sx(v)} for v in _ticks(x0, x1)],
        "y_ticks": [{"v": v, "pos": sy(v)} for v in _ticks(y0, y1)],
        "points": points,
        "front_path": " ".join(f"{p['cx']:.1f},{p['cy']:.1f}" for p in front),
    }


def sensitivity_bars(indices: dict[str, Any]) -> list[dict[str, Any]]:
    """One row per axis: S1 and ST with their confidence half-widths, as fractions of the
    bar's full width (indices are clipped to [0, 1] for drawing, and shown as computed)."""
    out = []
    for axis, ix in indices.items():
        row: dict[str, Any] = {"axis": axis}
        for key in ("S1", "ST"):
            value = _number(ix.get(key))
            conf = _number(ix.get(f"{key}_conf"))
            row[key] = value
            row[f"{key}_conf"] = conf
            row[f"{key}_w"] = 0.0 if value is None else min(1.0, max(0.0, value))
            row[f"{key}_lo"] = None if value is None or conf is None else max(0.0, value - conf)
            row[f"{key}_hi"] = None if value is None or conf is None else min(1.0, value + conf)
        out.append(row)
    return out
