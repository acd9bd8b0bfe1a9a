"""Write docs/PAPER.md and its plots: the model against the paper for its three set-ups.

Rerun from the repository root after a recalibration: ``.venv/bin/python tools/paper_page.py``.
Runs the three shipped specs (``solver/data/paper_specs``), compares them with
``solver/data/paper_targets.json`` (``compare_with_paper``: the table of ``babt paper``) and
draws, with matplotlib, the BFD histories of the three set-ups, the right-lung pressure on the
thorax (with the paper's bulk-viscosity variant, Model 2: Q1 0.1, Q2 0) and the sternal
acceleration. Paper times on its FE clock are shown on ours (contact at t = 0: FE time - 8 us).
"""

from __future__ import annotations

import json
import sys
from importlib import resources
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from solver import parse_spec, simulate  # noqa: E402
from solver.outputs.paper_compare import compare_with_paper, load_paper_targets  # noqa: E402
from solver.paper import SETUPS, _fmt  # noqa: E402

DOCS = ROOT / "docs"
IMG = DOCS / "img"

NOTES = """\
## Calibration status (issue 4)

- The armour stage is written (2026-12-18): `tools/calibrate.py armour --maxiter 25 --write`
  (scipy differential evolution, seed 1, the 12 armour parameters on the unit cube of their
  preset ranges, starting from the provisional values; 25 generations, 6,656 free-standing
  solves on both meshes, about 5 minutes on one core, then the candidates' checks). The
  values and their records (target, range, value, result, method and the checks below) are in
  `type53_api.json`, `sic.json` and `uhmwpe.json`; the filling and the tissues keep their
  values, with a record of the stage that ran and why its value was not taken (the next two
  items). The free-standing case is read over 3 ms
  and its peak counts only when the BFD springs back (falls by 5 % within 500 us). A
  candidate is tried when both meshes put the peak and its time inside their bands (the
  misfit to 45 mm and 1100 us only orders them), and written when the paper's thorax
  converges (BFD peak and maximum compression within 2 % between mesh 1 and 0.5) and the
  shipped five-shot group runs (alone and with
  compaction at mesh 1, three shots at mesh 0.5). Of the final population's 60 best, 40 are in
  band on both meshes; the three best of them (44.1 mm at 1035 us, misfit 1.20, and the next
  two) miss the thorax's compression by +10.3, +17.1 and -15.9 %, and the fourth is written:
  - insert alone 45.0 mm at 1176 us (mesh 0.5: 42.2 mm at 1163 us), the BFD falling by 8.8 %
    within 500 us after the peak;
  - thorax BFD 10.32 / 10.21 mm and compression 7.86 / 7.82 mm at mesh 1 / 0.5 (+1.1 %,
    +0.5 %); VClocal,max 20.4 / 22.9 m/s does not converge (-11 %; docs/SOLVER.md, known
    limits);
  - the five-shot group: second to fifth shots 18.5-24.0 mm (the tiles' edges cut their
    conoids to 20.5 mm), 17.4-20.6 mm with compaction;
  - the four trends kept (ribs as muscle cut the lung's positive peak by 46.5 %, the paper
    64 %); 2 of 11 rows in band (the provisional presets: 1);
  - values (range): Y_p 2.41 GPa (1-2.5), c_f 0.713 (0.5-1), residual rod 0.0117 (0.01-0.3),
    conoid 65.8 deg (60-70), crack speed 3092 m/s (2000-8000), draw-in 25.1 MPa (5-200),
    hardening 1.20 GPa (0-2), bending factor 0.0319 (0.01-1), G12 0.211 GPa (0.19-2),
    E1 = E2 40.9 GPa (25-55), G13 1.83 GPa (0.05-2), failure strain 3.32 % (2-4); E_m
    1.64 GPa (0.5-5). Y_p, the residual fraction and G13 sit near a bound.
  The fine mesh's time to peak lies on a plateau: the same values rounded to 6 digits put it
  at 1362 us (42.1 mm), so `--write` keeps full precision. The written armour crushed the
  muscle under the group's second shot until the dent a shot leaves was fixed the same day
  (docs/SOLVER.md): the memory had rebuilt the still-loaded laminate at 600 us as a 5.8 mm
  stress-free dent. compaction's default permanent set was recalibrated with it
  (`tools/calibrate_compaction.py`: 0.0063 -> 0.0039).
- The filling stage ran and its value is not taken (2026-12-20, `tools/calibrate.py filling
  --write`): only runs whose body mesh stays untangled count. A log grid of 13 values over the
  filling's range (10 kPa-10 MPa) and six bisections at the tangling threshold give G =
  1.46 MPa, the softest untangled filling, with an indentation of 15.4 mm (the BFD on the
  block peaks at 10.6 mm at 185 us; the surface then runs on to its deepest at 392 us)
  against 52.7-66.1 mm. Below about 1.45 MPa the block's surface leaves the plate and runs on
  into the block by its own inertia, and the one-point Lagrangian mesh on the axis folds into
  bow-ties (1 to 22 elements); those runs read 17-57 mm, the tangled node's depth, and do not
  count (the stored 0.3 MPa reads 44.2 mm that way, and the table marks it). That the softest
  fillings read 54-57 mm suggests the paper's indentation is such a temporary cavity, which
  needs a remapping (ALE) mesh to follow (docs/SOLVER.md). The stage's rule is the tissue
  stage's: a value is taken only when it brings its row into the band, and 15.4 mm does not,
  so the filling keeps 0.3 MPa and its entries (the block's and, tied to it, the thorax's
  cavity filling: one material) carry a `calibrated` record with `"taken": false`, the value
  found, its reading, the grid and the reason. Taken, 1.46 MPa would move the paper's thorax
  by under 1 % in every row (VClocal,max 20.37 -> 20.39 m/s, sternum ratio 20.0 -> 20.2 %)
  and would cost two hidden-effect diagnoses their margins (measured 2026-12-20:
  `tissue_viscoelasticity`'s fit, the likelihood's optimum at chi2 278.7 against 300.3 at the
  hidden point, leaves the BFD's NRMSE at 4.22 % against its bound 3.44 %; compaction's fit on
  the sequence stops at chi2 929.5 near a permanent set of 0.002 while the hidden 0.02 reads
  907.8, chi2 bumping by about 10 between permanent sets 0.001 apart; docs/SOLVER.md).
- The tissue stage ran and its values are not taken (2026-12-20, `tools/calibrate.py filling
  tissue --tissue-maxiter 10 --write`, with the stored filling and after the insert's rim and
  the contact ledger were fixed; differential evolution, seed 1, popsize 3 over the 8 tissue
  parameters, 264 thorax solves, about 15 minutes on one core). Its best candidate, misfit
  486.6 against the stored 597.7, keeps the four trends (ribs as muscle cut the lung's
  positive peak by 52.7 %) and the thorax's convergence (BFD +0.2 %, compression +0.1 %;
  VClocal,max -23.6 %): muscle G 6.83 MPa (10 kPa-10 MPa), lung K0 2.38 MPa (0.1-5),
  mu_max 0.765 (0.5-0.8), lung viscosity 0.683 Pa s (0.01-10), heart curve scale 0.846
  (0.5-2), sternum ring 22.2-37.4 mm (inner 20-80, outer 30-100), outer offset 70.8 mm
  (60-120). It moves VClocal,max 20.4 -> 12.6 m/s, the compression 7.86 -> 7.46 mm, the
  sternum ratio 20.0 -> 49.4 % (past the band's 45.3), the heart's attenuation 98.8 -> 97.7 %
  and the stage-III onsets to 29 / 111 / 99 us (29 / 132 / 87 stored), and brings no row into
  its band, as the stored tissues have none. The stage takes a candidate only when it brings
  more thorax rows into their bands than the stored tissues (a lower misfit with none in band
  is not worth moving the reviewed values: the 2026-12-18 run's best, misfit 489 with no row
  in band, left the compaction effect's permanent set nearly unobservable on the hidden-effect
  sequence), so the tissues keep their values, and each of the 8 entries carries a
  `calibrated` record with `"taken": false`, the value found, the thorax rows at both points,
  the candidate's checks and the reason. An earlier run the same day, before the rim, lost
  its two best candidates to failed trend runs (the insert's edge broke the ledger, 9.45 % at
  1330 us; a lung element inverted at 1282 us, lung viscosity 0.047 Pa s) and took the third
  (misfit 514.6, no row in band); the differential evolution's path depends on such failures,
  so the two runs' candidates differ.
- The provisional armour (draw-in flow stress at its 5 MPa bound) did not peak: its BFD still
  rose at 3 ms (41.0 mm at 1600 us, 45.8 mm at 3000 us), the deformation spreading as a
  plastic hinge at about sqrt(T / m_areal) = 37 m/s. A peak near 1.1 ms needs a faster hinge
  (draw-in tens of MPa) and more momentum from the rod (the momentum flux factor c_f).
- BFD reading: the paper does not state the BFD peak. Its RMSE 0.427 mm and NRMSE 1.15 % give a
  normalising value of 37.1 mm, the peak if NRMSE was range-normalised; a mean-normalised NRMSE
  puts the peak at about 45-55 mm. The calibration aims at the mean-normalised reading's low end
  (45 mm): with draw-in slip and no ply failure the 37.1 mm reading is reached only on the band's
  edge, and the filling indentation (about 60 mm) points to the larger reading (PHYSICS.md 2.2).
- Set-ups: the BFD curves are read as the insert alone in a frame (3D-DIC needs a view of the
  back face), the indentation as the insert on a block of filling, the organ responses as the
  insert on the thorax (`solver/data/paper_targets.json`, `configurations`).
- What the preset ranges can reach from the calibrated armour (`tools/calibrate.py reach`, the
  table below; mesh 1, 2026-12-18, after the armour was written). Searched one row at a time,
  only the sternum's back-to-front pressure ratio comes inside its band (43.4 %, with the
  sternum ring's inner radius at its 20 mm bound), and then none of the thorax's other rows is
  in band. The free-standing rows are in band as stored. The others stay out even searched
  alone (with the provisional armour the time of the peak compression rate and the stage-III
  order could be brought in; from the calibrated one they cannot):
  - the muscle layer's maximum compression (best 4.14 mm against 0.85-1.59 mm), and with it
    VClocal,max (best 2.58 m/s against 0.19-0.31) and the peak compression rate (best
    74.9 m/s against 12.1-22.4), whose time stays at first engagement (best 16 us against
    32-92). The back face bulges into the thorax over about 20 mm of half-width, and the
    33.7 mm muscle layer flows aside under it: PHYSICS.md 2.3's crater. With the provisional
    armour the muscle's G at its 10 MPa bound left 3.5 mm; a stiffer laminate in bending
    widens the bulge but cuts the insert's own BFD;
  - the stage-III order: the heart's onset comes before the right lung's (margin -45 us
    stored, -10 us at best, with the lung's K0 at its 5 MPa bound);
  - the right lung's stress attenuation (best 97.6 % against 59.3-71.3 %): with G = 0 the
    lung's equivalent stress is its tensor viscosity's, and at the viscosity's 10 Pa s bound
    its peak is still 2-3 % of the rib's;
  - the heart's stress attenuation (best 98.4 % against 76.2-88.2 %): no parameter in range
    moves it by more than 1 point;
  - the filling indentation: an untangled block reads at most 19.4 mm (readings from softer,
    tangled fillings do not count), against 52.7-66.1 mm. The armour's BFD on the block would
    have to be near 60 mm.
- `tests/solver/test_paper_bands.py` keeps the rows inside their bands inside them and holds the
  others at the numbers above.
"""


