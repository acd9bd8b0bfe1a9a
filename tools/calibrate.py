"""Calibrate the presets' uncertain parameters to the paper's three set-ups (issue 4).

Rerun: ``.venv/bin/python tools/calibrate.py all [--write]`` (or one stage: ``armour``,
``filling``, ``tissue``; ``check`` runs the paper's trends and table with the stored values).
One parameter set serves all three set-ups; every value stays inside the ``min``/``max`` of
its preset entry (the search runs over the unit cube mapped onto those bounds). Targets come
only from ``solver/data/paper_targets.json``. With ``--write`` the values go into the preset
files with a ``calibrated`` record (stage, target, range, value, result, method, date).

Stages (each fixes what the next one sees):

1. ``armour``: projectile, strike face and laminate (Y_p, residual rod fraction, the rod
   interface's momentum flux factor c_f, conoid angle,
   crack speed, draw-in flow stress, bending factor, G12, E1 = E2, G13, failure strain) against
   the insert-alone BFD: peak 45 mm, time to peak 1100 us (test). BFD reading: we calibrate to
   the mean-normalised one, at its low end (45 of 45-55 mm). The range-normalised reading
   (0.427 mm / 1.15 % = 37.1 mm) sits on the band's lower edge, and with draw-in slip (no ply
   failure) and the timing the search reaches it only at 37.2 mm or below the band (runs of
   2026-12-14: 37.2 mm at 1166 us; 33.6 mm at 1153 us), while 45 mm at 1058 us is reached
   cleanly; PHYSICS.md 2.2 also notes that the filling indentation (about 60 mm) points to the
   larger reading. The free-standing case is solved at mesh_scale 1 and 0.5 and both must
   meet the targets (``FINE_MESH``): the peak sits on a plateau, and an optimum found on one
   mesh only moved its time to peak 1059 -> 665 us on the finer one. The search starts from
   the stored values (``x0``). The free-standing runs go to 3 ms and the peak must be the
   maximum there with the BFD falling by 5 % within 500 us after it (``free_standing_peak``):
   with the draw-in flow stress at its 5 MPa bound the BFD still rises at 3 ms, its hinge
   crossing the insert at about sqrt(T / m_areal) = 37 m/s, and a wiggle on that plateau was
   the 2026-12-13 "peak". The final population's candidates, best first, must keep the
   paper's thorax mesh-converged (BFD peak and maximum compression within 2 % between mesh 1
   and 0.5, ``thorax_converges``); when none of the first ``ARMOUR_TRIES`` does, ``--write``
   writes nothing. Constraints (penalties): the effective membrane
   modulus stays in its 0.5-5 GPa range (PHYSICS.md 6), and the draw-in flow stress stays below
   the tensile ply-failure stress ``e_f E_m`` so that the BFD comes from draw-in slip and not from
   broken plies (the free-standing-only finding of 2026-12-13: a failure-driven optimum gave a
   68 mm thorax BFD and an inverted thickness trend). The thorax BFD and the thickness and speed
   trends are checked afterwards (``check``).
2. ``filling``: the filling's shear modulus (one material: the block's filling and the thorax's
   cavity filling) against the filling-block indentation, 59.3 mm (midway between FE 58.52 and
   test 60.08), by bounded Brent search over log G on 10-178 kPa, where the indentation falls
   smoothly with G (above it the block's axis response is erratic: see the report).
3. ``tissue``: muscle G, lung K0, mu_max and tensor viscosity, heart curve scale, sternum ring
   offsets against the thorax bands (VClocal, compression, its peak rate and time, the three
   attenuations, the stage III order), a least-squares misfit in band half-widths (log for the
   kinematic quantities, which are off by orders of magnitude).

The search is scipy's differential evolution (seed ``SEED``) or bounded Brent; evaluations run
the solver's own ``build_shot``/``run_shot`` path through ``solver.simulate`` with the preset
loader patched (``overrides``), never editing files until ``--write``.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import json
import math
import sys
from datetime import date
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
from scipy.optimize import differential_evolution, minimize_scalar  # noqa: E402

from solver import presets, simulate  # noqa: E402
from solver.outputs.paper_compare import compare_with_paper  # noqa: E402
from solver.paper import format_paper_table  # noqa: E402
from solver.plate_mesh import effective_membrane_modulus  # noqa: E402
from solver.spec import parse_spec  # noqa: E402

TARGETS = json.loads((ROOT / "solver" / "data" / "paper_targets.json").read_text())
SPECS = ROOT / "solver" / "data" / "paper_specs"
PRESETS = ROOT / "solver" / "presets"
SPEC_FILES = {
    "thorax": "paper_b1.json",
    "free_standing": "paper_free_standing.json",
    "filling_block": "paper_filling_block.json",
}
SEED = 1
BFD_RANGE_READING_MM = float(TARGETS["bfd"]["normalising_value_mm_derived"])
BFD_TARGET_MM = 45.0  # the mean-normalised reading, its low end (module docstring)
BFD_TIME_US = float(TARGETS["bfd"]["time_to_peak_us_test"])
INDENT_TARGET_MM = 0.5 * (
    float(TARGETS["filling_indentation"]["fe_mm"])
    + float(TARGETS["filling_indentation"]["test_mean_mm"])
)
MEMBRANE_MODULUS_RANGE = (0.5e9, 5.0e9)  # PHYSICS.md 6, derived from E1 and G12
FILLING_G_SEARCH = (1.0e4, 1.78e5)  # the smooth branch of indentation(G), inside 10 kPa-10 MPa
THICK_BACKING_MM = 16.0
FINE_MESH = 0.5  # the validation tests' "truth" mesh
ARMOUR_POP = 15
# the free-standing search runs past the spec's 1600 us, so that a plateau still rising at the
# window's end is not taken for a peak: the peak must be the maximum over 3 ms and the BFD
# must fall by PEAK_DROP of it within PEAK_DROP_US after it (the test's insert springs back)
FREE_T_END_US = 3000.0
PEAK_DROP = 0.05
PEAK_DROP_US = 500.0
ARMOUR_TRIES = 24  # armour candidates tried against the thorax's mesh convergence, best first
CONVERGENCE_PCT = 2.0  # tests/verification/test_convergence.py: mesh 1 against 0.5
TRIES = 4  # tissue candidates tried against the trends, best misfit first

# (preset kind, preset name, path to the entry, log-scale search); ties copy the value
ARMOUR = {
    "flow_stress_pa": ("projectiles", "type53_api", "parameters.flow_stress_pa", True),
    "momentum_flux_factor": (
        "projectiles", "type53_api", "parameters.momentum_flux_factor", False),
    "residual_length_fraction": (
        "projectiles", "type53_api", "parameters.residual_length_fraction", True),
    "conoid_half_angle_deg": ("materials", "sic", "parameters.conoid_half_angle_deg", False),
    "crack_speed_m_s": ("materials", "sic", "parameters.crack_speed_m_s", True),
    "drawin_flow_stress_pa": ("materials", "uhmwpe", "parameters.drawin_flow_stress_pa", True),
    "drawin_hardening_pa": ("materials", "uhmwpe", "parameters.drawin_hardening_pa", False),
    "bending_factor": ("materials", "uhmwpe", "parameters.bending_factor", True),
    "g12_pa": ("materials", "uhmwpe", "parameters.g12_pa", True),
    "e1_pa": ("materials", "uhmwpe", "parameters.e1_pa", True),
    "g13_pa": ("materials", "uhmwpe", "parameters.g13_pa", True),
    "failure_strain": ("materials", "uhmwpe", "parameters.failure_strain", False),
}  # fmt: skip
FILLING = {
    "filling_g_pa": ("impact_sites", "filling_block", "tissues.filling.params.G", True),
}
SITE = ("impact_sites", "am50_right_anterior")
TISSUE = {
    "muscle_g_pa": (*SITE, "tissues.muscle.params.G", True),
    "lung_k0_pa": (*SITE, "tissues.lung.params.K0", True),
    "lung_mu_max": (*SITE, "tissues.lung.params.mu_max", False),
    "lung_eta_pa_s": (*SITE, "tissues.lung.params.eta", True),
    "heart_curve_scale": (*SITE, "tissues.heart.params.curve_scale", True),
    "sternum_inner_mm": (*SITE, "parameters.sternum_inner_mm", False),
    "sternum_outer_mm": (*SITE, "parameters.sternum_outer_mm", False),
    "outer_offset_mm": (*SITE, "parameters.outer_offset_mm", False),
}
TIES = {
    "e1_pa": [("materials", "uhmwpe", "parameters.e2_pa")],  # cross-ply: both directions alike
    "filling_g_pa": [(*SITE, "tissues.filling.params.G")],  # one filling material
}
ALL = {**ARMOUR, **FILLING, **TISSUE}


def _entry(data: dict, path: str) -> dict:
    node = data
    for key in path.split("."):
        node = node[key]
    return node


def bounds_of(name: str) -> tuple[float, float]:
    kind, preset, path, _ = ALL[name]
    e = _entry(presets.load(kind, preset), path)
    return float(e["min"]), float(e["max"])


def stored_value(name: str) -> float:
    kind, preset, path, _ = ALL[name]
    return float(_entry(presets.load(kind, preset), path)["value"])


def from_unit(names: list[str], z) -> dict[str, float]:
    """Map the unit cube onto each parameter's preset range (log or linear)."""
    out = {}
    for name, zi in zip(names, z, strict=True):
        lo, hi = bounds_of(name)
        out[name] = lo * (hi / lo) ** zi if ALL[name][3] else lo + (hi - lo) * zi
    return out


