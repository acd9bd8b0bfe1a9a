"""Headless plots of a comparison: model and test (with repeat spread), residual, flagged windows.

matplotlib with the Agg backend (no display); every function returns PNG bytes.
"""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ..result import Histories  # noqa: E402
from .channelset import ChannelSet  # noqa: E402
from .compare import prepare_channel  # noqa: E402
from .localize import localize  # noqa: E402

_COLOURS = {
    "amplitude_bias": "tab:orange",
    "time_lag": "tab:purple",
    "missing_oscillation": "tab:red",
    "extra_oscillation": "tab:pink",
    "wrong_rebound": "tab:brown",
    "wrong_late_level": "tab:olive",
}


def _png(fig: Figure) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()


def plot_channel(
    model: Histories,
    measurement: ChannelSet,
    channel: str,
    *,
    failures: list[dict] | None = None,
) -> bytes:
    """PNG of one channel: model vs test (+- repeat spread), residual below, failures shaded.

    ``failures`` as in the comparison report; None: localised here.
    """
    p = prepare_channel(model, measurement[channel])
    t_us = p.grid.t_s * 1e6
    if failures is None:
        failures = localize(channel, p.grid.t_s, p.model, p.test, p.sigma, unit=p.unit)
    failures = [f for f in failures if f.get("channel") == channel]
    fig, (ax, axr) = plt.subplots(
        2, 1, sharex=True, figsize=(8, 6), gridspec_kw={"height_ratios": [3, 1.4]}
    )
    label = "test" if p.n_repeats == 1 else f"test (mean of {p.n_repeats})"
    ax.plot(t_us, p.test, color="black", lw=1.2, label=label)
    if p.spread is not None:
        ax.fill_between(
            t_us,
            p.test - p.spread,
            p.test + p.spread,
            color="grey",
            alpha=0.3,
            label="test +- 1 s.d. of repeats",
        )
    ax.plot(t_us, p.model, color="tab:blue", lw=1.2, label="model")
    residual = p.model - p.test
    axr.plot(t_us, residual, color="tab:blue", lw=1.0)
    axr.axhline(0.0, color="black", lw=0.6)
    if p.sigma > 0:
        axr.fill_between(
            t_us, -3 * p.sigma, 3 * p.sigma, color="grey", alpha=0.25, label="+- 3 sigma noise"
        )
    seen = set()
    for f in failures:
        colour = _COLOURS.get(f["kind"], "tab:red")
        for a in (ax, axr):
            a.axvspan(
                f["t_start_us"],
                f["t_end_us"],
                color=colour,
                alpha=0.15,
                label=None if (a is axr or f["kind"] in seen) else f["kind"],
            )
        seen.add(f["kind"])
    unit = f" [{p.unit}]" if p.unit else ""
    ax.set_ylabel(f"{channel}{unit}")
    ax.set_title(channel + (f" (CFC {p.cfc:g})" if p.cfc else ""))
    ax.legend(loc="best", fontsize=8)
    axr.set_ylabel(f"model - test{unit}")
    axr.set_xlabel("t [us]")
    fig.tight_layout()
    return _png(fig)


def plot_error_history(
    revisions: list[int],
    nrmse_pct: dict[str, list[float]],
    scalars_z: dict[str, list[float]] | None = None,
) -> bytes:
    """PNG of NRMSE per channel against revision number (a study's error history), and each
    scalar's |z| (residual over sigma) beside it when there are scalars."""
    panels = [p for p in (nrmse_pct, scalars_z) if p]
    fig, axes = plt.subplots(1, max(1, len(panels)), figsize=(7 * max(1, len(panels)), 4))
    axes = list(axes) if len(panels) > 1 else [axes]
    k = 0
    if nrmse_pct or not scalars_z:
        ax = axes[k]
        k += 1
        for channel, values in nrmse_pct.items():
            ax.plot(revisions, values, marker="o", label=channel)
        ax.set_ylabel("NRMSE [% of test range]")
    if scalars_z:
        ax = axes[k]
        for name, values in scalars_z.items():
            ax.plot(revisions, [abs(v) for v in values], marker="o", label=name)
        ax.axhline(2.0, color="0.5", lw=0.8, ls="--")
        ax.set_ylabel("|z| = |model - value| / sigma")
    for ax in axes:
        ax.set_xlabel("revision")
        ax.set_xticks(revisions)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    fig.tight_layout()
    return _png(fig)


__all__ = ["plot_channel", "plot_error_history"]
