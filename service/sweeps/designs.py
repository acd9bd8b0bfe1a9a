"""Design generation: the points of a grid, a Latin hypercube or a Sobol' (Saltelli) sample.

A grid is every combination of the axes' levels (``values``, or ``count`` evenly spaced values
of a ``range``), the first axis varying slowest. A sampled design draws points ``u`` in the
unit cube, ``scipy.stats.qmc.LatinHypercube`` (n points) or SALib's Saltelli scheme on a
scrambled ``scipy.stats.qmc.Sobol`` sequence (``SALib.sample.sobol.sample`` with
``calc_second_order=False``: n base points, n (k + 2) designs for k axes, in the order its
estimator reads them), and maps each coordinate to its axis:

    range [a, b]:             a + u (b - a)
    uniform(low, high):       low + u (high - low)
    normal(mean, sd):         mean + sd Phi^-1(u)
    lognormal(mu, sigma):     exp(mu + sigma Phi^-1(u))
    values v_0 .. v_{k-1}:    v_floor(u k)

``u`` is clipped to [1e-12, 1 - 1e-12] so that an inverse CDF stays finite. The same seed gives
the same designs.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

MAX_DESIGNS = 4096
_U_EPS = 1e-12


class DesignError(ValueError):
    """A design that cannot be made: ``field`` names the part of the request."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


def _levels(i: int, axis: dict[str, Any]) -> list[Any]:
    if axis.get("values") is not None:
        return list(axis["values"])
    if axis.get("range") is not None:
        r = axis["range"]
        if r.get("count") is None:
            raise DesignError(f"axes[{i}].range.count", "a grid needs the range's count of values")
        return [float(v) for v in np.linspace(r["min"], r["max"], int(r["count"]))]
    raise DesignError(
        f"axes[{i}].distribution",
        "a grid takes values or a range with a count; a distribution needs a sampled design "
        "(latin_hypercube or sobol)",
    )


def grid(axes: list[dict[str, Any]]) -> list[list[Any]]:
    """Every combination of the axes' levels, the first axis slowest."""
    levels = [_levels(i, a) for i, a in enumerate(axes)]
    total = math.prod(len(level) for level in levels)
    if total > MAX_DESIGNS:
        counts = " x ".join(str(len(level)) for level in levels)
        raise DesignError(
            "design", f"the grid has {counts} = {total} designs; at most {MAX_DESIGNS}"
        )
    return [list(point) for point in itertools.product(*levels)]


def unit_latin_hypercube(k: int, n: int, seed: int) -> np.ndarray:
    """n points of a k-dimensional Latin hypercube in [0, 1)^k (``scipy.stats.qmc``)."""
    from scipy.stats import qmc

    return np.asarray(qmc.LatinHypercube(d=k, rng=np.random.default_rng(seed)).random(n))


def unit_saltelli(k: int, n: int, seed: int) -> np.ndarray:
    """SALib's Saltelli sample of the unit cube for first and total indices: n (k + 2) rows."""
    from SALib.sample import sobol as saltelli

    problem = {"num_vars": k, "names": [f"x{i}" for i in range(k)], "bounds": [[0.0, 1.0]] * k}
    return np.asarray(
        saltelli.sample(problem, n, calc_second_order=False, scramble=True, seed=seed)
    )


def sobol_problem(axes: list[dict[str, Any]]) -> dict[str, Any]:
    """The SALib problem a ``sobol`` design was sampled on (the unit cube, named by path)."""
    return {
        "num_vars": len(axes),
        "names": [a["path"] for a in axes],
        "bounds": [[0.0, 1.0]] * len(axes),
    }


def map_unit(axis: dict[str, Any], u: np.ndarray) -> list[Any]:
    """The axis's values at the unit coordinates ``u`` (module docstring)."""
    from scipy.stats import norm

    u = np.clip(np.asarray(u, dtype=float), _U_EPS, 1.0 - _U_EPS)
    if axis.get("values") is not None:
        values = list(axis["values"])
        idx = np.minimum((u * len(values)).astype(int), len(values) - 1)
        return [values[int(j)] for j in idx]
    if axis.get("range") is not None:
        lo, hi = float(axis["range"]["min"]), float(axis["range"]["max"])
        return [float(v) for v in lo + u * (hi - lo)]
    d = axis["distribution"]
    if d["kind"] == "uniform":
        x = d["low"] + u * (d["high"] - d["low"])
    elif d["kind"] == "normal":
        x = d["mean"] + d["sd"] * norm.ppf(u)
    else:  # lognormal
        x = np.exp(d["mu"] + d["sigma"] * norm.ppf(u))
    return [float(v) for v in x]


def _check_n(design: dict[str, Any], k: int) -> int:
    n = design.get("n")
    kind = design["kind"]
    if n is None:
        raise DesignError("design.n", f"a {kind} design needs n, its number of designs")
    if kind == "sobol":
        if n < 2 or n & (n - 1):
            raise DesignError(
                "design.n",
                f"a sobol design's n (its base samples) must be a power of 2, at least 2; got {n}",
            )
        if n * (k + 2) > MAX_DESIGNS:
            raise DesignError(
                "design.n",
                f"n = {n} base samples on {k} axes make n (k + 2) = {n * (k + 2)} designs; "
                f"at most {MAX_DESIGNS}",
            )
    elif n > MAX_DESIGNS:
        raise DesignError("design.n", f"{n} designs; at most {MAX_DESIGNS}")
    return int(n)


def points(axes: list[dict[str, Any]], design: dict[str, Any]) -> list[list[Any]]:
    """The design's points, one value per axis each, in design order."""
    kind = design["kind"]
    if kind == "grid":
        if design.get("n") is not None:
            raise DesignError(
                "design.n", "a grid's size is the product of its axes' counts; leave n out"
            )
        return grid(axes)
    k = len(axes)
    n = _check_n(design, k)
    seed = int(design.get("seed") or 0)
    unit = (
        unit_latin_hypercube(k, n, seed) if kind == "latin_hypercube" else unit_saltelli(k, n, seed)
    )
    columns = [map_unit(axis, unit[:, i]) for i, axis in enumerate(axes)]
    return [list(row) for row in zip(*columns, strict=True)]
