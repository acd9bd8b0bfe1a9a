"""Stage 1 of the calibration (``tools/calibrate.py``), ``armour``: projectile, strike face and
laminate (Y_p, residual rod fraction, the rod interface's momentum flux factor c_f, conoid
angle, crack speed, draw-in flow stress, bending factor, G12, E1 = E2, G13, failure strain)
against the insert-alone BFD: peak 45 mm, time to peak 1100 us (test). BFD reading: we
calibrate to the mean-normalised one, at its low end (45 of 45-55 mm). The range-normalised
reading (0.427 mm / 1.15 % = 37.1 mm) sits on the band's lower edge, and with draw-in slip
(no ply failure) and the timing the search reaches it only at 37.2 mm or below the band (37.2
mm at 1166 us; 33.6 mm at 1153 us), while 45 mm at 1058 us is reached cleanly; the filling
indentation (about 60 mm) also points to the larger reading. The free-standing case is solved
at mesh_scale 1 and 0.5 and both must meet the targets (``FINE_MESH``): the peak sits on a
plateau, and an optimum found on one mesh only moved its time to peak 1059 -> 665 us on the
finer one. The search starts from the stored values (``x0``). The free-standing runs go to 3
ms and the peak must be the maximum there with the BFD falling by 5 % within 500 us after it
(``free_standing_peak``): with the draw-in flow stress at its 5 MPa bound the BFD still rises
at 3 ms, its hinge crossing the insert at about sqrt(T / m_areal) = 37 m/s, and a wiggle on
that plateau can pass for a peak. The final population's candidates, best first, that meet
both bands on both meshes (``readings_in_bands``) must keep the paper's thorax mesh-converged
(BFD peak and maximum compression within 2 % between mesh 1 and 0.5, ``thorax_converges``)
and keep the shipped five-shot group running (``sequence_runs``); when none of the first
``ARMOUR_TRIES`` does, ``--write`` writes nothing. Constraints (penalties): the effective
membrane modulus stays in its 0.5-5 GPa range (``MEMBRANE_MODULUS_RANGE``), and the draw-in
flow stress stays below the tensile ply-failure stress ``e_f E_m`` so that the BFD comes from
draw-in slip and not from broken plies (a failure-driven optimum of the free-standing case
alone gave a 68 mm thorax BFD and an inverted thickness trend). The thorax BFD and the
thickness and speed trends are checked afterwards (``check``).
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
from calibration_common import (
    ARMOUR,
    FINE_MESH,
    SEED,
    SPECS,
    TARGETS,
    from_unit,
    log,
    overrides,
    run,
    to_unit,
)
from scipy.optimize import differential_evolution

from solver import parse_spec, simulate
from solver.errors import SolverError
from solver.outputs.paper_compare import BFD_TIME_BAND_US
from solver.plate_mesh import effective_membrane_modulus

BFD_RANGE_READING_MM = float(TARGETS["bfd"]["normalising_value_mm_derived"])
BFD_TARGET_MM = 45.0  # the mean-normalised reading, its low end (module docstring)
BFD_TIME_US = float(TARGETS["bfd"]["time_to_peak_us_test"])
MEMBRANE_MODULUS_RANGE = (0.5e9, 5.0e9)  # E_m from E1 and G12 over their preset ranges
ARMOUR_POP = 15
# the free-standing search runs past the spec's 1600 us, so that a plateau still rising at the
# window's end is not taken for a peak: the peak must be the maximum over 3 ms and the BFD
# must fall by PEAK_DROP of it within PEAK_DROP_US after it (the test's insert springs back)
FREE_T_END_US = 3000.0
PEAK_DROP = 0.05
PEAK_DROP_US = 500.0
ARMOUR_TRIES = 24  # armour candidates tried against the thorax's mesh convergence, best first
# a candidate is tried only when both meshes put the peak and its time inside the paper's
# bands (paper_targets.json bfd): the bands are what the table asks for; the
# misfit's 45 mm / 1100 us only orders the candidates
PEAK_BAND_MM = tuple(float(x) for x in TARGETS["bfd"]["peak_band_mm"])
TIME_BAND_US = BFD_TIME_BAND_US  # the paper table's band (solver/outputs/paper_compare.py)
CONVERGENCE_PCT = 2.0  # tests/verification/test_convergence.py: mesh 1 against 0.5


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


def in_bands(s: dict[str, float]) -> bool:
    """A free-standing reading inside both bands, with a real peak (the BFD springs back)."""
    return (
        PEAK_BAND_MM[0] <= s["peak_mm"] <= PEAK_BAND_MM[1]
        and TIME_BAND_US[0] <= s["time_to_peak_us"] <= TIME_BAND_US[1]
        and s["drop"] >= PEAK_DROP
    )


def readings_in_bands(v: dict[str, float]) -> dict[float, dict[str, float]] | None:
    """The free-standing readings at mesh_scale 1 and ``FINE_MESH`` when both are
    ``in_bands``, else None."""
    readings = {m: free_standing_peak(v, m) for m in (1.0, FINE_MESH)}
    return readings if all(in_bands(r) for r in readings.values()) else None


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
    plateau's time to peak moved 1059 -> 665 us between the meshes at an optimum found on one
    mesh, a wiggle on a BFD still rising at 3 ms). Starts from ``start``.
    Returns the final population's candidates, best first, with their misfits."""
    names = list(ARMOUR)
    res = differential_evolution(
        ArmourObjective(names), [(0.0, 1.0)] * len(names), seed=SEED, maxiter=maxiter,
        popsize=ARMOUR_POP, tol=1e-6, polish=False, init="sobol", x0=to_unit(names, start),
        workers=workers, updating="deferred" if workers > 1 else "immediate",
    )  # fmt: skip
    log("armour objective", {"misfit": float(res.fun), "evaluations": int(res.nfev)})
    order = np.argsort(res.population_energies)
    return [(from_unit(names, res.population[i]), float(res.population_energies[i])) for i in order]


