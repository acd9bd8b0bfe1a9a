"""Calibrate the presets' uncertain parameters to the paper's three set-ups.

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
from typing import Any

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
    filling_reading,
    fine_mesh_ok,
    thorax_rows_in_band,
    trend_checks,
)

from solver import presets
from solver.outputs.paper_compare import compare_with_paper
from solver.paper import format_paper_table


def table(values: dict[str, float]) -> list[dict]:
    return compare_with_paper(**{s: run(s, values).summary for s in SPEC_FILES})


TARGETS_TEXT = {
    "armour": f"free-standing BFD peak {BFD_TARGET_MM} mm (mean-normalised reading; "
    f"range-normalised {BFD_RANGE_READING_MM} mm not used; band 37-60 mm) at "
    f"{BFD_TIME_US:g} us (band 1000-1300 us); "
    "no tensile ply failure; E_m 0.5-5 GPa (paper_targets.json bfd)",
    "filling": f"filling-block indentation {INDENT_TARGET_MM:.2f} mm (band 52.7-66.1 mm; "
    "paper_targets.json filling_indentation)",
    "tissue": "thorax bands of paper_targets.json (vc_local, attenuation_pct, "
    "stage_III_events_us), least squares in band half-widths",
}
METHOD_TEXT = {
    "armour": f"scipy.optimize.differential_evolution, seed {SEED}, unit cube on the ranges",
    "filling": "log grid over the range and bisection on the body mesh's validity "
    "(untangled runs only)",
    "tissue": f"scipy.optimize.differential_evolution, seed {SEED}, sobol init",
}


def _row_keys(stage: str, rows: list[dict]) -> list[str]:
    """The paper-table rows a stage is calibrated against."""
    if stage == "tissue":
        return [r["quantity"] for r in rows if r["setup"] == "thorax"]
    return {
        "armour": ["bfd_peak_mm", "bfd_time_to_peak_us"],
        "filling": ["filling_indentation_mm"],
    }[stage]


def _record_entries(name: str, files: dict[tuple[str, str], dict]):
    """The preset entries of parameter ``name`` and of the entries tied to it, with a note for
    the tied ones; the files they sit in are loaded once into ``files``."""
    kind, preset, path, _ = ALL[name]
    for k, p, pa in [(kind, preset, path), *TIES.get(name, [])]:
        data = files.setdefault((k, p), presets.load(k, p))
        note = f"tied to {preset}:{path}" if (k, p, pa) != (kind, preset, path) else None
        yield _entry(data, pa), note


def _save(files: dict[tuple[str, str], dict]) -> list[Path]:
    out = []
    for (k, p), data in files.items():
        f = PRESETS / k / f"{p}.json"
        f.write_text(json.dumps(data, indent=2) + "\n")
        out.append(f)
    return out


def write(
    values: dict[str, float],
    stage_of: dict[str, str],
    rows: list[dict],
    checks: dict[str, dict] | None = None,
    declined: dict[str, dict] | None = None,
) -> list[Path]:
    """Write values and ``calibrated`` records into the preset files; ``checks[stage]`` (the
    constraints a stage's value was accepted under, as measured) goes into its records.

    ``declined[stage]`` (``{"found", "rows", "reason", "checks"}``) is a stage that ran and whose
    best value was not taken: its entries keep their values and get a record with
    ``"taken": false``, the value the stage found, the rows it gave there and why it was not
    taken, so the file says that the stored value is the calibration's outcome, not a guess.
    """
    result = {r["quantity"]: r["value"] for r in rows}
    files: dict[tuple[str, str], dict] = {}

    def record(name: str, stage: str, value: float | None, extra: dict[str, Any]) -> None:
        """The ``calibrated`` record of ``name`` and its tied entries; ``value`` is written
        into them when given (a taken stage), else they keep theirs."""
        for e, note in _record_entries(name, files):
            if value is not None:
                e["value"] = float(value)  # full precision: the record must reproduce
            e["calibrated"] = {
                "stage": stage,
                "taken": value is not None,
                "target": TARGETS_TEXT[stage],
                "range": [e["min"], e["max"]],
                "value": e["value"],
                "result": {q: result.get(q) for q in _row_keys(stage, rows)},
                **extra,
                "method": METHOD_TEXT[stage] + "; tools/calibrate.py",
                "date": date.today().isoformat(),
            }
            if note:
                e["calibrated"]["note"] = note

    for name, value in values.items():
        stage = stage_of[name]
        record(name, stage, value, {"checks": checks[stage]} if checks and stage in checks else {})
    for stage, d in (declined or {}).items():
        found_rows = {r["quantity"]: r["value"] for r in d["rows"]}
        for name, found in d["found"].items():
            record(name, stage, None, {
                "found": float(found),
                "result_found": {q: found_rows.get(q) for q in _row_keys(stage, d["rows"])},
                "reason": d["reason"],
                "checks": d["checks"],
            })  # fmt: skip
    return _save(files)


def filling_decision(values: dict[str, float]) -> tuple[dict, dict | None, dict | None]:
    """The filling stage and its rule: ``(found, checks, None)`` when the value is taken,
    ``(found, None, declined)`` when it is not (``write``'s ``declined`` entry).

    Like the tissue stage's rule, the value is taken only when it brings the block's row into
    its band; a value that leaves it out moves the reviewed filling (one material with the
    thorax's) for nothing.
    """
    found, filling_checks = calibrate_filling(values)
    log("filling", found)
    if filling_checks["in_band"]:
        return found, filling_checks, None
    best = filling_checks["best_untangled"]
    lo_b, hi_b = filling_checks["band_mm"]
    stored = filling_reading(values, values["filling_g_pa"])
    reason = (
        f"the best untangled filling, G {best['g_pa'] / 1e6:.3g} MPa, reads "
        f"{best['indentation_mm']:.1f} mm, outside the band {lo_b:.1f}-{hi_b:.1f} mm: "
        "it brings no row into band, so the stored value stays (the softer "
        "fillings that reach the band tangle the block's mesh; docs/SOLVER.md)"
        f"; the stored G {stored['g_pa'] / 1e6:.3g} MPa reads {stored['indentation_mm']:.1f} mm"
        + ("" if stored["valid"] else " from a tangled mesh, which does not count")
    )
    return (
        found,
        None,
        {
            "found": found,
            "rows": [{"quantity": "filling_indentation_mm", "value": best["indentation_mm"]}],
            "reason": reason,
            "checks": {**filling_checks, "stored_reading": stored},
        },
    )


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
    declined: dict[str, dict] = {}  # stages that ran and whose best value was not taken
    if "filling" in stages:
        found, taken_checks, declined_filling = filling_decision(values)
        if taken_checks is not None:
            values.update(found)
            stage_of.update(dict.fromkeys(found, "filling"))
            checks["filling"] = taken_checks
        if declined_filling is not None:
            declined["filling"] = declined_filling
            print(f"filling value not taken: {declined_filling['reason']}", file=sys.stderr)
    if "tissue" in stages:
        # the paper's trends are constraints: the best candidate that keeps all of them and the
        # thorax's mesh convergence (BFD peak and compression, as for the armour), and it must
        # bring more of the thorax's rows into their bands than the stored tissues do
        stored_in_band = thorax_rows_in_band(values)
        tissue_why = "no tissue candidate keeps the paper's trends and the thorax's convergence"
        candidates = calibrate_tissue(values, args.tissue_maxiter)
        compared: dict[str, Any] = {"found": candidates[0][0], "checks": {
            "candidate_rank": 0, "misfit": candidates[0][1]}}  # fmt: skip
        for k, (found, misfit) in enumerate(candidates[:TRIES]):
            trends = trend_checks({**values, **found})
            conv = thorax_converges({**values, **found}) if trends["ok"] else {"ok": False}
            log(f"tissue candidate {k}", {**found, "misfit": misfit, "trends": trends,
                                          "thorax": conv})  # fmt: skip
            if not (trends["ok"] and conv["ok"]):
                continue
            in_band = thorax_rows_in_band({**values, **found})
            compared = {"found": found, "checks": {
                "candidate_rank": k, "misfit": misfit, "thorax_rows_in_band": in_band,
                "stored_thorax_rows_in_band": stored_in_band, "trends": trends,
                "thorax_mesh_1_vs_0.5": conv}}  # fmt: skip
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
            declined["tissue"] = {
                **compared,
                "rows": compare_with_paper(
                    thorax=run("thorax", {**values, **compared["found"]}).summary,
                    free_standing=None, filling_block=None),
                "reason": tissue_why,
            }  # fmt: skip
    rows = table(values)
    print(json.dumps({"values": values, "trends": trend_checks(values)}, indent=2, default=float))
    print(format_paper_table(rows), file=sys.stderr)
    print("membrane modulus E_m =", f"{membrane_modulus(values) / 1e9:.3g} GPa", file=sys.stderr)
    if args.write and blocked:
        print(f"not written: {blocked}", file=sys.stderr)
    elif args.write and stage_of and not fine_mesh_ok(values):
        # a joint set whose impulse inverts the axis muscle element at mesh_scale 0.5
        # (tests/verification/test_convergence.py) is reported, not written
        print("not written: the paper's thorax fails at mesh_scale 0.5 with these values",
              file=sys.stderr)  # fmt: skip
    elif args.write and (stage_of or declined):
        for f in write({n: values[n] for n in stage_of}, stage_of, rows, checks, declined):
            print(f"wrote {f.relative_to(ROOT)}", file=sys.stderr)


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
