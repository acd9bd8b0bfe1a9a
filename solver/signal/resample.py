"""Signal handling before any metric: common grid, trigger offset, noise (VALIDATION.md 2).

- Both curves go onto one uniform grid over their common window (linear interpolation); the
  grid step is the coarser of the two steps, so no curve is credited with detail it lacks
  [A: linear interpolation; the model is sampled finely enough that its aliasing is small].
- A trigger offset between model and test is estimated by normalised cross-correlation with a
  parabolic sub-sample refinement; it is reported and never applied.
- Noise sigma: the file's value when it has one; else the standard deviation of a pre-trigger
  stretch (t < 0, at least 16 samples), else a robust high-frequency estimate: for white noise
  the second difference x[i-1] - 2 x[i] + x[i+1] has variance 6 sigma^2, and the median
  absolute deviation (x 1.4826) of it discards the smooth signal's few large curvatures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .correlation import lagged_correlation

MAX_GRID_SAMPLES = 20_000


@dataclass
class Grid:
    """A uniform grid ``t0_s + k dt_s``, k < n."""

    t0_s: float
    dt_s: float
    n: int

    @property
    def t_s(self) -> np.ndarray:
        return self.t0_s + self.dt_s * np.arange(self.n)


def median_step(t_s: np.ndarray) -> float:
    return float(np.median(np.diff(t_s)))


def common_grid(
    t_a_s: np.ndarray,
    t_b_s: np.ndarray,
    *,
    dt_s: float | None = None,
    max_samples: int = MAX_GRID_SAMPLES,
) -> Grid:
    """Uniform grid over the overlap of two time axes; no overlap raises ValueError."""
    start = max(float(t_a_s[0]), float(t_b_s[0]))
    end = min(float(t_a_s[-1]), float(t_b_s[-1]))
    if not end > start:
        raise ValueError(
            f"no common time window: model {t_a_s[0] * 1e6:.3f}..{t_a_s[-1] * 1e6:.3f} us, "
            f"test {t_b_s[0] * 1e6:.3f}..{t_b_s[-1] * 1e6:.3f} us"
        )
    step = dt_s or max(median_step(t_a_s), median_step(t_b_s))
    n = int(math.floor((end - start) / step * (1 + 1e-12))) + 1
    if n > max_samples:
        step = (end - start) / (max_samples - 1)
        n = max_samples
    return Grid(start, step, n)


def on_grid(t_s: np.ndarray, values: np.ndarray, grid: Grid) -> np.ndarray:
    """Linear interpolation of the finite samples of ``values`` onto ``grid`` (gaps bridged)."""
    ok = np.isfinite(values)
    if ok.sum() < 2:
        raise ValueError("fewer than 2 valid samples")
    return np.interp(grid.t_s, t_s[ok], values[ok])


def valid_span(t_s: np.ndarray, values: np.ndarray) -> np.ndarray:
    """The time axis cut to the first..last finite sample (missing ends are not compared)."""
    ok = np.flatnonzero(np.isfinite(values))
    return t_s[ok[0] : ok[-1] + 1]


def trigger_offset(
    model: np.ndarray, test: np.ndarray, dt_s: float, *, max_lag_fraction: float = 0.2
) -> dict:
    """Estimated time by which the model lags the test [us] (cross-correlation); not applied.

    For each lag up to ``max_lag_fraction`` of the window, the Pearson correlation of the
    overlapping parts (as in ISO/TS 18571's phase search, so a curve's mean and the shrinking
    overlap do not bias the lag toward zero); the best lag is refined by a parabola through
    the peak and its neighbours.
    """
    n = model.size
    max_lag = max(1, int(max_lag_fraction * n))
    if n < 4 or np.ptp(model) == 0 or np.ptp(test) == 0:
        return {"lag_us": 0.0, "correlation": None, "applied": False}
    lags = np.arange(-max_lag, max_lag + 1)
    corr = lagged_correlation(
        np.ascontiguousarray(test, dtype=float), np.ascontiguousarray(model, dtype=float), max_lag
    )
    corr = np.where(np.isfinite(corr), corr, -np.inf)
    k = int(np.argmax(corr))
    frac = 0.0
    if 0 < k < corr.size - 1 and np.all(np.isfinite(corr[k - 1 : k + 2])):
        y0, y1, y2 = corr[k - 1], corr[k], corr[k + 1]
        curv = y0 - 2 * y1 + y2
        if curv < 0:
            frac = 0.5 * (y0 - y2) / curv
    lag = (lags[k] + frac) * dt_s
    return {"lag_us": float(lag * 1e6), "correlation": float(corr[k]), "applied": False}


def estimate_sigma(t_s: np.ndarray, values: np.ndarray) -> tuple[float, str]:
    """Noise standard deviation of a channel and the method used (see module doc)."""
    ok = np.isfinite(values)
    t, v = t_s[ok], values[ok]
    pre = v[t < 0.0]
    if pre.size >= 16:
        return float(np.std(pre, ddof=1)), "pre-trigger standard deviation (t < 0)"
    if v.size < 5:
        return 0.0, "too few samples to estimate; taken as 0"
    d2 = v[:-2] - 2.0 * v[1:-1] + v[2:]
    mad = float(np.median(np.abs(d2 - np.median(d2))))
    return 1.4826 * mad / math.sqrt(6.0), "second-difference median absolute deviation"
