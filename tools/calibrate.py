"""Calibrate the presets' uncertain parameters to the paper's three set-ups (issue 4).

Rerun: ``.venv/bin/python tools/calibrate.py all [--write]`` (or some stages: ``armour``,
``filling``, ``tissue``; ``check`` runs the paper's trends and table with the stored values;
``reach`` measures how far each row can move inside the ranges, ``calibration_reach.py``).
One parameter set serves all three set-ups; every value stays inside the ``min``/``max`` of
its preset entry (the search runs over the unit cube mapped onto those bounds). Targets come
only from ``solver/data/paper_targets.json``. With ``--write`` the values go into the preset
files with a ``calibrated`` record (stage, target, range, value, result, method, date).

Stages (each fixes what the next one sees; the code of each is in its module):

1. ``armour`` (``calibration_armour.py``): projectile, strike face and laminate against the
   insert-alone BFD.
2. ``filling`` (``calibration_tissue.py``): the filling's shear modulus against the
   filling-block indentation.
3. ``tissue`` (``calibration_tissue.py``): the thorax's tissue parameters against the thorax
   bands, with the paper's trends as constraints.

The parameters, their preset entries and the patched solves are in ``calibration_common.py``.
The search is scipy's differential evolution (seed ``SEED``) or bounded Brent; evaluations run
the solver's own ``build_shot``/``run_shot`` path through ``solver.simulate`` with the preset
loader patched (``overrides``), never editing files until ``--write``.
"""

from __future__ import annotations

import argparse
import json
import sys
from datetime import date
from pathlib import Path

import numpy as np
from calibration_armour import (
    ARMOUR_TRIES,
    BFD_RANGE_READING_MM,
    BFD_TARGET_MM,
    BFD_TIME_US,
    calibrate_armour,
    membrane_modulus,
    readings_in_bands,
    sequence_runs,
    thorax_converges,
)
from calibration_common import (
    ALL,
    ARMOUR,
    FINE_MESH,
    PRESETS,
    ROOT,
    SEED,
    SPEC_FILES,
    TIES,
    _entry,
    log,
    run,
    stored_value,
)
from calibration_reach import RECORD, study, write_record
from calibration_tissue import (
    INDENT_TARGET_MM,
    TRIES,
    calibrate_filling,
    calibrate_tissue,
    fine_mesh_ok,
    thorax_rows_in_band,
    trend_checks,
)

from solver import presets
from solver.outputs.paper_compare import compare_with_paper
from solver.paper import format_paper_table


def table(values: dict[str, float]) -> list[dict]:
    return compare_with_paper(**{s: run(s, values).summary for s in SPEC_FILES})


PROVISIONAL = (
    " Provisional value from a first sweep of the free-standing BFD (issue 2); calibration "
    "against paper_targets.json is issue 4."
)


def strip_provisional(source: str) -> str:
    """A preset entry's source without the note that its value was provisional: the armour's
    sentence (``PROVISIONAL``) or a trailing "Provisional: ..." (the muscle's G)."""
    source = source.replace(PROVISIONAL, "")
    k = source.find(" Provisional: ")
    return source if k < 0 else source[:k]


