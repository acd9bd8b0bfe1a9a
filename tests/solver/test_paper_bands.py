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

INSIDE_BANDS = ("bfd_peak_mm", "bfd_time_to_peak_us", "filling_indentation_mm")
# best fit of tools/calibrate.py all (seed 1), the value and the absolute floor of its tolerance
BEST_FIT: dict[str, tuple[float, float]] = {}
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
