"""What ``tools/calibrate.py --write`` puts into the preset files (``calibrate.write``).

A stage whose value is taken writes the value and a ``calibrated`` record with ``taken``
true; a stage that ran and whose best value was not taken (``declined``) leaves every value as
it was and writes a record with ``taken`` false, the value it found, the rows there and the
reason, into the entry and into every entry tied to it. The files are written into a scratch
folder; the shipped presets are only read.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))

import calibrate  # noqa: E402

from solver import presets  # noqa: E402

ROWS = [
    {"quantity": "filling_indentation_mm", "setup": "filling_block", "value": 44.1},
    {"quantity": "max_compression_mm", "setup": "thorax", "value": 7.86},
    {"quantity": "vc_local_max_m_s", "setup": "thorax", "value": 20.4},
]


def entry(folder: Path, kind: str, name: str, path: str) -> dict:
    data = json.loads((folder / kind / f"{name}.json").read_text())
    for key in path.split("."):
        data = data[key]
    return data


@pytest.fixture
def scratch(tmp_path, monkeypatch):
    for kind in presets.KINDS:
        (tmp_path / kind).mkdir()
    monkeypatch.setattr(calibrate, "PRESETS", tmp_path)
    return tmp_path


def test_a_declined_stage_keeps_its_values_and_records_what_it_found(scratch):
    declined = {
        "filling": {
            "found": {"filling_g_pa": 1.46e6},
            "rows": [{"quantity": "filling_indentation_mm", "value": 15.4}],
            "reason": "brings no row into band",
            "checks": {"in_band": False},
        },
        "tissue": {
            "found": {"muscle_g_pa": 8.21e6, "lung_k0_pa": 3.22e6},
            "rows": [
                {"quantity": "max_compression_mm", "setup": "thorax", "value": 7.27},
                {"quantity": "vc_local_max_m_s", "setup": "thorax", "value": 12.9},
            ],
            "reason": "0 thorax rows in band, the stored tissues 0",
            "checks": {"thorax_rows_in_band": 0},
        },
    }
    written = calibrate.write({}, {}, ROWS, None, declined)
    assert {p.name for p in written} == {"filling_block.json", "am50_right_anterior.json"}
    site = ("impact_sites", "am50_right_anterior")
    for (kind, name), path in [
        (("impact_sites", "filling_block"), "tissues.filling.params.G"),
        (site, "tissues.filling.params.G"),  # tied: one filling material
    ]:
        stored = presets.load(kind, name)
        e = entry(scratch, kind, name, path)
        before = calibrate._entry(stored, path)
        assert e["value"] == before["value"]  # not taken: the value stays
        rec = e["calibrated"]
        assert rec["taken"] is False and rec["stage"] == "filling"
        assert rec["found"] == 1.46e6 and rec["value"] == before["value"]
        assert rec["result"] == {"filling_indentation_mm": 44.1}
        assert rec["result_found"] == {"filling_indentation_mm": 15.4}
        assert rec["range"] == [before["min"], before["max"]]
        assert rec["reason"] == "brings no row into band"
    assert "note" in entry(scratch, *site, "tissues.filling.params.G")["calibrated"]
    muscle = entry(scratch, *site, "tissues.muscle.params.G")
    assert (
        muscle["value"] == calibrate._entry(presets.load(*site), "tissues.muscle.params.G")["value"]
    )
    assert muscle["calibrated"]["found"] == 8.21e6
    assert muscle["calibrated"]["result_found"] == {
        "max_compression_mm": 7.27,
        "vc_local_max_m_s": 12.9,
    }
    assert muscle["calibrated"]["result"] == {"max_compression_mm": 7.86, "vc_local_max_m_s": 20.4}
    assert "Provisional" not in muscle["source"]  # the record now says where the value stands
    # an entry no stage searches keeps no record
    assert "calibrated" not in entry(scratch, *site, "tissues.muscle.params.K")


def test_a_taken_stage_writes_its_value(scratch):
    written = calibrate.write(
        {"filling_g_pa": 2.0e6},
        {"filling_g_pa": "filling"},
        ROWS,
        {"filling": {"in_band": True}},
    )
    assert len(written) == 2
    e = entry(scratch, "impact_sites", "filling_block", "tissues.filling.params.G")
    assert e["value"] == 2.0e6
    assert e["calibrated"]["taken"] is True
    assert e["calibrated"]["checks"] == {"in_band": True}
    assert "found" not in e["calibrated"]


def _filling_stage(in_band: bool):
    best = {"g_pa": 1.46e6, "indentation_mm": 60.0 if in_band else 15.4, "valid": True}
    return {"filling_g_pa": 1.46e6}, {
        "in_band": in_band,
        "band_mm": [52.67, 66.09],
        "best_untangled": best,
    }


@pytest.mark.parametrize("in_band", [True, False])
def test_the_filling_value_is_taken_only_when_its_row_comes_into_band(monkeypatch, in_band):
    monkeypatch.setattr(calibrate, "calibrate_filling", lambda values: _filling_stage(in_band))
    stored = {"g_pa": 3e5, "indentation_mm": 44.2, "valid": False}
    monkeypatch.setattr(calibrate, "filling_reading", lambda values, g: {**stored, "g_pa": g})
    found, taken, declined = calibrate.filling_decision({"filling_g_pa": 3e5})
    assert found == {"filling_g_pa": 1.46e6}
    if in_band:
        assert taken is not None and taken["in_band"] and declined is None
        return
    assert taken is None and declined is not None
    assert declined["rows"] == [{"quantity": "filling_indentation_mm", "value": 15.4}]
    assert "outside the band 52.7-66.1 mm" in declined["reason"]
    # the stored value's own reading is named, and why it does not count
    assert "the stored G 0.3 MPa reads 44.2 mm from a tangled mesh" in declined["reason"]
    assert declined["checks"]["stored_reading"]["valid"] is False
