"""Screen and fit of candidate effects (VALIDATION.md 5, steps 1-2).

Parameters are handled in normalised form ``u = (theta - min)/(max - min)`` in [0, 1].

- Probe [A]: every parameter whose default sits at a bound of its range (a strength that is
  off there) moves a quarter of its range away from it; interior defaults (shapes such as a
  time constant) stay. If no parameter is at a bound the first moves a quarter of its range
  toward its farther bound. A derivative at off would miss effects that start at zero (a gap).
- Screen: the probe's signature ``s = y(probe) - y(off)`` against the baseline residual, after
  whitening (``likelihood``); the best step along it, ``a = -<w, s_w>/|s_w|^2``
  clipped to [0, 1/PROBE_FRACTION] (from off to the far end of the range), gives the screen's
  chi2 reduction and the fit's starting point ``u0 = off + a (probe - off)``.
- Line search: the leading candidates are solved along the probe's line at half and all of
  their range (``LINE_FRACTIONS``); with off and the probe that is four points, and the fit
  starts at the minimum of the parabola through the best and its neighbours (a gap or a
  curvature makes chi2 bumpy and far from quadratic over the range, so the linear screen's
  step alone is a poor start).
- Fit: a bounded Gauss-Newton/trust-region iteration done in rounds, so that every round's
  solves can run in parallel (or as child jobs): a round evaluates a trial point and its
  forward-difference neighbours ``u + h e_i``; the trial is accepted when its chi2 is lower;
  the next trial minimises the linearised whitened residual ``|w + J (u - u_c)|`` over the
  box ``[0, 1] & |u - u_c| <= radius`` with ``scipy.optimize.least_squares`` (trf); the radius
  follows the ratio rho of actual to predicted chi2 reduction (below 0.25: a quarter of the
  step; above 0.75 at the box's edge: doubled) [L: Nocedal & Wright, Numerical Optimization
  (2006) ch. 4 and 10]. The best of the trial and its neighbours becomes the centre; a fit
  about to stop whose Jacobian was taken at a neighbour, not at its centre, first takes it
  there (one round of k solves) and goes on with a fresh radius (``rounds._stop``:
  on a chi2 that is far from quadratic a stale secant stops a fit short of its minimum).
  Candidates far behind the leader stop early (``PRUNE_BIC``). The
  Jacobian at the accepted point gives the covariance ``s^2 (J^T J)^-1`` with
  ``s^2 = max(1, chi2/(N - k))``.
- Identifiability: singular values of J (normalised parameters); when the smallest is below
  ``IDENTIFIABLE_RATIO`` of the largest, the parameters are not separately identifiable and the
  identifiable combination (the leading right singular vector) is reported with its interval.
- Likelihood-ratio region [L: Venzon & Moolgavkar, Appl Stat 37 (1988) 87; Bates & Watts,
  Nonlinear Regression Analysis (1988) 6.1]: the solver's response is not smooth at the
  forward-difference scale (the sub-microsecond content of element pressures and of the
  accelerometer moves with tiny shifts in timing: a 0.017 mm change of the chest radius
  moves ``sternum.accel`` by up to 5.5 % of its range), so a secant Jacobian can overstate
  what the data fix (docs/notes/solver-measurements.md). For the leading candidates
  the region ``chi2 <= chi2_min + Z_INTERVAL^2 s^2`` is therefore measured by solves along
  each principal direction v_i of J (its right singular vectors), at ``REGION_MULTIPLES`` of
  the linear half-width ``Z s / sv_i`` on both sides (cut at the range); the region's extent
  on a line is the hull of its points inside (the farthest inside, interpolated toward the
  next one out: rough chi2 makes the set non-convex). A parameter's interval holds the
  bounding box of the ellipsoid with those measured semi-axes (``region_bounds``), and never
  less than the linear interval. The bound counts chi2's roughness: along each line the
  centre and its probes are fitted with a quadratic in the distance, and the residuals'
  pooled RMS sigma_r (``chi2_roughness``) is the scatter of one chi2 reading about a smooth
  chi2; a point is inside when ``chi2 <= chi2_min + Z_INTERVAL^2 s^2 + Z_INTERVAL sqrt(2)
  sigma_r`` (the difference of two readings scatters by sqrt(2) sigma_r) [A]: on the
  compaction sequence (tests/diagnosis/test_diagnosis_sequence.py) chi2's bumps between
  neighbouring points are the size of the bound itself. A region probe that beats its centre
  does not restart the fit.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import least_squares

PROBE_FRACTION = 0.25
LINE_FRACTIONS = (0.5, 1.0)  # of the range from off, along the probe's line
PRUNE_BIC = 100.0  # a fit this far (in chi2) behind the best after a round stops [A]
FD_STEP = 0.05  # forward-difference step, fraction of the range
START_RADIUS = 0.5
MIN_STEP = 0.01
MAX_TRIAL_ROUNDS = 5  # trial points after the first (each round: 1 + k solves)
IDENTIFIABLE_RATIO = 0.2
Z_INTERVAL = 3.0  # +-3 standard errors (99.7 % if Gaussian) [A]
REGION_MULTIPLES = (1.0, 2.0, 4.0)  # region probes, in linear half-widths (module doc) [A]


def _span(effect) -> tuple[np.ndarray, np.ndarray]:
    lo = np.array([p.min for p in effect.params], dtype=float)
    hi = np.array([p.max for p in effect.params], dtype=float)
    return lo, hi


def to_params(effect, u: np.ndarray) -> dict[str, float]:
    lo, hi = _span(effect)
    theta = lo + np.clip(u, 0.0, 1.0) * (hi - lo)
    return {p.name: float(f"{v:.6g}") for p, v in zip(effect.params, theta, strict=True)}


def to_u(effect, params: dict[str, float]) -> np.ndarray:
    lo, hi = _span(effect)
    theta = np.array([params.get(p.name, p.default) for p in effect.params], dtype=float)
    return (theta - lo) / (hi - lo)


def off_u(effect) -> np.ndarray:
    return to_u(effect, effect.defaults())


def probe_u(effect) -> np.ndarray:
    """The probe point (module docstring)."""
    u0 = off_u(effect)
    u = u0.copy()
    moved = False
    for i, ui in enumerate(u0):
        if ui <= 1e-12:
            u[i] = PROBE_FRACTION
            moved = True
        elif ui >= 1.0 - 1e-12:
            u[i] = 1.0 - PROBE_FRACTION
            moved = True
    if not moved and u.size:
        u[0] = u0[0] + PROBE_FRACTION if u0[0] < 0.5 else u0[0] - PROBE_FRACTION
    return u


def line_point(effect, fraction: float) -> np.ndarray:
    """The point ``fraction`` of the range from off along the probe's line."""
    u0 = off_u(effect)
    return np.clip(u0 + fraction / PROBE_FRACTION * (probe_u(effect) - u0), 0.0, 1.0)