@contextlib.contextmanager
def overrides(values: dict[str, float]):
    """Patch ``solver.presets.load`` so presets return ``values`` (and their ties)."""
    original = presets.load
    edits: dict[tuple[str, str], list[tuple[str, float]]] = {}
    for name, v in values.items():
        kind, preset, path, _ = ALL[name]
        for k, p, pa in [(kind, preset, path), *TIES.get(name, [])]:
            edits.setdefault((k, p), []).append((pa, float(v)))

    def patched(kind: str, name: str) -> dict:
        data = original(kind, name)
        for path, v in edits.get((kind, name), []):
            _entry(data, path)["value"] = v
        return data

    presets.load = patched  # type: ignore[assignment]
    try:
        yield
    finally:
        presets.load = original  # type: ignore[assignment]


def paper_spec(setup: str, **changes) -> dict:
    spec = json.loads((SPECS / SPEC_FILES[setup]).read_text())
    for section, vals in changes.items():
        spec[section] = {**spec.get(section, {}), **copy.deepcopy(vals)}
    return spec


def run(setup: str, values: dict[str, float], **changes):
    with overrides(values):
        return simulate(parse_spec(paper_spec(setup, **changes)))


def membrane_modulus(v: dict[str, float]) -> float:
    return effective_membrane_modulus(v["e1_pa"], v["e1_pa"], v["g12_pa"], 0.0)