def write(
    values: dict[str, float],
    stage_of: dict[str, str],
    rows: list[dict],
    checks: dict[str, dict] | None = None,
) -> list[Path]:
    """Write values and ``calibrated`` records into the preset files; ``checks[stage]`` (the
    constraints a stage's value was accepted under, as measured) goes into its records."""
    result = {r["quantity"]: r["value"] for r in rows}
    targets = {
        "armour": f"free-standing BFD peak {BFD_TARGET_MM} mm (mean-normalised reading; "
        f"range-normalised {BFD_RANGE_READING_MM} mm not used; band 37-60 mm) at "
        f"{BFD_TIME_US:g} us (band 1000-1300 us); "
        "no tensile ply failure; E_m 0.5-5 GPa (paper_targets.json bfd)",
        "filling": f"filling-block indentation {INDENT_TARGET_MM:.2f} mm (band 52.7-66.1 mm; "
        "paper_targets.json filling_indentation)",
        "tissue": "thorax bands of paper_targets.json (vc_local, attenuation_pct, "
        "stage_III_events_us), least squares in band half-widths",
    }
    keys = {
        "armour": ["bfd_peak_mm", "bfd_time_to_peak_us"],
        "filling": ["filling_indentation_mm"],
        "tissue": [r["quantity"] for r in rows if r["setup"] == "thorax"],
    }
    method = {
        "armour": f"scipy.optimize.differential_evolution, seed {SEED}, unit cube on the ranges",
        "filling": "log grid over the range and bisection on the body mesh's validity "
        "(untangled runs only)",
        "tissue": f"scipy.optimize.differential_evolution, seed {SEED}, sobol init",
    }
    files: dict[tuple[str, str], dict] = {}
    for name, value in values.items():
        stage = stage_of[name]
        kind, preset, path, _ = ALL[name]
        for k, p, pa in [(kind, preset, path), *TIES.get(name, [])]:
            data = files.setdefault((k, p), presets.load(k, p))
            e = _entry(data, pa)
            e["value"] = float(value)  # full precision: the record must reproduce
            e["source"] = strip_provisional(e["source"])
            e["calibrated"] = {
                "stage": stage,
                "target": targets[stage],
                "range": [e["min"], e["max"]],
                "value": e["value"],
                "result": {q: result.get(q) for q in keys[stage]},
                "method": method[stage] + "; tools/calibrate.py",
                "date": date.today().isoformat(),
            }
            if checks and stage in checks:
                e["calibrated"]["checks"] = checks[stage]
            if (k, p, pa) != (kind, preset, path):
                e["calibrated"]["note"] = f"tied to {preset}:{path}"
    out = []
    for (k, p), data in files.items():
        f = PRESETS / k / f"{p}.json"
        f.write_text(json.dumps(data, indent=2) + "\n")
        out.append(f)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "stage",
        nargs="+",
        choices=["all", "armour", "filling", "tissue", "check", "reach"],
        help="one or more stages, run in the order armour, filling, tissue",
    )
    ap.add_argument("--maxiter", type=int, default=60, help="armour generations")
    ap.add_argument("--tissue-maxiter", type=int, default=5, help="tissue generations")
    ap.add_argument("--write", action="store_true", help="write the values into the preset files")
    ap.add_argument("--workers", type=int, default=1, help="processes for the armour search")
    ap.add_argument(
        "--resume", metavar="STAGES.json", help="values of earlier stages: {stage: {name: value}}"
    )
    args = ap.parse_args()
    values = {n: stored_value(n) for n in ALL}
    stage_of: dict[str, str] = {}
    checks: dict[str, dict] = {}
    if args.resume:
        for stage, found in json.loads(Path(args.resume).read_text()).items():
            values.update(found)
            stage_of.update(dict.fromkeys(found, stage))
    stages = {"armour", "filling", "tissue"} if "all" in args.stage else set(args.stage)
    if "reach" in stages:
        record = study(values)
        write_record(record)
        print(RECORD.read_text())
        print(f"wrote {RECORD.relative_to(ROOT)}", file=sys.stderr)
        return
    blocked = ""  # why nothing may be written: the armour found no value it may write
    if "armour" in stages:
        candidates = calibrate_armour(args.maxiter, {n: values[n] for n in ARMOUR}, args.workers)
        # the thorax's mesh convergence is a constraint: the best candidate that keeps it
        found, armour_ok = candidates[0][0], False
        for k, (cand, misfit) in enumerate(candidates[:ARMOUR_TRIES]):
            readings = readings_in_bands({**values, **cand})
            if readings is None:
                continue
            conv = thorax_converges({**values, **cand})
            group = sequence_runs({**values, **cand}) if conv["ok"] else {"ok": False}
            log(f"armour candidate {k}", {**cand, "misfit": misfit, "thorax": conv, "group": group})
            if conv["ok"] and group["ok"]:
                found, armour_ok = cand, True
                checks["armour"] = {
                    "candidate_rank": k,
                    "misfit": misfit,
                    "free_standing_mesh_scale_0.5": readings[FINE_MESH],
                    "thorax_mesh_1_vs_0.5": conv,
                    "five_shot_group": group,
                }
                break
        if not armour_ok:
            blocked = (
                "no in-band armour candidate keeps the thorax's mesh convergence and the "
                "five-shot group running"
            )
        values.update(found)
        stage_of.update(dict.fromkeys(found, "armour"))
        log("armour", found)
    if "filling" in stages:
        found, checks["filling"] = calibrate_filling(values)
        values.update(found)
        stage_of.update(dict.fromkeys(found, "filling"))
        log("filling", found)
    if "tissue" in stages:
        # the paper's trends are constraints: the best candidate that keeps all of them and the
        # thorax's mesh convergence (BFD peak and compression, as for the armour), and it must
        # bring more of the thorax's rows into their bands than the stored tissues do
        stored_in_band = thorax_rows_in_band(values)
        tissue_why = "no tissue candidate keeps the paper's trends and the thorax's convergence"
        for k, (found, misfit) in enumerate(calibrate_tissue(values, args.tissue_maxiter)[:TRIES]):
            trends = trend_checks({**values, **found})
            conv = thorax_converges({**values, **found}) if trends["ok"] else {"ok": False}
            log(f"tissue candidate {k}", {**found, "misfit": misfit, "trends": trends,
                                          "thorax": conv})  # fmt: skip
            if not (trends["ok"] and conv["ok"]):
                continue
            in_band = thorax_rows_in_band({**values, **found})
            if in_band <= stored_in_band:
                tissue_why = (
                    f"the best tissue candidate that keeps the trends and the convergence "
                    f"(rank {k}, misfit {misfit:.4g}) has {in_band} thorax rows in band, the "
                    f"stored tissues {stored_in_band}"
                )
                break
            values.update(found)
            stage_of.update(dict.fromkeys(found, "tissue"))
            checks["tissue"] = {
                "candidate_rank": k,
                "misfit": misfit,
                "thorax_rows_in_band": in_band,
                "trends": trends,
                "thorax_mesh_1_vs_0.5": conv,
            }
            tissue_why = ""
            break
        if tissue_why:
            print(f"tissue values not taken: {tissue_why}", file=sys.stderr)
    rows = table(values)
    print(json.dumps({"values": values, "trends": trend_checks(values)}, indent=2, default=float))
    print(format_paper_table(rows), file=sys.stderr)
    print("membrane modulus E_m =", f"{membrane_modulus(values) / 1e9:.3g} GPa", file=sys.stderr)
    if args.write and blocked:
        print(f"not written: {blocked}", file=sys.stderr)
    elif args.write and stage_of and not fine_mesh_ok(values):
        # the 2026-12-13 joint set did this: its impulse inverts the axis muscle element at
        # mesh_scale 0.5 (tests/verification/test_convergence.py), so it is reported, not written
        print("not written: the paper's thorax fails at mesh_scale 0.5 with these values",
              file=sys.stderr)  # fmt: skip
    elif args.write and stage_of:
        for f in write({n: values[n] for n in stage_of}, stage_of, rows, checks):
            print(f"wrote {f.relative_to(ROOT)}", file=sys.stderr)


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
