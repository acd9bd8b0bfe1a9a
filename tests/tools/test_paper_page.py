"""The data sections of docs/PAPER.md (``tools/paper_page.py``), without solving anything.

The calibration section lists every ``calibrated`` record of the shipped presets under its
stage, with the entry's stored value and, for a stage whose value was not taken, the value it
found; the set-ups section prints the targets' own notes; the tool answers ``--help`` without
running the paper cases.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))

import paper_page  # noqa: E402

from solver.outputs.paper_compare import load_paper_targets  # noqa: E402
from solver.paper import _fmt  # noqa: E402


def test_every_calibrated_record_is_listed_under_its_stage():
    records = paper_page.calibrated_records()
    assert records, "the shipped presets carry calibrated records"
    text = paper_page.calibration_section()
    for entry, node, rec in records:
        row = next(line for line in text.splitlines() if line.startswith(f"| `{entry}` |"))
        assert f"| {_fmt(node['value'])} |" in row
        if "found" in rec:
            assert f"| {_fmt(rec['found'])} |" in row
        stage_header = f"### Stage `{rec['stage']}`: "
        assert stage_header + ("taken" if rec.get("taken", True) else "not taken") in text
        assert text.index(stage_header) < text.index(row)


def test_a_stage_not_taken_gives_its_reason_and_the_result_at_the_value_found():
    records = paper_page.calibrated_records()
    declined = [rec for _, _, rec in records if rec.get("taken") is False]
    if not declined:
        pytest.skip("every stage's value is taken")
    text = paper_page.calibration_section()
    for rec in declined:
        assert f"- reason: {rec['reason']}" in text
    assert "- result at the value found: " in text


def test_compact_keeps_numbers_and_summarises_long_lists():
    line = paper_page._compact({"a": 1.23456, "b": {"ok": True}, "grid": [1, 2], "c": [{}, {}]})
    assert line == "a 1.235; b {ok yes}; c [2 records]"
    assert paper_page._compact(list(range(9))) == "[9 values]"


def test_setups_section_prints_the_targets_notes():
    tg = load_paper_targets()
    text = paper_page.setups_section(tg)
    for case in tg["configurations"]:
        assert f"- `{case}`: " in text
    assert tg["bfd"]["peak_note"] in text


def test_help_does_not_run_the_paper_cases(capsys, monkeypatch):
    monkeypatch.setattr(paper_page, "_run", lambda *a, **k: pytest.fail("solved on --help"))
    with pytest.raises(SystemExit) as exc:
        paper_page.main(["--help"])
    assert exc.value.code == 0
    assert "PAPER.md" in capsys.readouterr().out