def _run(file: str, **changes):
    folder = resources.files("solver").joinpath("data", "paper_specs")
    spec = json.loads(folder.joinpath(file).read_text())
    for section, vals in changes.items():
        spec[section] = {**spec.get(section, {}), **vals}
    return simulate(parse_spec(spec))


def _t_us(hist) -> np.ndarray:
    return 1e6 * (hist.t0_s + hist.dt_s * np.arange(hist.n))


def markdown_table(rows: list[dict]) -> str:
    head = "| quantity | set-up | model | paper | error | band | pass |\n" + "|---" * 7 + "|"
    body = [
        "| "
        + " | ".join(
            _fmt(r.get(k)) if k != "quantity" else f"`{r[k]}`"
            for k in ("quantity", "setup", "value", "paper_value", "error", "band", "pass")
        )
        + " |"
        for r in rows
    ]
    passed = sum(1 for r in rows if r.get("pass"))
    return "\n".join([head, *body, "", f"{passed} of {len(rows)} rows inside their bands."])


def plot_bfd(results: dict, tg: dict) -> None:
    fig, ax = plt.subplots(figsize=(7, 4))
    labels = {"free_standing": "insert alone (frame)", "filling_block": "on filling block",
              "thorax": "on thorax"}  # fmt: skip
    for name, res in results.items():
        h = res.histories[0]
        ax.plot(_t_us(h), 1e3 * h.channels["bfd"], label=f"BFD, {labels[name]}")
    fb = results["filling_block"].histories[0]
    ax.plot(_t_us(fb), 1e3 * fb.channels["filling.surface.disp"], "--",
            label="filling surface (indentation)")  # fmt: skip
    lo, hi = tg["bfd"]["peak_band_mm"]
    ax.axhspan(lo, hi, color="0.9", zorder=0, label="free-standing peak band 37-60 mm")
    ax.axvline(tg["bfd"]["time_to_peak_us_test"], color="k", ls=":", lw=1,
               label="paper test time to peak 1100 us")  # fmt: skip
    ax.set(xlabel="time from contact (us)", ylabel="displacement into the body (mm)",
           title="Back-face deformation, the paper's three set-ups")  # fmt: skip
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(IMG / "paper_bfd.png", dpi=110)
    plt.close(fig)