def parabola_min(fractions: list[float], chi2s: list[float]) -> float:
    """Minimum of the parabola through the best sampled point and its two neighbours."""
    order = np.argsort(fractions)
    f = np.asarray(fractions, dtype=float)[order]
    c = np.asarray(chi2s, dtype=float)[order]
    b = int(np.argmin(c))
    if b == 0 or b == f.size - 1:
        return float(f[b])
    x, y = f[b - 1 : b + 2], c[b - 1 : b + 2]
    denom = (x[0] - x[1]) * (x[0] - x[2]) * (x[1] - x[2])
    a2 = (x[2] * (y[1] - y[0]) + x[1] * (y[0] - y[2]) + x[0] * (y[2] - y[1])) / denom
    a1 = (x[2] ** 2 * (y[0] - y[1]) + x[1] ** 2 * (y[2] - y[0]) + x[0] ** 2 * (y[1] - y[2])) / denom
    if a2 <= 0:
        return float(f[b])
    return float(np.clip(-a1 / (2 * a2), x[0], x[2]))


def step_bounds(effect) -> tuple[float, float]:
    """Steps a along the probe's line ``off + a (probe - off)`` that stay inside the ranges."""
    u0, d = off_u(effect), probe_u(effect) - off_u(effect)
    lo, hi = -np.inf, np.inf
    for ui, di in zip(u0, d, strict=True):
        if di != 0.0:
            a, b = sorted(((0.0 - ui) / di, (1.0 - ui) / di))
            lo, hi = max(lo, a), min(hi, b)
    return (0.0, 0.0) if lo > hi else (float(lo), float(hi))


def screen_step(
    w_base: np.ndarray, s_w: np.ndarray, bounds: tuple[float, float] = (0.0, 1.0 / PROBE_FRACTION)
) -> tuple[float, float]:
    """Best step a along a whitened signature (within ``bounds``) and the chi2 reduction."""
    ss = float(s_w @ s_w)
    if ss <= 0.0:
        return 0.0, 0.0
    a = float(np.clip(-(w_base @ s_w) / ss, *bounds))
    reduction = float(w_base @ w_base - np.sum((w_base + a * s_w) ** 2))
    return a, reduction


