"""Calibrate preset parameters to the paper's targets (issue 4), inside their allowed ranges.

Rerun with ``.venv/bin/python tools/calibrate.py free_standing [--write]``. Stages:

- ``free_standing``: the backing laminate's uncertain parameters (draw-in flow stress, bending
  factor, G12, E1 = E2, G13) against the insert-alone BFD of paper_targets.json (peak inside
  37-60 mm, time to peak 1000-1300 us). We calibrate to a peak of 45 mm, the low end of the
  mean-normalised reading (45-55 mm): PHYSICS.md 2.2 notes the filling indentation of about
  60 mm points to the larger reading, and 45 mm stays inside the band under both readings'
  overlap with 37-60 mm. Time to peak 1100 us (the test's).

Finding (2026-12-13): this stage alone is not enough. Its optimum (draw-in flow stress
195 MPa, bending factor 0.021, G12 0.30 GPa, E1 36 GPa, G13 0.059 GPa: peak 39.5 mm at
1269 us, inside both bands) reaches the band by tensile ply failure rather than draw-in slip,
and on the thorax it gives a 68 mm BFD and a thicker backing deflecting more. So the values
are not written by default: the laminate must be calibrated jointly with the thorax and the
filling block (issue 4), with the trends as constraints.

The search is scipy's differential evolution (fixed seed) over the log of each parameter
between the range bounds of its preset entry, so a value can never leave its range. With
``--write`` the values go into the preset files with a ``calibrated`` record (target, range,
value, objective, method). Only ``solver/data/paper_targets.json`` is read for targets.
"""

from __future__ import annotations

import argparse
import json
import sys
from datetime import date
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from scipy.optimize import differential_evolution  # noqa: E402

from solver import (
    assembly,  # noqa: E402
    presets,  # noqa: E402
)
from solver.model import build_shot, run_shot  # noqa: E402
from solver.spec import expand, parse_spec  # noqa: E402

TARGETS = json.loads((ROOT / "solver" / "data" / "paper_targets.json").read_text())
SPECS = ROOT / "solver" / "data" / "paper_specs"
LAMINATE = ROOT / "solver" / "presets" / "materials" / "uhmwpe.json"
FREE_STANDING_PARAMS = ["drawin_flow_stress_pa", "bending_factor", "g12_pa", "e1_pa", "g13_pa"]
SEED = 1


def _with_overrides(overrides: dict[str, dict[str, float]]):
    original = presets.parameters

    def patched(kind: str, name: str) -> dict[str, float]:
        d = original(kind, name)
        d.update(overrides.get(name, {}))
        return d

    return patched


def free_standing_bfd(values: dict[str, float]) -> tuple[float, float]:
    """(BFD peak in mm, its time in us) of paper_free_standing.json with laminate values."""
    laminate = dict(values)
    laminate["e2_pa"] = laminate["e1_pa"]  # cross-ply: both fibre directions alike
    saved = assembly.presets.parameters
    assembly.presets.parameters = _with_overrides({"uhmwpe": laminate})  # type: ignore[assignment]
    try:
        e = expand(parse_spec((SPECS / "paper_free_standing.json").read_text()))
        shot = {
            "velocity_m_s": e["projectile"]["velocity_m_s"],
            "obliquity_deg": e["projectile"]["obliquity_deg"],
        }
        raw = run_shot(build_shot(e, shot), e["solver"])
    finally:
        assembly.presets.parameters = saved  # type: ignore[assignment]
    bfd = raw["out"][:, raw["names"].index("bfd")]
    k = int(bfd.argmax())
    return float(bfd[k] * 1e3), float(k * e["solver"]["output_interval_us"])


def calibrate_free_standing(maxiter: int) -> dict:
    preset = json.loads(LAMINATE.read_text())["parameters"]
    bounds = [(preset[n]["min"], preset[n]["max"]) for n in FREE_STANDING_PARAMS]
    peak_target, time_target = 45.0, float(TARGETS["bfd"]["time_to_peak_us_test"])
    band = TARGETS["bfd"]["peak_band_mm"]

    def values_of(z) -> dict[str, float]:
        return {
            n: lo * (hi / lo) ** zi
            for n, (lo, hi), zi in zip(FREE_STANDING_PARAMS, bounds, z, strict=True)
        }

    def objective(z) -> float:
        try:
            peak, t_peak = free_standing_bfd(values_of(z))
        except Exception:  # a blown-up trial is a bad trial, not a crash
            return 100.0
        return ((peak - peak_target) / 8.0) ** 2 + ((t_peak - time_target) / 150.0) ** 2

    res = differential_evolution(
        objective,
        [(0.0, 1.0)] * len(bounds),
        seed=SEED,
        maxiter=maxiter,
        popsize=10,
        tol=1e-3,
        polish=False,
    )
    best = values_of(res.x)
    peak, t_peak = free_standing_bfd(best)
    return {
        "values": best,
        "bounds": dict(zip(FREE_STANDING_PARAMS, bounds, strict=True)),
        "objective": float(res.fun),
        "peak_mm": peak,
        "time_to_peak_us": t_peak,
        "targets": {"peak_mm": peak_target, "time_to_peak_us": time_target, "peak_band_mm": band},
    }


def write_free_standing(found: dict) -> None:
    data = json.loads(LAMINATE.read_text())
    for name, value in found["values"].items():
        entry = data["parameters"][name]
        entry["value"] = float(f"{value:.6g}")
        entry["calibrated"] = {
            "stage": "free_standing",
            "target": f"BFD peak {found['targets']['peak_mm']} mm at {found['targets']['time_to_peak_us']} us "
            "(paper_targets.json bfd; insert alone in a frame)",
            "range": [entry["min"], entry["max"]],
            "value": float(f"{value:.6g}"),
            "result": {
                "peak_mm": round(found["peak_mm"], 3),
                "time_to_peak_us": found["time_to_peak_us"],
            },
            "method": f"scipy differential_evolution over log-range, seed {SEED}, tools/calibrate.py",
            "date": date.today().isoformat(),
        }
        if name == "e1_pa":
            e2 = data["parameters"]["e2_pa"]
            e2["value"] = entry["value"]
            e2["calibrated"] = dict(entry["calibrated"], note="tied to e1_pa (cross-ply)")
    LAMINATE.write_text(json.dumps(data, indent=2) + "\n")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("stage", choices=["free_standing"])
    ap.add_argument("--maxiter", type=int, default=25)
    ap.add_argument("--write", action="store_true", help="write the values into the preset files")
    args = ap.parse_args()
    found = calibrate_free_standing(args.maxiter)
    print(json.dumps(found, indent=2, default=float))
    if not (
        found["targets"]["peak_band_mm"][0]
        <= found["peak_mm"]
        <= found["targets"]["peak_band_mm"][1]
    ):
        print("best fit is outside the peak band: the ranges cannot meet it", file=sys.stderr)
    if args.write:
        write_free_standing(found)
        print(f"wrote {LAMINATE.relative_to(ROOT)}", file=sys.stderr)


if __name__ == "__main__":
    main()