def armour_penalty(v: dict[str, float]) -> float:
    """Constraint penalties of stage 1: E_m inside its range; no tensile ply failure."""
    lo, hi = MEMBRANE_MODULUS_RANGE
    e_m = membrane_modulus(v)
    pen = (math.log(e_m / hi) / 0.1) ** 2 if e_m > hi else 0.0
    pen += (math.log(lo / e_m) / 0.1) ** 2 if e_m < lo else 0.0
    cap = 0.95 * v["failure_strain"] * e_m
    if v["drawin_flow_stress_pa"] > cap:
        pen += 10.0 + (math.log(v["drawin_flow_stress_pa"] / cap) / 0.05) ** 2
    return pen


def to_unit(names: list[str], values: dict[str, float]) -> np.ndarray:
    """Inverse of ``from_unit`` (clipped to the cube)."""
    z = []
    for name in names:
        lo, hi = bounds_of(name)
        v = values[name]
        zi = math.log(v / lo) / math.log(hi / lo) if ALL[name][3] else (v - lo) / (hi - lo)
        z.append(min(1.0, max(0.0, zi)))
    return np.array(z)


def free_standing_peak(v: dict[str, float], mesh_scale: float = 1.0) -> dict[str, float]:
    """Free-standing BFD over ``FREE_T_END_US``: peak (mm), its time (us) and the fraction by
    which the BFD falls within ``PEAK_DROP_US`` after it (0 for a peak at the window's end)."""
    r = run("free_standing", v, solver={"mesh_scale": mesh_scale, "t_end_us": FREE_T_END_US})
    h = r.histories[0]
    b = h.channels["bfd"] * 1e3
    t = h.t_s * 1e6
    i = int(np.argmax(b))
    j = int(np.searchsorted(t, t[i] + PEAK_DROP_US))
    drop = float(1.0 - b[i:j].min() / b[i]) if j < len(b) and b[i] > 0 else 0.0
    return {"peak_mm": float(b[i]), "time_to_peak_us": float(t[i]), "drop": drop}


