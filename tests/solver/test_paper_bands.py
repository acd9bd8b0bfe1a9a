"""Regression on the paper's table (issue 4): the calibrated presets against paper_targets.json.

The three shipped set-ups (``solver/data/paper_specs``) run once per module. Rows the
calibration brings inside their bands must stay inside them. Rows no parameter set inside the
preset ranges can meet (the calibration report and docs/PAPER.md say why) must stay at the
best-fit numbers stored below, within ``REL_TOL`` (relative, with the absolute floor of each
row): a change of the model or the presets that moves them shows up here, and whoever makes it
reruns ``tools/calibrate.py`` and updates the numbers with the new calibration record.
"""

from __future__ import annotations

import pytest

from solver.outputs.paper_compare import compare_with_paper
from solver.paper import paper_summaries

INSIDE_BANDS = ("bfd_peak_mm",)
# The presets hold their provisional values: the joint calibration of tools/calibrate.py (seed 1,
# 2026-12-13) meets the free-standing and filling-block bands, but its laminate and projectile
# invert the axis muscle element of the paper's thorax at mesh_scale 0.5, which fails
# tests/verification/test_convergence.py, so it was not written (see the issue-4 report). These
# are the rows' numbers with the provisional values: the value and the absolute floor of its
# tolerance (2026-12-18, with the riding rod meeting the conoid's mean velocity). docs/PAPER.md
# says which mechanism keeps each one out of its band, and what the ranges can reach
# (tools/calibrate.py reach).
BEST_FIT: dict[str, tuple[float, float]] = {
    "bfd_time_to_peak_us": (1600.0, 20.0),
    "filling_indentation_mm": (75.22, 5.0),
    "vc_local_max_m_s": (29.46, 0.5),
    "max_compression_mm": (9.791, 0.5),
    "max_compression_velocity_m_s": (122.7, 5.0),
    "time_of_max_velocity_us": (208.0, 5.0),
    "sternum_back_to_front_pressure_pct": (14.32, 1.5),
    "right_lung_stress_attenuation_pct": (99.75, 1.0),
    "heart_stress_attenuation_pct": (98.81, 1.0),
}
REL_TOL = 0.05


@pytest.fixture(scope="module")
def rows():
    return {r["quantity"]: r for r in compare_with_paper(**paper_summaries())}


@pytest.mark.parametrize("quantity", INSIDE_BANDS)
def test_calibrated_rows_stay_inside_their_bands(rows, quantity):
    row = rows[quantity]
    assert row["pass"], row


@pytest.mark.parametrize("quantity", sorted(BEST_FIT))
def test_unmet_rows_stay_at_the_stored_best_fit(rows, quantity):
    value, floor = BEST_FIT[quantity]
    got = rows[quantity]["value"]
    assert got == pytest.approx(value, rel=REL_TOL, abs=floor), rows[quantity]
