"""Speed of ``solver.outputs.summarize`` (almost all of it the paper's stage III/IV fits) on the
histories of a real run: the paper's thorax case (contracts/paper_b1.json at 872.1 m/s, 7.2 deg;
1601 samples at 1 us, 5 stress channels fitted on [72, 1600) us, 6 displacement channels on
[31, 72) us). Prints figures; asserts nothing.

The histories are stored in benchmarks/data/paper_b1_histories.npz (``--regenerate`` runs the
solver again and rewrites it).

Run: .venv/bin/python benchmarks/bench_fits.py [--repeats 15] [--regenerate]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a checkout

from solver.outputs import stages  # noqa: E402
from solver.outputs.fits import fit_channels, fit_displacement, fit_stress  # noqa: E402
from solver.outputs.summary import summarize  # noqa: E402
from solver.result import Histories  # noqa: E402

DATA = Path(__file__).resolve().parent / "data" / "paper_b1_histories.npz"
CONTRACT = ROOT / "examples" / "paper_b1.json"
SHOT = {"velocity_m_s": 872.1, "obliquity_deg": 7.2}
SETUP = "am50_right_anterior"


def regenerate(path: Path) -> None:
    """Run the paper_b1 shot and store its histories (SI) with their clock and units."""
    from solver.model import build_shot, run_shot
    from solver.report import shot_histories
    from solver.spec import expand, parse_spec

    expanded = expand(parse_spec(CONTRACT.read_text()))
    model = build_shot(expanded, expanded.shot_list()[0])
    hist = shot_histories(model, run_shot(model, expanded.solver), 1e-6)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(
        path,
        t0_s=hist.t0_s,
        dt_s=hist.dt_s,
        d0_mm=np.nan if model.d0_mm is None else model.d0_mm,
        units=json.dumps(hist.units),
        source=json.dumps({"contract": "paper_b1.json", **SHOT, "out_dt_s": 1e-6}),
        **{f"ch:{name}": v for name, v in hist.channels.items()},
    )


def load(path: Path) -> tuple[Histories, float | None]:
    z = np.load(path)
    channels = {k[3:]: z[k] for k in z.files if k.startswith("ch:")}
    hist = Histories(float(z["t0_s"]), float(z["dt_s"]), channels, json.loads(str(z["units"])))
    d0 = float(z["d0_mm"])
    return hist, None if np.isnan(d0) else d0


def median_ms(fn, repeats: int) -> tuple[float, float]:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times), min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--regenerate", action="store_true")
    args = parser.parse_args()
    if args.regenerate or not DATA.exists():
        regenerate(DATA)
    hist, d0_mm = load(DATA)
    t_us = stages.sample_times_us(hist.t0_s, hist.dt_s, hist.n)
    windows = stages.stage_windows_us(float(t_us[-1]))
    channels = {name: np.asarray(v, dtype=float) for name, v in hist.channels.items()}

    t0 = time.perf_counter()
    fits = fit_channels(t_us, channels, windows)  # first call: numba compile or cache load
    first_ms = (time.perf_counter() - t0) * 1e3
    med, low = median_ms(lambda: summarize(hist, site_preset=SETUP, d0_mm=d0_mm), args.repeats)
    print(f"summarize: median {med:.1f} ms (min {low:.1f}, {args.repeats} runs), {hist.n} samples")
    med, low = median_ms(lambda: fit_channels(t_us, channels, windows), args.repeats)
    print(f"fit_channels: median {med:.1f} ms (min {low:.1f}); first call {first_ms:.0f} ms")
    for name, fit in fits.items():
        stage = fit["stage"]
        mask = stages.window_mask(t_us, windows[stage])
        tw = t_us[mask] - windows[stage][0]
        if stage == "IV":
            y, fn = 1e-6 * channels[name][mask], fit_stress
        else:
            y, fn = 1e3 * channels[name][mask], fit_displacement
        med, _ = median_ms(lambda fn=fn, tw=tw, y=y: fn(tw, y), max(3, args.repeats // 3))
        r2 = fit["r_squared"]
        r2_text = "None" if r2 is None else f"{r2:.4f}"
        print(
            f"  {name:26s} stage {stage:3s} n {fit['n_points']:5d}  {med:6.1f} ms  "
            f"R^2 {r2_text}  converged {fit['converged']}  {fit['message']}"
        )


if __name__ == "__main__":
    main()
