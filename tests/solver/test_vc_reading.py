"""The solver's own D_local samples and the VClocal reading in the result (PHYSICS.md 4).

On a short coarse thorax: with region radius 0 and the sampler on the output grid, the samples
are the axis pair's history exactly (both interpolate the same step values at the same
times); the default reading samples every 10 us from the phase; ``/vc_local/reading`` and the
risk's reading say how; ``solver.convergence_check`` adds ``/convergence``.
"""

from __future__ import annotations

import numpy as np
import pytest
from solver_cases import paper_spec

from solver import parse_spec, simulate
from solver.model import build_shot, run_shot
from solver.outputs.convergence import CONVERGENCE_TOLERANCES
from solver.spec import expand

FAST = {"t_end_us": 200, "mesh_scale": 2.0, "output_interval_us": 10.0}


def _raw(site: dict, solver: dict | None = None):
    spec = parse_spec(paper_spec(solver={**FAST, **(solver or {})}, impact_site=site))
    expanded = expand(spec)
    model = build_shot(expanded, expanded.shot_list()[0])
    return model, run_shot(model, expanded.solver)


def test_axis_reading_on_the_output_grid_is_the_axis_pair_history():
    model, raw = _raw({"vc_region_radius_mm": 0.0, "vc_sample_us": 10.0,
                       "vc_sample_phase_us": 0.0})  # fmt: skip
    names = [p[0] for p in model.probes]
    out = raw["out"]
    d_axis = out[:, names.index("muscle.outer.disp")] - out[:, names.index("muscle.inner.disp")]
    v = raw["vc_samples"]
    np.testing.assert_allclose(v["t_s"], 1e-5 * np.arange(21), rtol=0, atol=1e-15)
    np.testing.assert_allclose(v["outer_m"] - v["inner_m"], d_axis, rtol=0, atol=1e-15)
    assert np.ptp(d_axis) > 1e-4  # the layer really compressed


def test_default_reading_samples_every_10_us_from_the_phase_over_the_region():
    model, raw = _raw({"vc_sample_phase_us": 2.0}, {"output_interval_us": 1.0})
    v = raw["vc_samples"]
    np.testing.assert_allclose(v["t_s"], 2e-6 + 1e-5 * np.arange(20), rtol=0, atol=1e-15)
    outer_nodes, outer_w = model.vc_node_sets[0]
    assert outer_nodes.size > 1 and outer_w.sum() == pytest.approx(1.0)
    assert model.tx0[outer_nodes, 0].max() >= 10e-3 - 1e-9  # the set spans r <= 10 mm
    # the bulge is deepest on the axis: the region's mean moves less than the axis node
    names = [p[0] for p in model.probes]
    t_out = 1e-6 * np.arange(raw["out"].shape[0])
    axis = np.interp(v["t_s"], t_out, raw["out"][:, names.index("muscle.outer.disp")])
    assert 0.0 < v["outer_m"].max() < axis.max()


def test_result_says_how_vclocal_was_read_and_keeps_the_raw_axis_maximum():
    result = simulate(parse_spec(paper_spec(solver=FAST, impact_site={"vc_sample_phase_us": 2})))
    vc = result.summary["vc_local"]
    assert vc["reading"] == {"region_radius_mm": 10.0, "sample_us": 10.0,
                             "sample_phase_us": 2.0, "filter_cfc": None}  # fmt: skip
    assert vc["risk"]["reading"] == vc["reading"]
    assert vc["raw_axis_vc_max_m_s"] is not None and vc["raw_axis_vc_max_m_s"] > 0.0
    assert vc["raw_axis_vc_max_m_s"] != vc["vc_max_m_s"]
    assert (vc["time_of_vc_max_us"] - 2.0) % 10.0 == pytest.approx(0.0, abs=1e-6)


def test_convergence_check_reports_each_quantity_against_its_tolerance():
    result = simulate(parse_spec(paper_spec(solver={**FAST, "convergence_check": True})))
    conv = result.summary["convergence"]
    assert conv["mesh_scale"] == 2.0 and conv["mesh_scale_fine"] == 1.0
    for name, tol in CONVERGENCE_TOLERANCES.items():
        item = conv[name]
        rel = abs(item["coarse"] - item["fine"]) / abs(item["fine"])
        assert item["relative_difference"] == pytest.approx(rel, rel=1e-12)
        assert item["tolerance"] == tol and item["within"] == (rel <= tol)
    assert conv["converged"] == all(conv[name]["within"] for name in CONVERGENCE_TOLERANCES)
    assert result.summary["bfd"]["peak_mm"] == conv["bfd_peak"]["coarse"]
