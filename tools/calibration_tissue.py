"""Stages 2 and 3 of the calibration (``tools/calibrate.py``).

2. ``filling``: the filling's shear modulus (one material: the block's filling and the thorax's
   cavity filling) against the filling-block indentation, 59.3 mm (midway between FE 58.52 and
   test 60.08). Only runs whose body mesh stays untangled count (``/mesh_quality``): below about
   1.5 MPa the block's surface leaves the plate from about 60 us and runs on into the block by
   its own inertia (a temporary cavity), and the one-point Lagrangian mesh on the axis folds
   into bow-ties, so those readings (37-57 mm) are the tangled nodes', not results. A log grid
   over the whole range reads indentation and validity; on the untangled branch indentation
   falls as G rises, so the best untangled fit is the smallest G that stays untangled, found by
   bisection on validity between the grid's lowest untangled point and its tangled neighbour.
3. ``tissue``: muscle G, lung K0, mu_max and tensor viscosity, heart curve scale, sternum ring
   offsets against the thorax bands (VClocal, compression, its peak rate and time, the three
   attenuations, the stage III order), a least-squares misfit in band half-widths (log for the
   kinematic quantities, which are off by orders of magnitude). A candidate is taken only when
   it keeps the paper's trends and the thorax's convergence and brings more thorax rows into
   their bands than the stored tissues: a lower misfit with no row in band is not worth moving
   the stored values (such a candidate can leave compaction's permanent set unobservable on the
   hidden-effect sequence).
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
from calibration_common import SEED, TARGETS, TISSUE, bounds_of, from_unit, paper_spec, run
from scipy.optimize import differential_evolution

from solver import presets
from solver.outputs.paper_compare import compare_with_paper, indentation_band_mm

INDENT_TARGET_MM = 0.5 * (
    float(TARGETS["filling_indentation"]["fe_mm"])
    + float(TARGETS["filling_indentation"]["test_mean_mm"])
)
INDENT_BAND_MM = tuple(indentation_band_mm(TARGETS["filling_indentation"]))
THICK_BACKING_MM = 16.0
TRIES = 4  # tissue candidates tried against the trends, best misfit first
FILLING_GRID = 13  # log grid points over the preset range (quarter decades over 10 kPa-10 MPa)
FILLING_BISECTIONS = 6  # halvings of the log interval at the tangling threshold (0.9 % in G)


def filling_reading(base: dict[str, float], g_pa: float) -> dict[str, Any]:
    """The filling block at filling G ``g_pa``: indentation, the plate's BFD there and the mesh."""
    s = run("filling_block", {**base, "filling_g_pa": g_pa}).summary
    q = s["mesh_quality"]
    return {
        "g_pa": g_pa,
        "indentation_mm": s["bfd"]["indentation_mm"],
        "indentation_time_us": s["bfd"]["indentation_time_us"],
        "bfd_peak_mm": s["bfd"]["peak_mm"],
        "tangled_elements_max": q["tangled_elements_max"],
        "tangled_first_seen_us": q["tangled_first_seen_us"],
        "valid": bool(q["valid"]),
    }


def calibrate_filling(base: dict[str, float]) -> tuple[dict[str, float], dict[str, Any]]:
    """The filling's G and the readings it was chosen from (``checks`` of the record)."""
    lo, hi = bounds_of("filling_g_pa")
    grid = [filling_reading(base, g) for g in np.geomspace(lo, hi, FILLING_GRID)]
    valid = [r for r in grid if r["valid"]]
    if not valid:
        raise RuntimeError("the filling block's mesh tangles at every G of the range")
    best = min(valid, key=lambda r: abs(r["indentation_mm"] - INDENT_TARGET_MM))
    k = grid.index(best)
    probes = []
    if k > 0 and not grid[k - 1]["valid"] and best is valid[0]:
        # the threshold lies between the tangled neighbour and the lowest untangled point
        bad, good = grid[k - 1]["g_pa"], best["g_pa"]
        for _ in range(FILLING_BISECTIONS):
            mid = math.sqrt(bad * good)
            r = filling_reading(base, mid)
            probes.append(r)
            if r["valid"]:
                good = mid
                if abs(r["indentation_mm"] - INDENT_TARGET_MM) < abs(
                    best["indentation_mm"] - INDENT_TARGET_MM
                ):
                    best = r
            else:
                bad = mid
    lo_band, hi_band = INDENT_BAND_MM
    checks = {
        "target_mm": INDENT_TARGET_MM,
        "band_mm": [lo_band, hi_band],
        "in_band": bool(lo_band <= best["indentation_mm"] <= hi_band),
        "best_untangled": best,
        "grid": grid,
        "threshold_probes": probes,
        "rule": "only untangled runs count; the untangled run closest to the target is kept",
    }
    return {"filling_g_pa": float(best["g_pa"])}, checks


