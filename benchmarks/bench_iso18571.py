"""ISO/TS 18571 rating speed: ours (numba) per 2,000-sample pair, and the TU Graz reference
(objective-rating-metrics) on one pair with the difference in R. Prints figures; asserts nothing.

Run: .venv/bin/python benchmarks/bench_iso18571.py [--n 2000] [--repeats 30] [--no-reference]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout

from solver.validation.iso18571 import iso18571  # noqa: E402


def pair(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, n)
    ref = np.sin(2 * np.pi * 2.3 * t) * np.exp(-1.5 * t) + rng.normal(0, 0.01, n)
    cmp = 1.15 * np.sin(2 * np.pi * 2.3 * (t - 0.04)) * np.exp(-1.2 * t) + rng.normal(0, 0.02, n)
    return ref, cmp


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--n", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--no-reference", action="store_true")
    args = parser.parse_args()

    ref, cmp = pair(args.n)
    t0 = time.perf_counter()
    ours = iso18571(ref, cmp)  # first call: numba compile or cache load
    first_ms = (time.perf_counter() - t0) * 1e3
    times = []
    for k in range(args.repeats):
        r, c = pair(args.n, seed=k + 1)
        t0 = time.perf_counter()
        iso18571(r, c)
        times.append((time.perf_counter() - t0) * 1e3)
    print(
        f"ours: n = {args.n}: median {statistics.median(times):.2f} ms per pair "
        f"(min {min(times):.2f}, max {max(times):.2f}, {args.repeats} pairs); "
        f"first call incl. compile/cache load {first_ms:.0f} ms"
    )
    print(
        f"ours: R = {ours['R']:.6f} (Z {ours['Z']:.4f}, EP {ours['EP']:.4f}, "
        f"EM {ours['EM']:.4f}, ES {ours['ES']:.4f}, shift {ours['shift_samples']})"
    )
    if args.no_reference:
        return
    from objective_rating_metrics.rating import ISO18571

    t = np.arange(args.n) * 1e-4
    t0 = time.perf_counter()
    rating = ISO18571(np.column_stack([t, ref]), np.column_stack([t, cmp]))
    r_ref = rating.overall_rating(-1)
    ref_s = time.perf_counter() - t0
    print(
        f"reference (objective-rating-metrics): {ref_s:.2f} s for the same pair, "
        f"R = {r_ref:.6f}; |delta R| = {abs(r_ref - ours['R']):.2e}"
    )


if __name__ == "__main__":
    main()
