"""simulate(): every channel, determinism, the energy ledger, progress, cancellation, the guard."""

from __future__ import annotations

import json

import numpy as np
import pytest
from solver_cases import paper_spec

from solver import SolverCancelled, SolverError, simulate
from solver.channels import CHANNEL_UNITS
from solver.model import build_shot, run_shot
from solver.spec import expand, parse_spec


def test_paper_case_has_every_channel_of_result_md(paper_result):
    hist = paper_result.histories[0]
    missing = sorted(set(CHANNEL_UNITS) - set(hist.channels))
    assert not missing
    n = hist.n
    assert n == 1601 and hist.dt_s == pytest.approx(1e-6)
    for name, values in hist.channels.items():
        assert values.shape == (n,), name
        assert np.all(np.isfinite(values)), name
        assert hist.units[name] == CHANNEL_UNITS.get(name, hist.units[name])


def test_paper_case_summary_fields(paper_result):
    s = paper_result.summary
    json.dumps(s, allow_nan=False)
    assert s["bfd"]["peak_mm"] > 1.0
    assert 0 < s["bfd"]["time_to_peak_us"] <= 1600
    assert s["vc_local"]["d0_mm"] == pytest.approx(33.71)
    assert s["energy"]["balance_error_pct"] < 1.0
    prov = s["provenance"]
    assert prov["element_cycles"] > 0 and prov["wall_s"] > 0
    assert len(prov["spec_sha256"]) == 64
    assert set(s["stages"]) >= {"I", "II", "III", "IV"}


def test_same_spec_gives_identical_numbers():
    spec = parse_spec(paper_spec(solver={"t_end_us": 150, "mesh_scale": 2.0}))
    a = simulate(spec)
    b = simulate(spec)
    for name, values in a.histories[0].channels.items():
        np.testing.assert_array_equal(values, b.histories[0].channels[name], err_msg=name)


def test_energy_ledger_closes_for_each_set_up():
    for name in ("paper_b1", "paper_free_standing", "paper_filling_block"):
        r = simulate(parse_spec(paper_spec(name, solver={"t_end_us": 400, "mesh_scale": 2.0})))
        e = r.summary["energy"]
        assert e["max_balance_error_pct"] < 1.0, (name, e)
        assert e["eroded_j"] > 0 and e["internal_j"] > 0


def test_progress_is_reported_and_cancel_stops_between_chunks():
    spec = parse_spec(paper_spec(solver={"t_end_us": 300, "mesh_scale": 2.0}))
    seen: list[tuple[float, str]] = []
    simulate(spec, progress=lambda f, stage: seen.append((f, stage)))
    fractions = [f for f, _ in seen]
    assert fractions == sorted(fractions) and fractions[-1] == pytest.approx(1.0)
    assert {stage for _, stage in seen} >= {"stage IV"}
    with pytest.raises(SolverCancelled):
        simulate(spec, cancelled=lambda: True)


def test_guard_stops_a_blow_up_with_a_clear_reason():
    e = expand(parse_spec(paper_spec(solver={"t_end_us": 200, "mesh_scale": 2.0})))
    model = build_shot(e, e.shot_list()[0])
    model.tmat_table[:, 3] *= np.nan  # poison every tissue's bulk modulus
    with pytest.raises(SolverError) as info:
        run_shot(model, e.solver)
    assert info.value.reason in {"nonfinite", "energy_balance", "inverted_element"}


def test_a_collapsing_time_step_is_a_solver_error(monkeypatch):
    from solver.kernels import timeloop as tl

    e = expand(parse_spec(paper_spec(solver={"t_end_us": 400, "mesh_scale": 2.0})))
    model = build_shot(e, e.shot_list()[0])
    real_advance = tl.advance

    def collapsing(n_steps, clock, *args):
        code = real_advance(n_steps, clock, *args)
        clock[tl.CL_DT_RAW] *= 1e-4  # as a badly distorted element would
        return code

    monkeypatch.setattr(tl, "advance", collapsing)
    with pytest.raises(SolverError) as info:
        run_shot(model, e.solver)
    assert info.value.reason == "time_step_collapse"
    assert info.value.t_us is not None and info.value.t_us > 0


def test_a_spec_asking_for_a_vc_filter_gets_vclocal_from_the_filtered_compression():
    """``impact_site.vc_filter_cfc``: the summary's reading and the ``vc_local`` channel come
    from D_local filtered at that class (outputs/vc_local.py); the other channels are
    untouched."""
    from solver.outputs.vc_local import compression_history, compression_rate

    solver = {"t_end_us": 300, "mesh_scale": 2.0}
    raw = simulate(parse_spec(paper_spec(solver=solver)))
    cfc = simulate(parse_spec(paper_spec(solver=solver, impact_site={"vc_filter_cfc": 180})))
    h = cfc.histories[0]
    d = compression_history(h, 180)
    vc = compression_rate(d, h.dt_s) * d / (1e-3 * cfc.summary["vc_local"]["d0_mm"])
    np.testing.assert_allclose(h.channels["vc_local"], vc, rtol=1e-12, atol=1e-15)
    assert cfc.summary["vc_local"]["d_local_filter_cfc"] == 180
    assert raw.summary["vc_local"]["d_local_filter_cfc"] is None
    assert cfc.summary["vc_local"]["reading"]["filter_cfc"] == 180
    assert cfc.summary["vc_local"]["vc_max_m_s"] < raw.summary["vc_local"]["vc_max_m_s"]
    np.testing.assert_array_equal(h.channels["bfd"], raw.histories[0].channels["bfd"])