def armour_misfit(s: dict[str, float]) -> float:
    """Peak and time against the targets (3 mm, 100 us scales) and the spring-back."""
    return (
        ((s["peak_mm"] - BFD_TARGET_MM) / 3.0) ** 2
        + ((s["time_to_peak_us"] - BFD_TIME_US) / 100.0) ** 2
        + (max(0.0, PEAK_DROP - s["drop"]) / 0.01) ** 2
    )


class ArmourObjective:
    """Stage 1's objective on the unit cube (a class, so that DE's worker processes can take
    it): penalties plus the misfit on mesh 1, and on ``FINE_MESH`` when mesh 1 is near."""

    def __init__(self, names: list[str]) -> None:
        self.names = names

    def __call__(self, z) -> float:
        v = from_unit(self.names, z)
        try:
            total = armour_penalty(v) + armour_misfit(free_standing_peak(v))
            if total > 25.0:  # far off already: skip the finer mesh
                return total + 25.0
            return total + armour_misfit(free_standing_peak(v, FINE_MESH))
        except Exception:  # a blown-up trial is a bad trial, not a crash
            return 1e3


def calibrate_armour(maxiter: int, start: dict[str, float], workers: int = 1):
    """Free-standing BFD at both meshes (1.0 and ``FINE_MESH``), over 3 ms with spring-back
    (``free_standing_peak``): the peak and its time must hold on the finer mesh too (a
    plateau's time to peak moved 1059 -> 665 us between the meshes at the 2026-12-13
    optimum, which was a wiggle on a BFD still rising at 3 ms). Starts from ``start``.
    Returns the final population's candidates, best first, with their misfits."""
    names = list(ARMOUR)
    res = differential_evolution(
        ArmourObjective(names), [(0.0, 1.0)] * len(names), seed=SEED, maxiter=maxiter,
        popsize=ARMOUR_POP, tol=1e-6, polish=False, init="sobol", x0=to_unit(names, start),
        workers=workers, updating="deferred" if workers > 1 else "immediate",
    )  # fmt: skip
    _log("armour objective", {"misfit": float(res.fun), "evaluations": int(res.nfev)})
    order = np.argsort(res.population_energies)
    return [(from_unit(names, res.population[i]), float(res.population_energies[i])) for i in order]


def thorax_converges(values: dict[str, float]) -> dict[str, Any]:
    """The paper's thorax at mesh 1 and ``FINE_MESH``: BFD peak and maximum compression must
    agree within ``CONVERGENCE_PCT`` (the verification test's criterion) and both must run."""
    try:
        a, b = (run("thorax", values, solver={"mesh_scale": m}).summary for m in (1.0, FINE_MESH))
    except Exception as exc:
        return {"ok": False, "error": str(exc)}
    out: dict[str, Any] = {}
    for key, get in (
        ("bfd_pct", lambda s: s["bfd"]["peak_mm"]),
        ("compression_pct", lambda s: s["vc_local"]["max_compression_mm"]),
    ):
        out[key] = 100.0 * (get(a) - get(b)) / get(b)
    out["ok"] = all(abs(out[k]) < CONVERGENCE_PCT for k in ("bfd_pct", "compression_pct"))
    return out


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


