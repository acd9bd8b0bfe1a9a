"""Calibrate the ``compaction`` effect's default permanent set to the paper's multi-hit finding.

Rerun with ``.venv/bin/python tools/calibrate_compaction.py [--write]``.

Target (paper_targets.json ``multi_hit``): over a group of shots on one insert and one
surrogate the right lung's peak pressure does not grow; it fluctuates and trends down as the
surrogate compacts. The sequence is the shipped five-shot example
(``solver/data/paper_specs/paper_b1_five_shots.json``). With ``stiffening`` held at its stated
assumption, the calibrated ``permanent_set`` is the smallest value in its range for which the
right-lung maxima of the shots that meet compacted tissue (shots 2-5) do not trend up: their
least-squares slope against the shot number is <= 0 (bisection to 1e-3; the slope falls as the
set grows because the recessed surface takes load off the sensor). Without compaction those
shots' maxima are flat to slightly rising in this model; the first shot's is higher because the
later impact points lie 30 mm from the sensor.
``--write`` stores it in ``solver/data/compaction_defaults.json`` with a record.
"""

from __future__ import annotations

import argparse
import json
import sys
from datetime import date
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from solver import parse_spec, simulate  # noqa: E402

SEQUENCE = ROOT / "solver" / "data" / "paper_specs" / "paper_b1_five_shots.json"
DEFAULTS = ROOT / "solver" / "data" / "compaction_defaults.json"


def lung_maxima(permanent_set: float, stiffening: float) -> list[float]:
    spec = json.loads(SEQUENCE.read_text())
    spec["effects"] = [
        {"name": "compaction", "params": {"permanent_set": permanent_set, "stiffening": stiffening}}
    ]
    return simulate(parse_spec(spec)).summary["group"]["right_lung_max_pa"]


def does_not_grow(peaks: list[float]) -> bool:
    later = np.asarray(peaks[1:], dtype=float)
    slope = np.polyfit(np.arange(later.size, dtype=float), later, 1)[0]
    return bool(slope <= 0.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true")
    args = ap.parse_args()
    data = json.loads(DEFAULTS.read_text())
    stiffening = data["stiffening"]["value"]
    lo, hi = 0.0, 0.1
    log = {}
    if does_not_grow(peaks := lung_maxima(lo, stiffening)):
        hi = lo
        log[lo] = peaks
    elif not does_not_grow(peaks := lung_maxima(hi, stiffening)):
        print(
            "the range's top does not stop the growth: the mechanism cannot meet it",
            file=sys.stderr,
        )
        lo = hi
    while hi - lo > 1e-3:
        mid = 0.5 * (lo + hi)
        peaks = lung_maxima(mid, stiffening)
        log[mid] = peaks
        if does_not_grow(peaks):
            hi = mid
        else:
            lo = mid
    found = round(hi, 4)
    final = lung_maxima(found, stiffening)
    print(
        json.dumps(
            {"permanent_set": found, "right_lung_max_kpa": [p / 1e3 for p in final]}, indent=2
        )
    )
    if args.write:
        data["permanent_set"] = {
            "value": found,
            "source": (
                f"calibrated {date.today().isoformat()} by tools/calibrate_compaction.py: smallest set "
                f"in [0, 0.1] for which the five-shot right-lung maxima ({', '.join(f'{p / 1e3:.0f}' for p in final)} kPa) "
                "of the shots meeting compacted tissue do not trend up (slope <= 0)"
            ),
        }
        DEFAULTS.write_text(json.dumps(data, indent=2) + "\n")


if __name__ == "__main__":
    main()