def fd_points(u: np.ndarray) -> list[np.ndarray]:
    """Forward-difference neighbours, stepping inward at the upper bound."""
    out = []
    for i in range(u.size):
        v = u.copy()
        v[i] = u[i] + FD_STEP if u[i] + FD_STEP <= 1.0 else u[i] - FD_STEP
        out.append(v)
    return out


def jacobian(w0: np.ndarray, u0: np.ndarray, neighbours: list[tuple[np.ndarray, np.ndarray]]):
    cols = [(w - w0) / (v - u0)[i] for i, (v, w) in enumerate(neighbours)]
    return np.column_stack(cols) if cols else np.zeros((w0.size, 0))


def linearised_step(w: np.ndarray, jac: np.ndarray, u_c: np.ndarray, radius: float) -> np.ndarray:
    """Minimise |w + J (u - u_c)| over [0, 1] and the trust box (scipy least_squares)."""
    lo = np.maximum(0.0, u_c - radius)
    hi = np.minimum(1.0, u_c + radius)
    hi = np.maximum(hi, lo + 1e-12)
    sol = least_squares(
        lambda u: w + jac @ (u - u_c),
        np.clip(u_c, lo, hi),
        jac=lambda u: jac,
        bounds=(lo, hi),
        method="trf",
        x_scale=1.0,
    )
    return np.asarray(sol.x)


def update_radius(radius: float, step: float, actual: float, predicted: float) -> float:
    """Trust-region radius after a step (module docstring)."""
    rho = actual / predicted if predicted > 0 else (1.0 if actual > 0 else 0.0)
    if rho < 0.25:
        return 0.25 * step
    if rho > 0.75 and step >= 0.99 * radius:
        return 2.0 * radius
    return radius


@dataclass
class FitState:
    """A physical candidate's fit between rounds (all arrays in normalised parameters)."""

    name: str
    center: np.ndarray | None = None
    center_key: str | None = None
    chi2: float = float("inf")
    jac: np.ndarray | None = None
    w: np.ndarray | None = None
    trial: np.ndarray | None = None
    predicted: float = 0.0  # chi2 the linear model predicts at the trial
    line: tuple[float, ...] = ()  # fractions solved along the probe's line
    radius: float = START_RADIUS
    # no refresh before stopping: the Jacobian was taken at the centre, or just refreshed
    jac_fresh: bool = False
    refresh: bool = False  # the trial is the centre: this round takes the Jacobian there
    rounds: int = 0
    done: bool = False
    solves: int = 0
    history: list[dict[str, Any]] = field(default_factory=list)
    evaluated: list[tuple[list[float], float]] = field(default_factory=list)
    # the likelihood-ratio region's probes (``region_probes``) about ``region["center"]``
    region: dict[str, Any] | None = None


def variance_scale(chi2: float, n: int, k: int) -> float:
    """``s^2 = max(1, chi2/(N - k))``: the covariance's scale (module docstring)."""
    return max(1.0, chi2 / max(n - k, 1))


