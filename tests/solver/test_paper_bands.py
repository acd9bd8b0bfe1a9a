"""Regression on the paper's table: the calibrated presets against paper_targets.json.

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

INSIDE_BANDS = ("bfd_peak_mm", "bfd_time_to_peak_us")
# The armour stage of tools/calibrate.py is written (projectile, strike face and laminate; the
# records are in the preset files): the insert alone peaks at 45.0 mm at 1176 us and springs back,
# on both meshes. The filling and tissue stages ran and their best values were not taken (no row
# into band; the records say so), so those entries keep their values. These are the other rows'
# numbers with those presets: the value and the absolute floor of its tolerance. docs/PAPER.md says
# which mechanism keeps each one out of its band, and what the ranges can reach (tools/calibrate.py
# reach).
BEST_FIT: dict[str, tuple[float, float]] = {
    "filling_indentation_mm": (44.19, 5.0),
    "vc_local_max_m_s": (20.37, 0.5),
    "max_compression_mm": (7.862, 0.5),
    "max_compression_velocity_m_s": (178.6, 5.0),
    "time_of_max_velocity_us": (15.0, 5.0),
    "sternum_back_to_front_pressure_pct": (20.01, 1.5),
    "right_lung_stress_attenuation_pct": (99.69, 1.0),
    "heart_stress_attenuation_pct": (98.80, 1.0),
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
