"""``babt run``: the result JSON on stdout, the measurement CSV, one-line errors with status 2."""

from __future__ import annotations

import json

import pytest
from solver_cases import paper_spec

from solver.cli import parse_effect_option, run_command
from solver.errors import SpecError
from solver.validation import read_measurement_csv


def _write(tmp_path, body) -> str:
    path = tmp_path / "spec.json"
    path.write_text(json.dumps(body))
    return str(path)


def test_run_prints_the_result_and_writes_histories(tmp_path, capsys):
    spec = _write(tmp_path, paper_spec(solver={"t_end_us": 150, "mesh_scale": 2.0}))
    out_csv = tmp_path / "h.csv"
    out_json = tmp_path / "r.json"
    assert run_command([spec, "--histories", str(out_csv), "--out", str(out_json)]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads(out_json.read_text())
    assert printed["bfd"]["peak_mm"] > 0
    measured = read_measurement_csv(out_csv)
    names = set(measured.channels)
    assert {"bfd", "right_lung.pressure", "sternum.accel"} <= names


def test_bad_spec_is_one_line_naming_the_field(tmp_path, capsys):
    spec = _write(tmp_path, {"projectile": {"velocity_m_s": 5000}})
    assert run_command([spec]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "projectile.velocity_m_s" in err


def test_unknown_effect_is_rejected(tmp_path, capsys):
    spec = _write(tmp_path, paper_spec())
    assert run_command([spec, "--effect", "no_such:k=1"]) == 2
    assert "unknown effect" in capsys.readouterr().err


def test_missing_file_and_bad_option(tmp_path, capsys):
    assert run_command([str(tmp_path / "none.json")]) == 2
    with pytest.raises(SystemExit) as info:
        run_command([])
    assert info.value.code == 2


def test_effect_option_parsing():
    assert parse_effect_option("armor_body_gap:gap_mm=3,x=1e-3") == (
        "armor_body_gap",
        {"gap_mm": 3.0, "x": 1e-3},
    )
    assert parse_effect_option("compaction") == ("compaction", {})
    with pytest.raises(SpecError):
        parse_effect_option("gap:k")


def test_sequence_writes_one_csv_per_shot_and_the_table_to_stderr(tmp_path, capsys):
    shots = [{"velocity_m_s": 872.1}, {"velocity_m_s": 850.0, "offset_x_mm": 60.0}]
    spec = _write(tmp_path, paper_spec(solver={"t_end_us": 150, "mesh_scale": 2.0}, shots=shots))
    out_csv = tmp_path / "OUT.csv"
    assert run_command([spec, "--histories", str(out_csv)]) == 0
    captured = capsys.readouterr()
    result = json.loads(captured.out)
    assert len(result["shots"]) == 2 and len(result["group"]["right_lung_max_pa"]) == 2
    assert "right-lung first peak" in captured.err
    assert not out_csv.exists()
    for k in (1, 2):
        assert "bfd" in read_measurement_csv(tmp_path / f"OUT.shot{k}.csv").channels


def test_compare_a_run_with_its_own_histories_scores_perfectly(tmp_path, capsys):
    from solver.cli import compare_command

    spec = _write(tmp_path, paper_spec(solver={"t_end_us": 150, "mesh_scale": 2.0}))
    csv = tmp_path / "self.csv"
    assert run_command([spec, "--histories", str(csv)]) == 0
    capsys.readouterr()
    assert compare_command([spec, str(csv), "--out", str(tmp_path / "rep.json")]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["diagnosis"] is None
    bfd = report["metrics"]["bfd"]
    assert bfd["nrmse_pct"] < 0.01 and bfd["iso18571"]["R"] > 0.99


def test_compare_names_a_broken_measurement(tmp_path, capsys):
    from solver.cli import compare_command

    spec = _write(tmp_path, paper_spec())
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,bfd [m]\n0,0\nx,1\n")
    assert compare_command([spec, str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.csv" in err and "line 3" in err