def plot_lung(base, low_q, tg: dict) -> None:
    fig, ax = plt.subplots(figsize=(7, 4))
    for res, lab in ((base, "Q1 1.5, Q2 0.06 (Model 1)"), (low_q, "Q1 0.1, Q2 0 (Model 2)")):
        h = res.histories[0]
        ax.plot(_t_us(h), 1e-6 * h.channels["right_lung.pressure"], label=lab)
    t_rise = tg["stage_III_events_us"]["right_lung_pressure_rise"] - tg["clock"]["t_contact_fe_us"]
    ax.axvline(t_rise, color="k", ls=":", lw=1, label=f"paper lung pressure rise ({t_rise:g} us)")
    ax.set(xlabel="time from contact (us)", ylabel="pressure (MPa, + compression)",
           title="Right-lung pressure on the thorax")  # fmt: skip
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(IMG / "paper_right_lung_pressure.png", dpi=110)
    plt.close(fig)


def plot_sternum(base, tg: dict) -> None:
    fig, ax = plt.subplots(figsize=(7, 4))
    h = base.histories[0]
    ax.plot(_t_us(h), h.channels["sternum.accel"], label="model, sternum (+ into the body)")
    ff = tg["filled_vs_unfilled_thorax"]
    peak = abs(ff["filled_sternal_accel_peak_m_s2"])
    t_pk = ff["filled_sternal_accel_peak_time_us"]
    ax.plot([t_pk] * 2, [-peak, peak], "ko", ms=4,
            label=f"paper peak magnitude {peak:.3g} m/s2 at {t_pk} us")  # fmt: skip
    ax.set(xlabel="time from contact (us)", ylabel="acceleration (m/s2)",
           title="Sternal acceleration (compare magnitudes: the paper's axis differs)")  # fmt: skip
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(IMG / "paper_sternal_accel.png", dpi=110)
    plt.close(fig)


