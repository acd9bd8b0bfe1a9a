"""ISO/TS 18571:2014 objective rating of a comparison (model) curve against a reference (test).

R = wZ Z + wP EP + wM EM + wS ES with (0.4, 0.2, 0.2, 0.2); grades: excellent > 0.94,
good > 0.80, fair > 0.58, poor otherwise.
- Corridor Z: inner and outer half widths a0 |ref|max and b0 |ref|max (a0 0.05, b0 0.5); a sample
  scores 1 inside, 0 outside, ((b - |d|)/(b - a))^kz between (kz 2); Z is the mean score.
- Phase EP: the comparison is shifted left and right by up to floor(0.2 N) samples; the shift
  with the largest Pearson correlation over the overlap wins (left tried first, only a strictly
  larger value replaces, so the smallest shift wins ties); EP = ((0.2 N - n)/(0.2 N))^kp.
- Magnitude EM: on the shifted pair, dynamic time warping (squared-difference cost, steps
  (-1,0), (0,-1), (-1,-1) of weight 1, Sakoe-Chiba band ceil(0.1 N) - 1); the error
  eps = ||c_w - r_w||_1 / ||r_w||_1 on the warped pair; EM = ((eps_m - eps)/eps_m)^km, eps_m 0.5.
- Slope ES: central-difference derivatives of the shifted pair smoothed by a 9-point moving
  average (1-, 3-, 5-, 7-point means at the ends); eps = ||c' - r'||_1 / ||r'||_1;
  ES = (2 - eps)/2, clipped to [0, 1].
Conventions (shift search order, DTW tie-breaking, end smoothing) follow the TU Graz reference
implementation (PyPI ``objective-rating-metrics`` 1.3, ``rating.py``), which this module is
tested against. Ours is O(N^2 / 5) for the phase search and O(N^2 / 5) for the banded DTW,
both compiled with numba, instead of the reference's full N x N cost matrix.
ISO 18571 asks for 10 kHz sampling of crash pulses; our events last microseconds, so the curves
are rated on the comparison's own uniform grid [A: the rating is invariant to dt except through
the number of samples].
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..signal.correlation import pearson

GRADES = ((0.94, "excellent"), (0.80, "good"), (0.58, "fair"))


def grade(r: float) -> str:
    """ISO/TS 18571 grade of an overall rating."""
    for threshold, name in GRADES:
        if r > threshold:
            return name
    return "poor"


@numba.njit(cache=True, nogil=True)
def phase_shift(ref, cmp, window_size):
    """Signed best shift and its correlation; > 0: comparison shifted left (it lags)."""
    n = ref.size
    best = pearson(ref, cmp, 0, 0, n)
    shift = 0
    for idx in range(1, window_size):
        m = n - idx
        left = pearson(ref, cmp, 0, idx, m)  # ref[:-idx] with cmp[idx:]
        if left > best:
            best = left
            shift = idx
        right = pearson(ref, cmp, idx, 0, m)  # ref[idx:] with cmp[:-idx]
        if right > best:
            best = right
            shift = -idx
    return shift, best


@numba.njit(cache=True, nogil=True)
def dtw_l1_error(x, y, band):
    """||x_w - y_w||_1 / ||y_w||_1 along the DTW path of x (rows) against y (columns)."""
    n = x.size
    m = y.size
    width = 2 * band + 1
    inf = np.inf
    d = np.full((n, width), inf)  # d[i, j - i + band]
    for i in range(n):
        j_lo = max(0, i - band)
        j_hi = min(m - 1, i + band)
        for j in range(j_lo, j_hi + 1):
            diff = x[i] - y[j]
            cost = diff * diff
            if i == 0 and j == 0:
                d[0, band] = cost
                continue
            best = inf
            if i > 0 and abs(i - 1 - j) <= band:  # (-1, 0)
                best = d[i - 1, j - i + 1 + band]
            if j > 0 and j - 1 >= j_lo:  # (0, -1)
                v = d[i, j - 1 - i + band]
                if v < best:
                    best = v
            if i > 0 and j > 0:  # (-1, -1)
                v = d[i - 1, j - i + band]
                if v < best:
                    best = v
            if best != inf:
                d[i, j - i + band] = best + cost
    # backtrack from (n-1, m-1); candidates in the reference's pattern order, first minimum wins
    i = n - 1
    j = m - 1
    num = abs(x[i] - y[j])
    den = abs(y[j])
    while not (i == 0 and j == 0):
        c0 = inf
        c1 = inf
        c2 = inf
        if i > 0 and abs(i - 1 - j) <= band:
            c0 = d[i - 1, j - i + 1 + band]
        if j > 0 and abs(i - j + 1) <= band:
            c1 = d[i, j - 1 - i + band]
        if i > 0 and j > 0:
            c2 = d[i - 1, j - i + band]
        if c0 == inf and c1 == inf and c2 == inf:
            break
        if c0 <= c1 and c0 <= c2:
            i -= 1
        elif c1 <= c2:
            j -= 1
        else:
            i -= 1
            j -= 1
        num += abs(x[i] - y[j])
        den += abs(y[j])
    return num / den if den > 0.0 else np.inf


def _smoothed_slope(v: np.ndarray) -> np.ndarray:
    d0 = np.gradient(v)
    d = np.empty_like(d0)
    for idx, nr in enumerate((1, 3, 5, 7)):
        d[idx] = d0[:nr].sum() / nr
        d[-idx - 1] = d0[-nr:].sum() / nr
    d[4:-4] = np.convolve(d0, np.ones(9) / 9, mode="valid")
    return d


def iso18571(
    reference: np.ndarray,
    comparison: np.ndarray,
    *,
    a0: float = 0.05,
    b0: float = 0.5,
    kz: float = 2.0,
    kp: float = 1.0,
    km: float = 1.0,
    eps_m: float = 0.5,
    eps_s: float = 2.0,
    max_shift: float = 0.2,
    weights: tuple[float, float, float, float] = (0.4, 0.2, 0.2, 0.2),
) -> dict:
    """ISO/TS 18571 rating of ``comparison`` (model) against ``reference`` (test), same grid.

    Returns ``{"R", "Z", "EP", "EM", "ES", "grade", "shift_samples", "shift_correlation"}``;
    ``shift_samples`` > 0 means the comparison lags the reference by that many samples.
    """
    ref = np.ascontiguousarray(reference, dtype=np.float64)
    cmp = np.ascontiguousarray(comparison, dtype=np.float64)
    if ref.shape != cmp.shape or ref.ndim != 1:
        raise ValueError("reference and comparison must be 1-D arrays of one length")
    n = ref.size
    if n < 10:
        raise ValueError(f"ISO 18571 needs at least 10 samples, got {n}")
    if not (np.all(np.isfinite(ref)) and np.all(np.isfinite(cmp))):
        raise ValueError("ISO 18571 needs finite samples")

    # corridor (unshifted curves)
    t_norm = float(np.max(np.abs(ref)))
    diff = np.abs(ref - cmp)
    if t_norm == 0.0:
        z = float(np.mean(diff == 0.0))
    else:
        inner, outer = a0 * t_norm, b0 * t_norm
        score = ((outer - diff) / (outer - inner)) ** kz
        score[diff < inner] = 1.0
        score[diff > outer] = 0.0
        z = float(score.mean())

    # phase
    window_size = int(math.floor(n * round(max_shift, 2)) + 1)
    shift, rho = phase_shift(ref, cmp, window_size)
    allowed = n * round(max_shift, 2)
    if shift == 0:
        ep = 1.0
    elif abs(shift) >= allowed:
        ep = 0.0
    else:
        ep = ((allowed - abs(shift)) / allowed) ** kp
    if shift > 0:
        r_s, c_s = ref[:-shift], cmp[shift:]
    elif shift < 0:
        r_s, c_s = ref[-shift:], cmp[:shift]
    else:
        r_s, c_s = ref, cmp

    # magnitude (DTW on the shifted pair)
    band = int(math.ceil(0.1 * r_s.size)) - 1
    e_mag = dtw_l1_error(np.ascontiguousarray(c_s), np.ascontiguousarray(r_s), max(band, 0))
    if e_mag == 0.0:
        em = 1.0
    elif e_mag > eps_m:
        em = 0.0
    else:
        em = ((eps_m - e_mag) / eps_m) ** km

    # slope
    dr, dc = _smoothed_slope(r_s), _smoothed_slope(c_s)
    norm = float(np.sum(np.abs(dr)))
    e_slope = (
        float(np.sum(np.abs(dc - dr))) / norm if norm > 0 else (0.0 if np.all(dc == dr) else np.inf)
    )
    if e_slope <= 0:
        es = 1.0
    elif e_slope >= eps_s:
        es = 0.0
    else:
        es = (eps_s - e_slope) / eps_s

    wz, wp, wm, ws = weights
    r = wz * z + wp * ep + wm * em + ws * es
    return {
        "R": float(r),
        "Z": float(z),
        "EP": float(ep),
        "EM": float(em),
        "ES": float(es),
        "grade": grade(r),
        "shift_samples": int(shift),
        "shift_correlation": float(rho),
    }
