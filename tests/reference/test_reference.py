"""The solver against its stored reference (``generate_reference.py`` writes it).

Every history channel of every shot must match to ``HISTORY_TOL`` of that channel's range in the
reference, and every summary number to ``SUMMARY_RTOL`` relative (with an absolute floor of the
same size for numbers at zero), but the fitted forms' numbers (``/fits/``) to ``FIT_RTOL``: they
come from iterative least squares stopped when a step lowers the SSR by less than 1e-8
(``outputs.fit_stress.FTOL``), so a history that moves at round-off (another CPU's vector
instructions) moves a fitted parameter or its standard error by up to about sqrt(1e-8) of it;
strings, booleans and the set of pointers must be equal.
"""

from __future__ import annotations

import gzip
import json
import math

import numpy as np
import pytest
from generate_reference import CASES, REFERENCE_FILE, run_case

HISTORY_TOL = 1e-9  # of the channel's range in the reference
SUMMARY_RTOL = 1e-9
FIT_RTOL = 1e-4


def _reference() -> dict:
    return json.loads(gzip.decompress(REFERENCE_FILE.read_bytes()))["cases"]


def summary_mismatches(stored: dict, fresh: dict) -> list[str]:
    """Pointers whose values differ past the tolerance, or that only one side has."""
    bad = sorted(set(stored) ^ set(fresh))
    for pointer in sorted(set(stored) & set(fresh)):
        a, b = stored[pointer], fresh[pointer]
        if isinstance(a, float) and isinstance(b, float | int) and not isinstance(b, bool):
            tol = FIT_RTOL if pointer.startswith("/fits/") else SUMMARY_RTOL
            if not math.isclose(a, b, rel_tol=tol, abs_tol=tol):
                bad.append(f"{pointer}: {a!r} -> {b!r}")
        elif a != b:
            bad.append(f"{pointer}: {a!r} -> {b!r}")
    return bad


def history_mismatches(stored: list, fresh: list) -> list[str]:
    """Channels whose largest difference exceeds ``HISTORY_TOL`` of their stored range."""
    bad = []
    if len(stored) != len(fresh):
        return [f"{len(stored)} shots stored, {len(fresh)} run"]
    for k, (s, f) in enumerate(zip(stored, fresh, strict=True)):
        if set(s["channels"]) != set(f["channels"]):
            bad.append(f"shot {k + 1}: channels {sorted(set(s['channels']) ^ set(f['channels']))}")
        for name in sorted(set(s["channels"]) & set(f["channels"])):
            a = np.asarray(s["channels"][name])
            b = np.asarray(f["channels"][name])
            if a.shape != b.shape:
                bad.append(f"shot {k + 1} {name}: {a.shape} samples stored, {b.shape} run")
                continue
            span = float(np.ptp(a)) if a.size else 0.0
            worst = float(np.max(np.abs(a - b))) if a.size else 0.0
            if worst > HISTORY_TOL * max(span, 1e-300) and worst > 0.0:
                bad.append(f"shot {k + 1} {name}: off by {worst:.3e} of range {span:.3e}")
    return bad


def test_the_comparison_catches_a_moved_number():
    stored = {"/bfd/peak_mm": 10.0, "/setup": "thorax"}
    assert summary_mismatches(stored, dict(stored)) == []
    assert summary_mismatches(stored, {"/bfd/peak_mm": 10.0 * (1 + 1e-8), "/setup": "thorax"})
    assert summary_mismatches(stored, {"/bfd/peak_mm": 10.0})
    fit = {"/fits/heart.stress/se/A": 2.0}
    assert summary_mismatches(fit, {"/fits/heart.stress/se/A": 2.0 * (1 + 1e-6)}) == []
    assert summary_mismatches(fit, {"/fits/heart.stress/se/A": 2.0 * (1 + 1e-3)})
    shot = {"channels": {"bfd": [0.0, 1.0, 2.0]}}
    assert history_mismatches([shot], [shot]) == []
    assert history_mismatches([shot], [{"channels": {"bfd": [0.0, 1.0, 2.0 + 1e-8]}}])


@pytest.mark.parametrize(
    "case",
    [pytest.param(c, marks=pytest.mark.slow) if c == "five_shot_group" else c for c in CASES],
)
def test_case_matches_its_stored_reference(case):
    stored = _reference()[case]
    fresh = run_case(CASES[case])
    assert summary_mismatches(stored["summary"], fresh["summary"]) == []
    assert history_mismatches(stored["shots"], fresh["shots"]) == []
