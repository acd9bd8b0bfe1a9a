"""paper_compare: rows of the paper's table, with the project's bands."""

import json
from pathlib import Path

import pytest

from solver.outputs import compare_with_paper, load_paper_targets

SHARED_TARGETS = Path(__file__).resolve().parents[3] / "shared" / "reference" / "paper_targets.json"


def paper_like_summaries(scale: float = 1.0) -> dict:
    thorax = {
        "vc_local": {
            "vc_max_m_s": 0.249 * scale,
            "max_compression_mm": 1.22 * scale,
            "max_compression_velocity_m_s": 17.24 * scale,
            "time_of_max_velocity_us": 62.0 * scale,
        },
        "attenuation": {
            "sternum_back_to_front_pressure_pct": 39.3 * scale,
            "right_lung_stress_attenuation_pct": 65.3 * scale,
            "heart_stress_attenuation_pct": 82.2 * scale,
        },
        "peaks": {
            "costal_cartilage.front.pressure": {"t_onset_us": 46.0},
            "right_lung.pressure": {"t_onset_us": 48.0},
            "heart.pressure": {"t_onset_us": 72.0},
        },
    }
    return {
        "thorax": thorax,
        "free_standing": {"bfd": {"peak_mm": 45.0 * scale, "time_to_peak_us": 1100.0 * scale}},
        "filling_block": {"bfd": {"indentation_mm": 58.52 * scale}},
    }


def test_paper_values_pass_every_row():
    rows = compare_with_paper(**paper_like_summaries())
    assert len(rows) == 11
    assert all(r["pass"] for r in rows), [r for r in rows if not r["pass"]]
    by = {r["quantity"]: r for r in rows}
    assert by["time_of_max_velocity_us"]["paper_value"] == 62.0
    assert by["time_of_max_velocity_us"]["band"] == [32.0, 92.0]
    assert by["vc_local_max_m_s"]["band"] == pytest.approx([0.18675, 0.31125])
    assert by["heart_stress_attenuation_pct"]["band"] == pytest.approx([76.2, 88.2])
    assert by["filling_indentation_mm"]["band"] == pytest.approx([52.668, 66.088])
    assert by["bfd_peak_mm"]["band"] == [37.0, 60.0] and by["bfd_peak_mm"]["error"] is None
    assert by["stage_III_order"]["paper_value"] == [46.0, 48.0, 72.0]
    assert by["vc_local_max_m_s"]["error"] == pytest.approx(0.0)
    json.dumps(rows, allow_nan=False)


def test_values_out_of_band_fail():
    rows = compare_with_paper(**paper_like_summaries(scale=1.5))
    by = {r["quantity"]: r for r in rows}
    assert not by["vc_local_max_m_s"]["pass"]
    assert by["vc_local_max_m_s"]["error"] == pytest.approx(0.5 * 0.249)
    assert not by["bfd_peak_mm"]["pass"]  # 67.5 mm
    assert not by["heart_stress_attenuation_pct"]["pass"]


def test_wrong_order_and_missing_setups_fail():
    s = paper_like_summaries()
    s["thorax"]["peaks"]["heart.pressure"]["t_onset_us"] = 40.0
    rows = compare_with_paper(thorax=s["thorax"], free_standing=None, filling_block=None)
    by = {r["quantity"]: r for r in rows}
    assert not by["stage_III_order"]["pass"]
    assert by["bfd_peak_mm"]["value"] is None and not by["bfd_peak_mm"]["pass"]
    assert not by["filling_indentation_mm"]["pass"]


def test_explicit_targets_are_used():
    targets = load_paper_targets()
    targets["vc_local"]["vc_max_m_s"] = 0.5
    by = {r["quantity"]: r for r in compare_with_paper(**paper_like_summaries(), targets=targets)}
    assert by["vc_local_max_m_s"]["paper_value"] == 0.5 and not by["vc_local_max_m_s"]["pass"]


@pytest.mark.skipif(not SHARED_TARGETS.exists(), reason="shared reference tree not present")
def test_shipped_targets_match_the_reference_numbers():
    shipped = load_paper_targets()
    reference = json.loads(SHARED_TARGETS.read_text())
    for key in ("copy_note", "note"):  # the shipped copy's notes name the shipped files
        shipped.pop(key, None)
        reference.pop(key, None)
    assert shipped == reference