REACH = DOCS / "calibration_reach.json"


def reach_section() -> str:
    """docs/calibration_reach.json (``tools/calibrate.py reach``) as a table, when present."""
    if not REACH.exists():
        return ""
    rec = json.loads(REACH.read_text())
    lines = [
        "## What the preset ranges can reach (issue 4)",
        "",
        f"`tools/calibrate.py reach` ({rec['date']}, mesh 1; `tools/calibration_reach.py` says "
        "how): each row's lowest and highest value with one parameter at a range end and the "
        "others stored, and for a row out of its band the closest a search for that row alone "
        "came (differential evolution over the four parameters that moved it most, the rest at "
        "their helpful end). A row the search for it alone cannot bring in is out of reach of "
        "the joint calibration as far as these solves show; the last column counts the rows of "
        "the same set-up still in band at that row's best point (their values are in the "
        "record). The free-standing rows are read "
        "over 3 ms, as the armour stage reads them: 3000 us means no real peak (a BFD falling "
        "by 5 % within 500 us) before then.",
        "",
        "| quantity | band | stored | lowest (one at a time) | highest (one at a time) "
        "| own search: best | in band | parameters at a range end "
        "| its set-up's other rows in band there |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for q, r in rec["rows"].items():
        lo, hi = r.get("lowest", {}), r.get("highest", {})
        d = r.get("directed")
        best = _fmt(d["best_value"]) if d else "-"
        inb = ("yes" if d["in_band"] else "NO") if d else "yes (stored)"
        ends = ", ".join(d["at_range_end"]) if d else ""
        others = (d or {}).get("others_at_best")
        inside = [k for k, o in (others or {}).items() if o["in_band"]]
        cost = f"{len(inside)} of {len(others)}" if others else ""
        cost += (": " + ", ".join(inside)) if inside else ""
        lines.append(
            f"| `{q}` | {_fmt(r['band'])} | {_fmt(r['stored'])} "
            f"| {_fmt(lo.get('value'))} ({lo.get('parameter', '-')} {lo.get('end', '')}) "
            f"| {_fmt(hi.get('value'))} ({hi.get('parameter', '-')} {hi.get('end', '')}) "
            f"| {best} | {inb} | {ends} | {cost} |"
        )
    lines += ["", "The stage-III order row is its smaller onset margin in us (band 0 to inf).", ""]
    return "\n".join(lines)


def main() -> None:
    IMG.mkdir(parents=True, exist_ok=True)
    tg = load_paper_targets()
    results = {name: _run(file) for name, file in SETUPS.items()}
    low_q = _run(SETUPS["thorax"], solver={"q1": 0.1, "q2": 0.0})
    rows = compare_with_paper(**{k: v.summary for k, v in results.items()})
    plot_bfd(results, tg)
    plot_lung(results["thorax"], low_q, tg)
    plot_sternum(results["thorax"], tg)
    text = "\n".join(
        [
            "# The model against the paper",
            "",
            "Gui, Zhu et al., CMES 148(1) 2026, doi:10.32604/cmes.2026.084643. Generated by "
            "`tools/paper_page.py` from the shipped specs (`solver/data/paper_specs`) and targets "
            "(`solver/data/paper_targets.json`); `babt paper` and `benchmarks/paper_table.py` "
            "print the same table. Times are from first contact (paper FE times less 8 us).",
            "",
            markdown_table(rows),
            "",
            NOTES,
            reach_section(),
            "## Curves",
            "",
            "![BFD](img/paper_bfd.png)",
            "",
            "![Right-lung pressure](img/paper_right_lung_pressure.png)",
            "",
            "![Sternal acceleration](img/paper_sternal_accel.png)",
            "",
        ]
    )
    (DOCS / "PAPER.md").write_text(text)
    print(f"wrote {DOCS / 'PAPER.md'} and 3 plots under {IMG}")


if __name__ == "__main__":
    main()
