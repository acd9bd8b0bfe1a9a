"""The diagnosis's parts: error model, probe and line rules, state round trip (fast cases)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import linalg

from solver import simulate
from solver.effects import catalog
from solver.spec import parse_spec, with_effects
from solver.validation.diagnose import (
    DiagnosisState,
    advance_diagnosis,
    diagnose,
    finish_diagnosis,
    plan_diagnosis,
)
from solver.validation.diagnosis_fit import parabola_min, probe_u, step_bounds, to_params
from solver.validation.diagnosis_likelihood import (
    FLOOR_FRACTION,
    cfc_noise_autocorrelation,
    channel_error_model,
    decimation_step,
)
from solver.validation.diagnosis_synthetic import synthetic_measurement
from solver.validation.filters import cfc_filter

FAST = {"t_end_us": 400.0, "output_interval_us": 1.0, "mesh_scale": 2.0}


def fast_spec(effects=None):
    with open("examples/paper_b1.json") as fh:
        data = json.load(fh)
    data["solver"].update(FAST)
    spec = parse_spec(data)
    return with_effects(spec, effects) if effects else spec


def test_whitened_cfc_noise_matches_its_error_model():
    """Filtered white noise whitened by its own model: the mean chi2/n over 40 records of
    1601 samples equals its expectation ``mean(lambda/(lambda + floor))`` over the eigenvalues of
    the noise covariance (the floor adds 1 % white variance, so directions the filter has
    emptied count less: an effective sample size) within 15 % (the directions near the floor
    are sensitive to the far tail of the autocorrelation; measured: 8 % high)."""
    rng = np.random.default_rng(3)
    dt, n, cfc = 1e-6, 1601, 3000.0
    sigma = float(np.std(cfc_filter(rng.standard_normal(200_000), dt, cfc)))
    em = channel_error_model("p", n, dt, sigma, cfc, None)
    step = decimation_step(cfc, dt)
    acf = sigma**2 * cfc_noise_autocorrelation(cfc, dt, n)[::step][: em.n]
    lam = np.linalg.eigvalsh(linalg.toeplitz(acf))
    expected = float(np.mean(lam / (lam + FLOOR_FRACTION * sigma**2)))
    ratios = []
    for _ in range(40):
        x = cfc_filter(rng.standard_normal(n + 4000), dt, cfc)[2000 : 2000 + n]
        ratios.append(float(np.sum(em.whiten(x) ** 2)) / em.n)
    assert np.mean(ratios) == pytest.approx(expected, rel=0.15)
    assert step == 24  # Nyquist at 4 x the -3 dB frequency (5.0 kHz at 1 MHz)


def test_probe_moves_strengths_a_quarter_and_keeps_shapes():
    pad = catalog()["trauma_pad"]
    assert to_params(pad, probe_u(pad)) == {"thickness_mm": 2.5, "modulus_mpa": 1.0}
    radius = catalog()["curvature_mismatch"]
    assert to_params(radius, probe_u(radius)) == {"chest_radius_mm": 350.0}
    assert step_bounds(pad) == (0.0, 4.0)


def test_parabola_through_the_best_point_and_neighbours():
    f = [0.0, 0.25, 0.5, 1.0]
    c = [(x - 0.4) ** 2 for x in f]
    assert parabola_min(f, c) == pytest.approx(0.4, abs=1e-9)
    assert parabola_min(f, [4.0, 3.0, 2.0, 1.0]) == 1.0


def test_state_survives_json_between_rounds_and_measurement_effects_need_no_solves():
    truth = simulate(fast_spec([("sensor_interface", {"gain": 0.8, "lag_us": 10.0})]))
    measurement = synthetic_measurement(truth.histories[0], seed=2)
    kwargs = {"candidates": ["sensor_interface", "armor_body_gap"], "mesh_error": False}
    direct = diagnose(fast_spec(), measurement, **kwargs)
    state = plan_diagnosis(fast_spec(), measurement, **kwargs)
    while not state.done:
        results = {r.key: simulate(r.spec) for r in state.requests}
        state = DiagnosisState.from_json(json.loads(json.dumps(state.to_json())))
        advance_diagnosis(state, results, measurement)
    report = finish_diagnosis(state)
    assert report["ranking"] == direct["ranking"]
    assert report["ranking"][0]["effect"] == "sensor_interface"
    sensor = report["ranking"][0]
    assert sensor["solves"] == 0
    assert sensor["error_reduction_pct"]["bfd"] == 0.0
    assert sensor["param_intervals"]["gain"][0] <= 0.8 <= sensor["param_intervals"]["gain"][1]
