"""Trends on the paper's case: the model must move the way the physics says.

Each comparison changes one thing of ``paper_b1.json`` and compares peaks of the histories.
"""

from __future__ import annotations

from solver_cases import paper_spec, run_cached

THICK_BACKING = [
    {
        "material": "sic",
        "thickness_mm": 10.0,
        "width_mm": 200.0,
        "height_mm": 250.0,
        "tile_mm": 50.0,
    },
    {"material": "uhmwpe", "thickness_mm": 16.0, "width_mm": 230.0, "height_mm": 280.0},
]


def _peaks(result):
    """Peaks of the histories; VClocal,max as the result reads it (the contract reading, the
    risk's input: RESULT.md ``/vc_local``), not the raw axis pair's diagnostic channel."""
    c = result.histories[0].channels
    return {
        "bfd": c["bfd"].max(),
        "vc": result.summary["vc_local"]["vc_max_m_s"],
        "lung_max": c["right_lung.pressure"].max(),
        "lung_min": c["right_lung.pressure"].min(),
    }


def test_faster_bullet_gives_larger_bfd_and_vc(paper_result):
    base = _peaks(paper_result)
    fast = _peaks(run_cached("fast", paper_spec(projectile={"velocity_m_s": 950.0})))
    assert fast["bfd"] > base["bfd"]
    assert fast["vc"] > base["vc"]


def test_thicker_backing_gives_smaller_bfd(paper_result):
    thick = _peaks(run_cached("thick", paper_spec(armor={"layers": THICK_BACKING})))
    assert thick["bfd"] < _peaks(paper_result)["bfd"]


def test_low_bulk_viscosity_deepens_the_lungs_negative_peak(paper_result):
    """The paper's Model 2 (Q1 = 0.1, Q2 = 0) against Model 1 (1.5, 0.06)."""
    low_q = _peaks(run_cached("low_q", paper_spec(solver={"q1": 0.1, "q2": 0.0})))
    assert low_q["lung_min"] < _peaks(paper_result)["lung_min"]


def test_ribs_with_muscle_stiffness_lower_the_lungs_positive_peak(paper_result):
    """The paper's Model 3: rib cage given muscle's material."""
    soft = _peaks(
        run_cached("ribs_muscle", paper_spec(impact_site={"materials": {"rib_cage": "muscle"}}))
    )
    assert soft["lung_max"] < _peaks(paper_result)["lung_max"]
