"""Regression on the paper's table: the calibrated presets against paper_targets.json.

The three shipped set-ups (``solver/data/paper_specs``) run once per module. Rows stored in
their bands (``tests/reference/solver_reference.json.gz``, ``paper_rows``, written by
``tests/reference/generate_reference.py``) must stay inside them; rows stored outside them
(docs/PAPER.md says which mechanism keeps each out) must stay at their stored values within
``REL_TOL`` relative. A change of the model or the presets that moves them shows up here, and
whoever makes it reruns the calibration and the generator and reviews the diff.
"""

from __future__ import annotations

import gzip
import json
import sys
from pathlib import Path

import pytest

from solver.outputs.paper_compare import compare_with_paper
from solver.paper import paper_summaries

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "reference"))
from generate_reference import REFERENCE_FILE  # noqa: E402

REL_TOL = 0.05


def _stored_rows() -> dict:
    return json.loads(gzip.decompress(REFERENCE_FILE.read_bytes()))["paper_rows"]


STORED = _stored_rows()


@pytest.fixture(scope="module")
def rows():
    return {r["quantity"]: r for r in compare_with_paper(**paper_summaries())}


@pytest.mark.parametrize("quantity", sorted(q for q, r in STORED.items() if r["pass"]))
def test_rows_in_their_bands_stay_inside_them(rows, quantity):
    row = rows[quantity]
    assert row["pass"], row


@pytest.mark.parametrize("quantity", sorted(q for q, r in STORED.items() if not r["pass"]))
def test_unmet_rows_stay_at_their_stored_values(rows, quantity):
    value = STORED[quantity]["value"]
    expected = None if value is None else pytest.approx(value, rel=REL_TOL)
    assert rows[quantity]["value"] == expected, rows[quantity]
