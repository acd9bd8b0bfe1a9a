"""The diagnosis's parts: error model, probe and line rules, state round trip (fast cases)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import linalg

from solver import simulate
from solver.effects import catalog
from solver.signal.filters import cfc_filter
from solver.spec import parse_spec, with_effects
from solver.validation.diagnosis.diagnose import (
    DiagnosisState,
    advance_diagnosis,
    diagnose,
    finish_diagnosis,
    plan_diagnosis,
)
from solver.validation.diagnosis.fit import parabola_min, probe_u, step_bounds, to_params
from solver.validation.diagnosis.likelihood import (
    FLOOR_FRACTION,
    cfc_noise_autocorrelation,
    channel_error_model,
    decimation_step,
)
from solver.validation.diagnosis.synthetic import synthetic_measurement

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


def test_a_solve_that_blows_up_is_a_bad_point_not_a_failed_diagnosis():
    """Solves whose model blows up (``SolverError``) are answered as failed: the diagnosis goes
    on without them and names them in ``failed_solves``. Here every gap above 5 mm "blows
    up": the line's far points (10 and 20 mm) and a fit trial's forward-difference neighbour
    (6 mm); the effect is still fitted and its interval holds the hidden gap. (A region probe
    that blows up: ``test_diagnosis_region.test_a_failed_region_probe_is_outside_the_region``;
    which of the region's probes pass 5 mm here depends on the solver's path.) A candidate
    whose probe blows up is reported as such; a baseline that blows up is a clear error."""
    from solver.errors import SolverError
    from solver.validation.errors import ComparisonError

    hidden = {"gap_mm": 4.0}
    truth = simulate(fast_spec([("armor_body_gap", hidden)]))
    measurement = synthetic_measurement(truth.histories[0], seed=3)

    def blowing_up_above(limit_mm):
        def solve(spec):
            gaps = [e.params["gap_mm"] for e in spec.effects if e.name == "armor_body_gap"]
            if gaps and gaps[0] > limit_mm:
                raise SolverError("inverted_element", "tissue element 1 (muscle) failed", t_us=9.0)
            return simulate(spec).histories[0]

        return solve

    kwargs = {"candidates": ["armor_body_gap"], "mesh_error": False}
    report = diagnose(fast_spec(), measurement, **kwargs, solve=blowing_up_above(5.0))
    failed = {f["solve"]: f["reason"] for f in report["failed_solves"]}
    gaps = sorted(json.loads(k.split(":", 1)[1])["gap_mm"] for k in failed)
    assert all(g > 5.0 for g in gaps) and {6.0, 10.0, 20.0} <= set(gaps), gaps  # trial, line
    assert all(r.startswith("inverted_element: tissue element 1") for r in failed.values())
    top = report["ranking"][0]
    assert top["effect"] == "armor_body_gap" and report["significant"]
    lo, hi = top["param_intervals"]["gap_mm"]
    assert lo <= hidden["gap_mm"] <= hi <= 5.0 + 1e-9, (lo, hi)

    # the probe itself blows up: no screen, no fit, and the report says why
    report = diagnose(fast_spec(), measurement, **kwargs, solve=blowing_up_above(4.5))
    entry = report["ranking"][0]
    assert not entry["fitted"] and "its probe solve failed" in entry["note"]
    assert not report["significant"]

    def broken_baseline(spec):
        if not spec.effects:
            raise SolverError("inverted_element", "tissue element 1 (muscle) failed", t_us=5.0)
        return simulate(spec).histories[0]

    with pytest.raises(ComparisonError, match="the model fails, nothing to diagnose"):
        diagnose(fast_spec(), measurement, **kwargs, solve=broken_baseline)


@pytest.mark.slow
def test_a_fit_pruned_at_off_is_reported_from_its_best_solved_point():
    """Both candidates fitted; the gap's line points above 5 mm blow up, so its fit is still at
    off when the pad's lead prunes it: it is reported from the best point it solved, with its
    delta BIC, not as "no point better than off"."""
    from solver.errors import SolverError

    truth = simulate(fast_spec([("armor_body_gap", {"gap_mm": 4.0})]))
    measurement = synthetic_measurement(truth.histories[0], seed=3)

    def solve(spec):
        gaps = [e.params["gap_mm"] for e in spec.effects if e.name == "armor_body_gap"]
        if gaps and gaps[0] > 5.0:
            raise SolverError("inverted_element", "tissue element 1 (muscle) failed", t_us=9.0)
        return simulate(spec).histories[0]

    report = diagnose(fast_spec(), measurement, candidates=["armor_body_gap", "trauma_pad"],
                      mesh_error=False, solve=solve)  # fmt: skip
    gap = next(e for e in report["ranking"] if e["effect"] == "armor_body_gap")
    assert not gap["fitted"] and "its fit stopped at the effect off" in gap["note"]
    assert gap["params"] == {"gap_mm": 5.0} and gap["delta_bic"] < -10.0