SEQUENCE_SPEC = "paper_b1_five_shots.json"  # solver/data/paper_specs: the shipped group
SEQUENCE_T_END_US = 600.0  # tests/solver/test_sequence_compaction.py reads the group to 600 us
# (effects, mesh_scale, shots) the shipped group must run with: alone and with compaction's
# defaults at mesh 1 (tests/solver/test_sequence_compaction.py), its first three shots with
# compaction at FINE_MESH (the hidden-effect truth of tests/diagnosis/test_diagnosis_sequence.py)
SEQUENCE_RUNS = (
    ((), 1.0, 5),
    (({"name": "compaction"},), 1.0, 5),
    (({"name": "compaction"},), FINE_MESH, 3),
)


def sequence_runs(values: dict[str, float]) -> dict[str, Any]:
    """The shipped five-shot group must run with the armour (``SEQUENCE_RUNS``): every shot's
    BFD peak, or the first failure. A calibration that makes a shipped example fail is a
    regression, not a calibration (in-band armours with a converged thorax have crushed the
    muscle under the group's second shot, 30 mm off the first on the next tile)."""
    out: dict[str, Any] = {"ok": True}
    for effects, mesh_scale, n_shots in SEQUENCE_RUNS:
        spec = json.loads((SPECS / SEQUENCE_SPEC).read_text())
        spec["shots"] = spec["shots"][:n_shots]
        spec["effects"] = list(effects)
        spec["solver"] = {
            **spec.get("solver", {}), "t_end_us": SEQUENCE_T_END_US, "mesh_scale": mesh_scale,
        }  # fmt: skip
        key = f"{n_shots} shots, mesh {mesh_scale:g}" + (", compaction" if effects else "")
        try:
            with overrides(values):
                r = simulate(parse_spec(spec))
        except SolverError as exc:
            return {**out, "ok": False, key: str(exc)}
        out[key] = [s["bfd"]["peak_mm"] for s in r.summary["shots"]]
    return out


def thorax_converges(values: dict[str, float]) -> dict[str, Any]:
    """The paper's thorax at mesh 1 and ``FINE_MESH``: BFD peak and maximum compression must
    agree within ``CONVERGENCE_PCT`` (the verification test's criterion) and both must run.
    VClocal,max's difference (``vc_max_pct``) is measured and reported, not required: no armour
    of the search met it (docs/SOLVER.md, known limits)."""
    try:
        a, b = (run("thorax", values, solver={"mesh_scale": m}).summary for m in (1.0, FINE_MESH))
    except Exception as exc:
        return {"ok": False, "error": str(exc)}
    out: dict[str, Any] = {}
    for key, get in (
        ("bfd_pct", lambda s: s["bfd"]["peak_mm"]),
        ("compression_pct", lambda s: s["vc_local"]["max_compression_mm"]),
        ("vc_max_pct", lambda s: s["vc_local"]["vc_max_m_s"]),
    ):
        out[key] = 100.0 * (get(a) - get(b)) / get(b)
    out["ok"] = all(abs(out[k]) < CONVERGENCE_PCT for k in ("bfd_pct", "compression_pct"))
    return out