def thorax_misfit(s: dict) -> float:
    """Sum of squared misfits in band half-widths (log ratio for the kinematic bands)."""
    rows = {r["quantity"]: r for r in compare_with_paper(
        thorax=s, free_standing=None, filling_block=None)}  # fmt: skip
    total = 0.0
    for q, r in rows.items():
        if r["setup"] != "thorax":
            continue
        if q == "stage_III_order":
            on = r["value"]
            if None in on:
                total += 9.0
                continue
            total += sum(
                max(0.0, (a - b + 5.0) / 10.0) ** 2 for a, b in zip(on[:-1], on[1:], strict=True)
            )
            continue
        v, (lo, hi) = r["value"], r["band"]
        if v is None:
            total += 25.0
        elif q in ("vc_local_max_m_s", "max_compression_mm", "max_compression_velocity_m_s"):
            c = 0.5 * (lo + hi)
            total += (math.log(max(v, 1e-6) / c) / math.log(hi / c)) ** 2
        else:
            total += ((v - 0.5 * (lo + hi)) / (0.5 * (hi - lo))) ** 2
    return total


def calibrate_tissue(base: dict[str, float], maxiter: int) -> list[tuple[dict[str, float], float]]:
    """Candidates of the final population and their misfits, best misfit first."""
    names = list(TISSUE)

    def objective(z) -> float:
        v = from_unit(names, z)
        if not v["sternum_inner_mm"] + 10.0 <= v["sternum_outer_mm"] <= v["outer_offset_mm"] - 10:
            return 1e3  # rings must nest with at least 10 mm between their edges
        try:
            return thorax_misfit(run("thorax", {**base, **v}).summary)
        except Exception:
            return 1e3

    res = differential_evolution(
        objective, [(0.0, 1.0)] * len(names), seed=SEED, maxiter=maxiter, popsize=3,
        tol=1e-6, polish=False, init="sobol",
    )  # fmt: skip
    order = np.argsort(res.population_energies)
    return [(from_unit(names, res.population[i]), float(res.population_energies[i])) for i in order]


def thorax_rows_in_band(values: dict[str, float]) -> int:
    """How many of the paper table's thorax rows ``values`` put inside their bands."""
    rows = compare_with_paper(thorax=run("thorax", values).summary, free_standing=None,
                              filling_block=None)  # fmt: skip
    return sum(1 for r in rows if r["setup"] == "thorax" and r["pass"])


def trend_checks(values: dict[str, float]) -> dict[str, Any]:
    """The paper's sensitivity trends (tests/solver/test_trends.py) with ``values``."""
    thick = paper_spec("thorax")["armor"]
    thick = {"layers": copy.deepcopy(presets.load("armors", thick["preset"])["spec"]["layers"])}
    thick["layers"][-1]["thickness_mm"] = THICK_BACKING_MM

    def peaks(**changes):
        c = run("thorax", values, **changes).histories[0].channels
        return c["bfd"].max(), c["vc_local"].max(), c["right_lung.pressure"]

    try:
        b0, vc0, p0 = peaks()
    except Exception as exc:  # a blown-up variant fails the trends, it does not crash the run
        return {"ok": False, "error": str(exc)}
    try:
        bf, vcf, _ = peaks(projectile={"velocity_m_s": 950.0})
        bt, _, _ = peaks(armor=thick)
        _, _, pq = peaks(solver={"q1": 0.1, "q2": 0.0})
        _, _, pr = peaks(impact_site={"materials": {"rib_cage": "muscle"}})
    except Exception as exc:
        return {"ok": False, "error": str(exc)}
    out = {
        "faster_bullet_larger_bfd_and_vc": bool(bf > b0 and vcf > vc0),
        "thicker_backing_smaller_bfd": bool(bt < b0),
        "low_q_deeper_lung_negative_peak": bool(pq.min() < p0.min()),
        "ribs_as_muscle_lower_lung_positive_peak": bool(pr.max() < p0.max()),
        "ribs_as_muscle_positive_peak_cut_pct": float(100.0 * (1.0 - pr.max() / p0.max())),
        "thorax_bfd_mm": float(1e3 * b0),
    }
    out["ok"] = all(v for k, v in out.items() if isinstance(v, bool))
    return out


def fine_mesh_ok(values: dict[str, float]) -> bool:
    """The paper's case still runs at mesh_scale 0.5 (tests/verification/test_convergence.py)."""
    try:
        run("thorax", values, solver={"mesh_scale": 0.5})
    except Exception:
        return False
    return True
