"""The armour stage's acceptance rules (tools/calibration_armour.py), on constructed readings.

A candidate is tried only when the free-standing peak and its time lie inside the paper's bands
with a real (springing-back) peak, and it is written only when the shipped five-shot group
still runs with it; a failing shot names itself in the record.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))

import calibration_armour as ca  # noqa: E402

from solver.errors import SolverError  # noqa: E402


def reading(peak_mm=45.0, time_us=1100.0, drop=0.08):
    return {"peak_mm": peak_mm, "time_to_peak_us": time_us, "drop": drop}


def test_the_bands_are_the_papers():
    assert ca.PEAK_BAND_MM == (37.0, 60.0)
    assert ca.TIME_BAND_US == (1000.0, 1300.0)


@pytest.mark.parametrize(
    ("r", "inside"),
    [
        (reading(), True),
        (reading(peak_mm=37.0, time_us=1000.0), True),  # band edges count
        (reading(peak_mm=60.0, time_us=1300.0), True),
        (reading(peak_mm=36.9), False),
        (reading(peak_mm=60.1), False),
        (reading(time_us=999.0), False),
        (reading(time_us=1301.0), False),
        (reading(drop=0.049), False),  # a plateau that does not spring back is no peak
        (reading(drop=0.0), False),  # the maximum at the window's end
    ],
)
def test_in_bands(r, inside):
    assert ca.in_bands(r) is inside


def test_readings_in_bands_needs_both_meshes(monkeypatch):
    fine_out = {1.0: reading(), ca.FINE_MESH: reading(time_us=1362.0)}
    monkeypatch.setattr(ca, "free_standing_peak", lambda v, m=1.0: fine_out[m])
    assert ca.readings_in_bands({}) is None  # the fine mesh's peak is out of its band
    fine_out[ca.FINE_MESH] = reading(peak_mm=42.2, time_us=1163.0)
    assert ca.readings_in_bands({}) == fine_out  # the readings come back for the record


def test_a_failing_shot_of_the_group_is_named_and_stops_the_check(monkeypatch):
    calls = []

    def fake_simulate(spec):
        calls.append((len(spec.shots), spec.solver.mesh_scale, [e.name for e in spec.effects]))
        if spec.effects:
            raise SolverError("inverted_element", "shot 2/5: tissue element 0 (muscle) failed")
        return type("R", (), {"summary": {"shots": [{"bfd": {"peak_mm": 10.0}}] * 5}})()

    monkeypatch.setattr(ca, "simulate", fake_simulate)
    out = ca.sequence_runs({})
    assert out["ok"] is False
    assert out["5 shots, mesh 1"] == [10.0] * 5
    assert "shot 2/5" in out["5 shots, mesh 1, compaction"]
    assert "3 shots, mesh 0.5, compaction" not in out  # stopped at the first failure
    assert calls == [(5, 1.0, []), (5, 1.0, ["compaction"])]


def test_the_group_runs_in_full_when_every_shot_does(monkeypatch):
    def fake_simulate(spec):
        n = len(spec.shots)
        return type("R", (), {"summary": {"shots": [{"bfd": {"peak_mm": 12.0}}] * n}})()

    monkeypatch.setattr(ca, "simulate", fake_simulate)
    out = ca.sequence_runs({})
    assert out["ok"] is True
    assert out["3 shots, mesh 0.5, compaction"] == [12.0] * 3
    assert ca.SEQUENCE_T_END_US == 600.0
