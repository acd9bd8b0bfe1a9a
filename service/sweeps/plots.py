"""A sweep's plots as PNG: a scatter matrix (each output against each numeric axis) and the
Pareto front on two objectives. matplotlib's object API on the Agg canvas (no pyplot state),
so figures may be drawn in several threads at once. Axis labels carry the unit that the
field's or pointer's suffix names (``_mm`` mm, ``_m_s`` m/s, ``_kg_m2`` kg/m^2, ...).
"""

from __future__ import annotations

import io
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

_UNITS = (
    ("_kg_m2", "kg/m$^2$"),
    ("_kg_m3", "kg/m$^3$"),
    ("_n_mm", "N/mm"),
    ("_m_s", "m/s"),
    ("_mm", "mm"),
    ("_us", "µs"),
    ("_pct", "%"),
    ("_deg", "deg"),
    ("_pa", "Pa"),
    ("_j", "J"),
    ("_g", "g"),
    ("_n", "N"),
    ("_s", "s"),
)


def label(name: str) -> str:
    """``name`` with its unit: ``/bfd/peak_mm [mm]``; a probability ``p_...`` is ``[1]``."""
    last = name.rsplit("/", 1)[-1].rsplit(".", 1)[-1]
    for suffix, unit in _UNITS:
        if last.endswith(suffix):
            return f"{name} [{unit}]"
    if last.startswith("p_"):
        return f"{name} [1]"
    return name


def _png(fig: Figure) -> bytes:
    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    return buf.getvalue()


def scatter_matrix(
    inputs: list[str], outputs: list[str], rows: list[dict[str, Any]], title: str
) -> bytes:
    """One panel per (output, input) pair: the succeeded designs' output against that input."""
    n_out, n_in = max(len(outputs), 1), max(len(inputs), 1)
    fig = Figure(figsize=(3.2 * n_in + 0.8, 2.6 * n_out + 0.8), layout="constrained")
    grid = fig.subplots(n_out, n_in, squeeze=False)
    for r, out in enumerate(outputs):
        for c, inp in enumerate(inputs):
            ax = grid[r][c]
            pts = [(row["inputs"][inp], row["outputs"][out]) for row in rows
                   if _num(row["inputs"].get(inp)) and _num(row["outputs"].get(out))]  # fmt: skip
            if pts:
                xs, ys = zip(*pts, strict=True)
                ax.scatter(xs, ys, s=14, alpha=0.75)
            ax.grid(True, alpha=0.3)
            if r == n_out - 1:
                ax.set_xlabel(label(inp), fontsize=8)
            if c == 0:
                ax.set_ylabel(label(out), fontsize=8)
            ax.tick_params(labelsize=7)
    fig.suptitle(title, fontsize=10)
    return _png(fig)


def pareto_front(
    x: str,
    y: str,
    considered: list[tuple[float, float]],
    front: list[tuple[float, float]],
    title: str,
) -> bytes:
    """Every considered design on (x, y), the non-dominated ones marked and joined; ``x`` and
    ``y`` are the axes' labels."""
    fig = Figure(figsize=(6.4, 4.8), layout="constrained")
    ax = fig.subplots()
    if considered:
        xs, ys = zip(*considered, strict=True)
        ax.scatter(xs, ys, s=16, color="0.6", label="designs")
    if front:
        fx, fy = zip(*sorted(front), strict=True)
        ax.plot(fx, fy, "o-", color="C3", ms=6, label="non-dominated")
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    return _png(fig)


def _num(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)