def uncertainty(
    effect,
    u: np.ndarray,
    jac: np.ndarray,
    chi2: float,
    n: int,
    w_mesh: np.ndarray | None = None,
    evaluated: list[tuple[list[float], float]] | None = None,
    region: dict[str, Any] | None = None,
    shift_u: np.ndarray | None = None,
) -> dict[str, Any]:
    """Parameter intervals (95 %) and identifiability from the whitened Jacobian.

    ``w_mesh``: the whitened mesh error (``SHIFT_INFLATION`` x the mesh difference); the
    parameter shift it would cause, ``du = -J^+ w_mesh``, is added to the statistical half-width
    as a systematic bound [A]: a model fitted on one mesh to data from the converged answer is
    biased by that much. ``evaluated``: every solved point of the fit ``(u, chi2)``; those
    within ``Z_INTERVAL^2 s^2`` of the best chi2 lie inside the likelihood-ratio region, so the
    intervals are widened to hold them (where chi2 is bumpy the local Jacobian overstates
    what the data fix) [L: likelihood-ratio intervals, Venzon & Moolgavkar, Appl Stat 37
    (1988) 87]. ``region``: the measured likelihood-ratio region (``region_probes`` solved:
    its ``center``, ``vt`` and ``probes`` with their chi2); its bounding box, plus the same
    systematic shift, widens the intervals and the identifiable combination's. ``shift_u``:
    a second estimate of the systematic shift (``mesh_bias.fine_gauss_newton_shift``);
    the larger of the two is taken, per parameter and for the combination.
    """
    lo, hi = _span(effect)
    k = u.size
    names = [p.name for p in effect.params]
    s2 = variance_scale(chi2, n, k)
    _, sv, vt = np.linalg.svd(jac, full_matrices=False)
    ratio = float(sv[-1] / sv[0]) if sv.size and sv[0] > 0 else 0.0
    with np.errstate(divide="ignore", over="ignore"):
        inv = np.where(sv > 1e-12 * max(sv[0], 1e-300), 1.0 / np.maximum(sv, 1e-300) ** 2, np.inf)
    with np.errstate(invalid="ignore"):
        var_u = np.array([np.sum(vt[:, i] ** 2 * inv) for i in range(k)]) * s2
    var_u = np.where(np.isfinite(var_u), var_u, np.inf)
    half = Z_INTERVAL * np.sqrt(var_u)
    shift = np.zeros(k)
    shifts = []
    if w_mesh is not None and k:
        shifts.append(np.linalg.lstsq(jac, -w_mesh, rcond=1e-10)[0])
    if shift_u is not None and k:
        shifts.append(np.asarray(shift_u, dtype=float))
    if shifts:
        shift = np.max(np.abs(np.array(shifts)), axis=0)  # the larger estimate, per parameter
        half = half + shift
    lo_u = np.maximum(0.0, u - half)
    hi_u = np.minimum(1.0, u + half)
    threshold = chi2 + Z_INTERVAL**2 * s2
    edges = None
    rough = 0.0
    r_center, r_vt = u, np.eye(k)
    if region is not None and region.get("probes"):
        r_center = np.asarray(region["center"], dtype=float)
        r_vt = np.asarray(region["vt"], dtype=float)
        # chi2's bumps move the minimum and every point's chi2 alike: the region's threshold
        # takes Z times the scatter of a difference of two such readings (module docstring)
        rough = chi2_roughness(region["probes"], r_vt.shape[0], region["chi2_center"])
        threshold += Z_INTERVAL * np.sqrt(2.0) * rough
        edges = region_edges(region["probes"], r_vt.shape[0], region["chi2_center"], threshold)
        r_lo, r_hi = region_bounds(r_center, r_vt, edges)
        lo_u = np.maximum(0.0, np.minimum(lo_u, r_lo - shift))
        hi_u = np.minimum(1.0, np.maximum(hi_u, r_hi + shift))
    for point, c2 in evaluated or []:
        if c2 <= threshold:
            lo_u = np.minimum(lo_u, point)
            hi_u = np.maximum(hi_u, point)
    intervals = {}
    for i, name in enumerate(names):
        a = lo[i] + lo_u[i] * (hi[i] - lo[i])
        b = lo[i] + hi_u[i] * (hi[i] - lo[i])
        intervals[name] = [float(a), float(b)]
    ident: dict[str, Any] = {"separately": bool(k <= 1 or ratio >= IDENTIFIABLE_RATIO)}
    ident["singular_value_ratio"] = ratio
    if k > 1 and ratio < IDENTIFIABLE_RATIO:
        v = vt[0] * np.sign(vt[0][np.argmax(np.abs(vt[0]))])
        value = float(v @ u)
        sys_c = max((float(np.abs(v @ d)) for d in shifts), default=0.0)
        half_c = Z_INTERVAL * np.sqrt(s2) / max(float(sv[0]), 1e-300) + sys_c
        ident["combination"] = {n_: float(c) for n_, c in zip(names, v, strict=True)}
        ident["combination_of"] = "normalised parameters (theta - min)/(max - min)"
        ident["value"] = value
        lo_c, hi_c = value - half_c, value + half_c
        if edges is not None:
            # the region's extent along the best-fixed direction (v_0, up to its sign)
            r_c = float(v @ r_center)
            flip = float(np.sign(v @ r_vt[0])) or 1.0
            e_minus, e_plus = (edges[0, 0], edges[0, 1]) if flip > 0 else (edges[0, 1], edges[0, 0])
            lo_c, hi_c = min(lo_c, r_c - e_minus - sys_c), max(hi_c, r_c + e_plus + sys_c)
        ident["interval"] = [lo_c, hi_c]
        ident["note"] = (
            "the data fix only this combination of "
            + ", ".join(names)
            + "; the separate intervals are those the data leave open along the others"
        )
    out = {
        "intervals": intervals,
        "identifiable": ident,
        "s2": s2,
        "mesh_shift_u": shift,
        "chi2_roughness": rough,
    }
    if edges is not None:
        out["region_semi_axes"] = edges
    return out


def box_exit(u: np.ndarray, d: np.ndarray) -> float:
    """Largest t with ``u + t d`` inside [0, 1]^k (d a direction)."""
    t = np.inf
    for ui, di in zip(u, d, strict=True):
        if di > 1e-12:
            t = min(t, (1.0 - ui) / di)
        elif di < -1e-12:
            t = min(t, -ui / di)
    return float(max(t, 0.0))


