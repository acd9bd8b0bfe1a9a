"""Pearson correlation of two sampled curves over an overlap, and over a range of lags.

``r = sum(dx dy) / sqrt(sum(dx^2) sum(dy^2))`` with the means removed over the overlap (two
passes) [L: Pearson product-moment correlation]; ISO/TS 18571's phase search and the trigger
offset estimate (``resample.trigger_offset``) both use it.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def pearson(x, y, ox, oy, n):
    """Pearson correlation of x[ox:ox+n] and y[oy:oy+n] (two-pass; NaN for a constant part)."""
    mx = 0.0
    my = 0.0
    for k in range(n):
        mx += x[ox + k]
        my += y[oy + k]
    mx /= n
    my /= n
    sxy = 0.0
    sxx = 0.0
    syy = 0.0
    for k in range(n):
        dx = x[ox + k] - mx
        dy = y[oy + k] - my
        sxy += dx * dy
        sxx += dx * dx
        syy += dy * dy
    if sxx == 0.0 or syy == 0.0:
        return np.nan
    r = sxy / math.sqrt(sxx * syy)
    return min(1.0, max(-1.0, r))


@numba.njit(cache=True, nogil=True)
def lagged_correlation(ref, cmp, max_lag):
    """Pearson correlation of the overlaps for lags -max_lag..max_lag (> 0: comparison late)."""
    n = ref.size
    out = np.empty(2 * max_lag + 1)
    for k in range(-max_lag, max_lag + 1):
        if k >= 0:
            out[k + max_lag] = pearson(ref, cmp, 0, k, n - k)
        else:
            out[k + max_lag] = pearson(ref, cmp, -k, 0, n + k)
    return out
