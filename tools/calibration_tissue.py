"""Stages 2 and 3 of the calibration (``tools/calibrate.py``).

2. ``filling``: the filling's shear modulus (one material: the block's filling and the thorax's
   cavity filling) against the filling-block indentation, 59.3 mm (midway between FE 58.52 and
   test 60.08), by bounded Brent search over log G on 10-178 kPa, where the indentation falls
   smoothly with G (above it the block's axis response is erratic: see the report).
3. ``tissue``: muscle G, lung K0, mu_max and tensor viscosity, heart curve scale, sternum ring
   offsets against the thorax bands (VClocal, compression, its peak rate and time, the three
   attenuations, the stage III order), a least-squares misfit in band half-widths (log for the
   kinematic quantities, which are off by orders of magnitude).
"""

from __future__ import annotations

import copy
import math

import numpy as np
from calibration_common import SEED, TARGETS, TISSUE, from_unit, paper_spec, run
from scipy.optimize import differential_evolution, minimize_scalar

from solver import presets
from solver.outputs.paper_compare import compare_with_paper

INDENT_TARGET_MM = 0.5 * (
    float(TARGETS["filling_indentation"]["fe_mm"])
    + float(TARGETS["filling_indentation"]["test_mean_mm"])
)
FILLING_G_SEARCH = (1.0e4, 1.78e5)  # the smooth branch of indentation(G), inside 10 kPa-10 MPa
THICK_BACKING_MM = 16.0
TRIES = 4  # tissue candidates tried against the trends, best misfit first


def calibrate_filling(base: dict[str, float]) -> dict[str, float]:
    lo, hi = FILLING_G_SEARCH

    def indentation(log_g: float) -> float:
        return run("filling_block", {**base, "filling_g_pa": 10.0**log_g}).summary["bfd"][
            "indentation_mm"
        ]

    res = minimize_scalar(
        lambda x: (indentation(x) - INDENT_TARGET_MM) ** 2,
        bounds=(math.log10(lo), math.log10(hi)),
        method="bounded",
        options={"xatol": 1e-3},
    )
    return {"filling_g_pa": float(10.0**res.x)}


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


def calibrate_tissue(base: dict[str, float], maxiter: int) -> list[dict[str, float]]:
    """Candidates of the final population, best misfit first."""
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
    return [from_unit(names, res.population[i]) for i in order]


def trend_checks(values: dict[str, float]) -> dict[str, bool]:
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