def region_probes(u: np.ndarray, jac: np.ndarray, s2: float) -> list[dict[str, Any]]:
    """The likelihood-ratio region's probe points (module docstring) about the fit's centre.

    Each probe: ``direction`` i (row of ``vt``), ``sign``, ``t`` (distance along it in
    normalised parameters) and ``u``; the directions are returned with them as ``vt``.
    """
    _, sv, vt = np.linalg.svd(jac, full_matrices=False)
    probes: list[dict[str, Any]] = []
    for i in range(vt.shape[0]):
        t_lin = Z_INTERVAL * np.sqrt(s2) / sv[i] if sv[i] > 1e-12 * max(sv[0], 1e-300) else 1.0
        for sign in (-1.0, 1.0):
            d = sign * vt[i]
            t_max = box_exit(u, d)
            for m in REGION_MULTIPLES:
                t = min(m * t_lin, t_max)
                if t < MIN_STEP:
                    continue
                probes.append(
                    {"direction": i, "sign": sign, "t": float(t), "u": (u + t * d).tolist()}
                )
                if t >= t_max:
                    break
    return probes


def chi2_roughness(probes: list[dict[str, Any]], k: int, chi2_center: float) -> float:
    """The scatter of chi2 about a smooth curve along the region's lines (chi2 units).

    Along each principal direction the centre and its solved probes (both sides, every
    multiple) are fitted with a quadratic in the signed distance t by least squares; the
    residuals' pooled RMS (``n - 3`` degrees of freedom per line) is the roughness. An exactly
    quadratic chi2 gives 0; a rough one (the solver's sub-microsecond sensitivity, module
    docstring) gives the size of its bumps, and a chi2 that is smooth but not quadratic over the
    probes' span counts as rough too, which only widens the region [A].
    """
    ss, dof = 0.0, 0
    for i in range(k):
        pts = [(0.0, chi2_center)] + [
            (p["sign"] * p["t"], p["chi2"])
            for p in probes
            if p["direction"] == i and np.isfinite(p.get("chi2", np.inf))
        ]
        if len(pts) <= 3:
            continue
        t, c = np.array(pts).T
        design = np.vstack([np.ones_like(t), t, t * t]).T
        coef, *_ = np.linalg.lstsq(design, c, rcond=None)
        ss += float(np.sum((c - design @ coef) ** 2))
        dof += len(pts) - 3
    return float(np.sqrt(ss / dof)) if dof else 0.0


def region_edges(
    probes: list[dict[str, Any]], k: int, chi2_center: float, threshold: float
) -> np.ndarray:
    """Semi-axes ``e[i, side]`` (side 0: minus, 1: plus) of the region along each direction.

    The likelihood-ratio region is the set ``chi2 <= threshold``; where chi2 is rough that set
    need not be an interval, and the region's extent is its hull: the farthest probe inside,
    extended toward the next probe beyond it (outside) by linear interpolation of chi2.
    """
    edges = np.zeros((k, 2))
    for i in range(k):
        for side, sign in enumerate((-1.0, 1.0)):
            line = [(0.0, chi2_center)] + sorted(
                (p["t"], p["chi2"]) for p in probes if p["direction"] == i and p["sign"] == sign
            )
            inside = [j for j, (_, c) in enumerate(line) if c <= threshold]
            if not inside:
                continue
            j = inside[-1]
            edge = line[j][0]
            if j + 1 < len(line):
                (t0, c0), (t1, c1) = line[j], line[j + 1]
                edge = t0 + (threshold - c0) / (c1 - c0) * (t1 - t0)
            edges[i, side] = max(edge, 0.0)
    return edges


def region_bounds(
    center: np.ndarray, vt: np.ndarray, edges: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Bounding box of the region: per parameter j, ``u_j +- sqrt(sum_i (e_i v_ij)^2)`` with each
    direction's semi-axis on the side that moves u_j that way (the box of an ellipsoid with
    semi-axes e_i along v_i, one half-ellipsoid per side)."""
    k = center.size
    lo, hi = center.copy(), center.copy()
    for j in range(k):
        up = [edges[i, 1] if vt[i, j] > 0 else edges[i, 0] for i in range(vt.shape[0])]
        down = [edges[i, 0] if vt[i, j] > 0 else edges[i, 1] for i in range(vt.shape[0])]
        hi[j] += float(np.sqrt(np.sum((np.asarray(up) * vt[:, j]) ** 2)))
        lo[j] -= float(np.sqrt(np.sum((np.asarray(down) * vt[:, j]) ** 2)))
    return lo, hi
