"""Stage ``reach`` of the calibration (``tools/calibrate.py reach``): how far each row of the
paper's table can move inside the preset ranges, measured by solves: where a band cannot be met
inside the ranges, the best fit and the bound or mechanism that stops it.

Two measurements, both from the stored values:

1. One at a time: every parameter of ``calibration_common.ALL`` set to its range's ``min`` and
   ``max`` in turn, the others stored, solving only the set-ups it enters (``SETUPS_OF``). For
   each row this gives the lowest and highest values reached and the parameter end that gave
   each.
2. Directed: for each row still out of its band, a search for its band alone over the
   ``SEARCH_DIMS`` parameters that moved it most towards the band in (1): scipy's differential
   evolution on the unit cube of their ranges (seed ``SEED``), the other parameters at the
   better end of (1) where that end helped, else stored. Its objective is the row's distance
   from its band (``band_distance``). A row this search cannot bring into its band alone, with
   every other row ignored, is out of reach of the joint calibration too, as far as these
   solves show; the record names the parameters it pushed to a range end.

The free-standing rows are read as stage 1 of the calibration reads them
(``calibration_armour.free_standing_peak``): the run goes on to ``FREE_T_END_US`` and the peak
is a real one only if the BFD falls by ``PEAK_DROP`` within ``PEAK_DROP_US`` after it; a BFD
still rising (or on a plateau) there has its time to peak read as ``FREE_T_END_US``, so a
wiggle on the plateau inside the spec's 1600 us window is not taken for the paper's peak.

A row in band in its own search is a necessary condition for the joint calibration, not a
sufficient one: the rows pull on the same parameters (the bending factor that brings the
sternum's pressure ratio in also cuts the free-standing BFD, for one).

Neither search is exhaustive (20 parameters, a rough response: docs/SOLVER.md "Known limits"),
so the record says what the solves reached, not a proof. The stage-III order row enters as the
smaller of its two onset margins (right lung after costal cartilage, heart after right lung),
band (0, inf) us.

The record goes to ``docs/calibration_reach.json``; ``tools/paper_page.py`` prints it as a
table in docs/PAPER.md.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from datetime import date
from typing import Any

import numpy as np
from calibration_armour import FREE_T_END_US, PEAK_DROP, PEAK_DROP_US
from calibration_common import ALL, ARMOUR, FILLING, ROOT, SEED, TISSUE, bounds_of, run
from scipy.optimize import differential_evolution

from solver.outputs.json_safe import json_clean
from solver.outputs.paper_compare import compare_with_paper

RECORD = ROOT / "docs" / "calibration_reach.json"
SEARCH_DIMS = 4
SEARCH_POP = 4  # differential evolution's popsize (members = SEARCH_POP x dims)
SEARCH_ITER = 3
# rows off by orders of magnitude: their distance is a log ratio (as calibration_tissue's misfit)
LOG_ROWS = ("vc_local_max_m_s", "max_compression_mm", "max_compression_velocity_m_s")
ORDER_ROW = "stage_III_order"

SETUPS_OF: dict[str, tuple[str, ...]] = {
    **dict.fromkeys(ARMOUR, ("thorax", "free_standing", "filling_block")),
    **dict.fromkeys(FILLING, ("thorax", "filling_block")),
    **dict.fromkeys(TISSUE, ("thorax",)),
}

Rows = dict[str, dict[str, Any]]


def scalar_rows(rows: list[dict[str, Any]]) -> Rows:
    """Each row as ``{value, band, setup, valid}`` with a scalar value and a numeric band.

    The stage-III order row becomes its smaller onset margin in us (band 0 to inf); a row whose
    value is missing has value None; ``valid`` is False for a row read from a tangled mesh.
    """
    out: Rows = {}
    for r in rows:
        valid = "tangled" not in str(r.get("note") or "")
        if r["quantity"] == ORDER_ROW:
            on = r["value"]
            ok = isinstance(on, list | tuple) and all(isinstance(t, int | float) for t in on)
            margin = min(on[1] - on[0], on[2] - on[1]) if ok else None
            out[ORDER_ROW] = {
                "value": margin, "band": [0.0, math.inf], "setup": r["setup"], "valid": valid,
            }  # fmt: skip
            continue
        out[r["quantity"]] = {
            "value": r["value"], "band": [float(b) for b in r["band"]], "setup": r["setup"],
            "valid": valid,
        }  # fmt: skip
    return out


def band_distance(quantity: str, value: float | None, band: list[float]) -> float:
    """How far ``value`` lies outside ``band``: 0 inside; in band half-widths outside (a log
    ratio to the band's edge for the rows in ``LOG_ROWS``); inf when there is no value."""
    if value is None or not math.isfinite(value):
        return math.inf
    lo, hi = band
    if lo <= value <= hi:
        return 0.0
    if quantity in LOG_ROWS:
        edge = lo if value < lo else hi
        return abs(math.log(max(value, 1e-9) / edge)) / math.log(hi / lo)
    if not math.isfinite(hi):
        return (lo - value) / 10.0  # the order margin: in units of 10 us
    return (lo - value if value < lo else value - hi) / (0.5 * (hi - lo))


def one_at_a_time(
    stored: dict[str, float],
    solve: Callable[[dict[str, float], tuple[str, ...]], Rows],
    base: Rows,
    names: list[str] | None = None,
) -> dict[str, dict[str, Rows]]:
    """Rows with each parameter at its range's min and max (others stored).

    ``solve(values, setups)`` returns the scalar rows of those set-ups; rows of set-ups a
    parameter does not enter are taken from ``base``. Returns ``{name: {"min": rows,
    "max": rows}}``; a set-up that fails its solve leaves its rows with value None.
    """
    out: dict[str, dict[str, Rows]] = {}
    for name in names or list(ALL):
        lo, hi = bounds_of(name)
        out[name] = {}
        for end, v in (("min", lo), ("max", hi)):
            rows = {q: dict(r) for q, r in base.items()}
            rows.update(solve({**stored, name: v}, SETUPS_OF[name]))
            out[name][end] = rows
    return out


def reach_of(quantity: str, base: Rows, sweeps: dict[str, dict[str, Rows]]) -> dict[str, Any]:
    """One row's reach over the one-at-a-time sweeps: lowest and highest value and where."""
    found = [
        (rows[quantity]["value"], name, end)
        for name, ends in sweeps.items()
        for end, rows in ends.items()
        if rows[quantity]["value"] is not None and rows[quantity]["valid"]
    ]
    row = base[quantity]
    out: dict[str, Any] = {"stored": row["value"], "band": row["band"], "setup": row["setup"]}
    if found:
        lo = min(found, key=lambda f: f[0])
        hi = max(found, key=lambda f: f[0])
        out["lowest"] = {"value": lo[0], "parameter": lo[1], "end": lo[2]}
        out["highest"] = {"value": hi[0], "parameter": hi[1], "end": hi[2]}
        out["in_band_one_at_a_time"] = sorted(
            f"{n}={e}" for v, n, e in found if band_distance(quantity, v, row["band"]) == 0.0
        )
    return out


def movers(quantity: str, base: Rows, sweeps: dict[str, dict[str, Rows]]) -> list[tuple]:
    """Parameters ordered by how much one end of theirs closes the row's distance to its band:
    ``[(gain, name, end), ...]``, largest gain first (gain = base distance - that distance)."""
    d0 = band_distance(quantity, base[quantity]["value"], base[quantity]["band"])
    gains = []
    for name, ends in sweeps.items():
        best = None
        for end, rows in ends.items():
            r = rows[quantity]
            if r["value"] is None or not r["valid"]:
                continue
            d = band_distance(quantity, r["value"], r["band"])
            gain = (d0 - d) if math.isfinite(d0) else -d
            if best is None or gain > best[0]:
                best = (gain, name, end)
        if best is not None:
            gains.append(best)
    return sorted(gains, key=lambda g: -g[0])


def directed_search(
    quantity: str,
    stored: dict[str, float],
    base: Rows,
    sweeps: dict[str, dict[str, Rows]],
    solve: Callable[[dict[str, float]], Rows],
    dims: int = SEARCH_DIMS,
    popsize: int = SEARCH_POP,
    maxiter: int = SEARCH_ITER,
) -> dict[str, Any]:
    """Search the row's band alone over the ``dims`` parameters that moved it most.

    ``solve(values)`` returns the scalar rows of the row's set-up. The parameters that helped
    but are not searched sit at their helpful end; the rest are stored. Returns the best value,
    its distance, the parameters searched and those at a range end, and the set-up's other
    rows at that point (``others_at_best``: what the row's own best costs them).
    """
    ranked = movers(quantity, base, sweeps)
    names = [n for g, n, e in ranked[:dims] if g > 0] or [n for g, n, e in ranked[:dims]]
    fixed = dict(stored)
    for gain, name, end in ranked[dims:]:
        if gain > 0:
            lo, hi = bounds_of(name)
            fixed[name] = lo if end == "min" else hi
    band = base[quantity]["band"]
    trace: list[tuple[float, dict[str, float], float | None, Rows]] = []

    def values_at(z) -> dict[str, float]:
        v = dict(fixed)
        for name, zi in zip(names, z, strict=True):
            lo, hi = bounds_of(name)
            v[name] = lo * (hi / lo) ** zi if ALL[name][3] else lo + (hi - lo) * zi
        return v

    def objective(z) -> float:
        v = values_at(z)
        rows = solve(v)
        value, valid = rows[quantity]["value"], rows[quantity]["valid"]
        d = band_distance(quantity, value, band) if valid else math.inf
        trace.append((d, v, value, rows))
        return d if math.isfinite(d) else 1e6

    differential_evolution(
        objective, [(0.0, 1.0)] * len(names), seed=SEED, popsize=popsize, maxiter=maxiter,
        tol=0.0, polish=False, init="sobol",
    )  # fmt: skip
    d, v, value, rows = min(trace, key=lambda t: t[0])
    at_end = []
    for name in names:
        lo, hi = bounds_of(name)
        if math.isclose(v[name], lo, rel_tol=0.02):
            at_end.append(f"{name}=min")
        elif math.isclose(v[name], hi, rel_tol=0.02):
            at_end.append(f"{name}=max")
    return {
        "searched": names,
        "fixed_at_end": sorted(n for n in fixed if fixed[n] != stored[n]),
        "solves": len(trace),
        "best_value": value,
        "best_distance": d,
        "in_band": d == 0.0,
        "best_values": {n: v[n] for n in names},
        "at_range_end": at_end,
        "others_at_best": {
            q: {"value": r["value"], "in_band": band_distance(q, r["value"], r["band"]) == 0.0}
            for q, r in rows.items()
            if q != quantity
        },
    }


def solve_rows(values: dict[str, float], setups: tuple[str, ...]) -> Rows:
    """The scalar rows of ``setups`` solved with ``values`` (mesh 1, the specs as shipped)."""
    summaries: dict[str, Any] = {"thorax": None, "free_standing": None, "filling_block": None}
    spring_back = True
    for s in setups:
        try:
            if s == "free_standing":
                summaries[s], spring_back = free_standing_summary(values)
            else:
                summaries[s] = run(s, values).summary
        except Exception:  # a blow-up is a point with no value, not the end of the study
            summaries[s] = None
    rows = scalar_rows(compare_with_paper(**summaries))
    if "free_standing" in setups and summaries["free_standing"] is not None and not spring_back:
        rows["bfd_time_to_peak_us"]["value"] = FREE_T_END_US  # no real peak before then
    return {q: r for q, r in rows.items() if r["setup"] in setups}


def free_standing_summary(values: dict[str, float]) -> tuple[dict[str, Any], bool]:
    """The insert alone run to ``FREE_T_END_US``, and whether its BFD springs back by
    ``PEAK_DROP`` within ``PEAK_DROP_US`` after its peak (a real peak, module docstring)."""
    r = run("free_standing", values, solver={"t_end_us": FREE_T_END_US})
    h = r.histories[0]
    return r.summary, springs_back(np.asarray(h.channels["bfd"], dtype=float), h.t_s * 1e6)


def springs_back(bfd: np.ndarray, t_us: np.ndarray) -> bool:
    """Whether the maximum of ``bfd`` is a real peak: the history goes on for ``PEAK_DROP_US``
    after it and falls by ``PEAK_DROP`` of it in that time."""
    i = int(np.argmax(bfd))
    j = int(np.searchsorted(t_us, t_us[i] + PEAK_DROP_US))
    if j >= len(bfd) or bfd[i] <= 0.0:
        return False
    return bool(1.0 - bfd[i:j].min() / bfd[i] >= PEAK_DROP)


def study(stored: dict[str, float], workers: int = 1) -> dict[str, Any]:
    """The whole record: stored rows, the one-at-a-time reach and the directed searches."""
    base = solve_rows(stored, ("thorax", "free_standing", "filling_block"))
    sweeps = one_at_a_time(stored, solve_rows, base)
    record: dict[str, Any] = {"date": date.today().isoformat(), "rows": {}}
    for q in base:
        entry = reach_of(q, base, sweeps)
        d0 = band_distance(q, base[q]["value"], base[q]["band"]) if base[q]["valid"] else math.inf
        if d0 > 0.0:
            setup = base[q]["setup"]

            def one(values: dict[str, float], setup=setup) -> Rows:
                return solve_rows(values, (setup,))

            entry["directed"] = directed_search(q, stored, base, sweeps, one)
        record["rows"][q] = entry
    return record


def write_record(record: dict[str, Any]) -> None:
    RECORD.write_text(json.dumps(json_clean(record), indent=1) + "\n")