def table(values: dict[str, float]) -> list[dict]:
    return compare_with_paper(**{s: run(s, values).summary for s in SPEC_FILES})


def write(values: dict[str, float], stage_of: dict[str, str], rows: list[dict]) -> list[Path]:
    """Write values and ``calibrated`` records into the preset files."""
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
        "filling": "scipy.optimize.minimize_scalar (bounded Brent) over log10 G",
        "tissue": f"scipy.optimize.differential_evolution, seed {SEED}, sobol init",
    }
    files: dict[tuple[str, str], dict] = {}
    for name, value in values.items():
        stage = stage_of[name]
        kind, preset, path, _ = ALL[name]
        for k, p, pa in [(kind, preset, path), *TIES.get(name, [])]:
            data = files.setdefault((k, p), presets.load(k, p))
            e = _entry(data, pa)
            e["value"] = float(f"{value:.6g}")
            e["calibrated"] = {
                "stage": stage,
                "target": targets[stage],
                "range": [e["min"], e["max"]],
                "value": e["value"],
                "result": {q: result.get(q) for q in keys[stage]},
                "method": method[stage] + "; tools/calibrate.py",
                "date": date.today().isoformat(),
            }
            if (k, p, pa) != (kind, preset, path):
                e["calibrated"]["note"] = f"tied to {preset}:{path}"
    out = []
    for (k, p), data in files.items():
        f = PRESETS / k / f"{p}.json"
        f.write_text(json.dumps(data, indent=2) + "\n")
        out.append(f)
    return out


def _log(stage: str, found: dict) -> None:
    print(f"{stage}: {json.dumps(found, default=float)}", file=sys.stderr, flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("stage", choices=["all", "armour", "filling", "tissue", "check"])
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
    if args.resume:
        for stage, found in json.loads(Path(args.resume).read_text()).items():
            values.update(found)
            stage_of.update(dict.fromkeys(found, stage))
    blocked = ""
    if args.stage in ("all", "armour"):
        candidates = calibrate_armour(args.maxiter, {n: values[n] for n in ARMOUR}, args.workers)
        # the thorax's mesh convergence is a constraint: the best candidate that keeps it
        found = candidates[0][0]
        blocked = "no armour candidate keeps the thorax's mesh convergence"
        for k, (cand, misfit) in enumerate(candidates[:ARMOUR_TRIES]):
            if misfit > 1.0:
                break
            conv = thorax_converges({**values, **cand})
            _log(f"armour candidate {k}", {**cand, "misfit": misfit, "thorax": conv})
            if conv["ok"]:
                found, blocked = cand, ""
                break
        values.update(found)
        stage_of.update(dict.fromkeys(found, "armour"))
        _log("armour", found)
    if args.stage in ("all", "filling"):
        found = calibrate_filling(values)
        values.update(found)
        stage_of.update(dict.fromkeys(found, "filling"))
        _log("filling", found)
    if args.stage in ("all", "tissue"):
        # the paper's trends are constraints: the best candidate that keeps all of them
        for k, found in enumerate(calibrate_tissue(values, args.tissue_maxiter)[:TRIES]):
            trends = trend_checks({**values, **found})
            trends["fine_mesh_ok"] = fine_mesh_ok({**values, **found})
            trends["ok"] = trends["ok"] and trends["fine_mesh_ok"]
            _log(f"tissue candidate {k}", {**found, "trends": trends})
            if trends["ok"]:
                values.update(found)
                stage_of.update(dict.fromkeys(found, "tissue"))
                break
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
        for f in write({n: values[n] for n in stage_of}, stage_of, rows):
            print(f"wrote {f.relative_to(ROOT)}", file=sys.stderr)


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
