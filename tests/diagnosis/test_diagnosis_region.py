"""The fit's likelihood-ratio region and its centre (``diagnosis_fit``, ``diagnosis_rounds``).

Verification against closed forms: on an exactly linear model (quadratic chi2) the region
measured by probes along the principal directions has the semi-axes ``Z s / sv_i`` and its
bounding box is the linear interval ``Z s sqrt((J^T J)^-1_jj)``; on a rough chi2 the region is
the hull of the points inside; a rejected trial's better neighbour becomes the fit's centre.
"""

from __future__ import annotations

import numpy as np
import pytest

from solver.effects import catalog
from solver.validation.diagnosis.fit import (
    FD_STEP,
    REGION_MULTIPLES,
    Z_INTERVAL,
    FitState,
    box_exit,
    chi2_roughness,
    off_u,
    region_bounds,
    region_edges,
    region_probes,
    to_params,
    uncertainty,
)
from solver.validation.diagnosis.likelihood import ChannelErrorModel
from solver.validation.diagnosis.rounds import fit_round, region_round
from solver.validation.diagnosis.state import DiagnosisState, effect_key

# a correlated two-parameter linear model: w(u) = J (u - u_star), chi2 = |w|^2 + CHI2_MIN
JAC = np.array([[40.0, 10.0], [5.0, 25.0], [12.0, -6.0]])
U_STAR = np.array([0.45, 0.55])
CHI2_MIN = 30.0


def quadratic_chi2(u) -> float:
    w = JAC @ (np.asarray(u) - U_STAR)
    return float(CHI2_MIN + w @ w)


def solved(probes, chi2_of):
    return [{**p, "chi2": chi2_of(p["u"])} for p in probes]


def test_box_exit_stops_at_the_range():
    assert box_exit(np.array([0.2, 0.5]), np.array([1.0, 0.0])) == pytest.approx(0.8)
    assert box_exit(np.array([0.2, 0.5]), np.array([-0.6, 0.8])) == pytest.approx(0.2 / 0.6)
    assert box_exit(np.array([1.0]), np.array([1.0])) == 0.0


def test_region_of_a_linear_model_is_the_linear_interval():
    s2 = 1.7
    probes = solved(region_probes(U_STAR, JAC, s2), quadratic_chi2)
    _, sv, vt = np.linalg.svd(JAC, full_matrices=False)
    t_lin = Z_INTERVAL * np.sqrt(s2) / sv
    # both directions, both sides, every multiple that stays inside the range
    assert {(p["direction"], p["sign"]) for p in probes} == {
        (i, s) for i in (0, 1) for s in (-1, 1)
    }
    assert max(p["t"] for p in probes if p["direction"] == 0) == pytest.approx(
        REGION_MULTIPLES[-1] * t_lin[0]
    )
    threshold = CHI2_MIN + Z_INTERVAL**2 * s2
    edges = region_edges(probes, 2, CHI2_MIN, threshold)
    assert edges == pytest.approx(np.column_stack([t_lin, t_lin]), rel=1e-9)
    lo, hi = region_bounds(U_STAR, vt, edges)
    half = Z_INTERVAL * np.sqrt(s2 * np.diag(np.linalg.inv(JAC.T @ JAC)))
    assert hi - U_STAR == pytest.approx(half, rel=1e-9)
    assert U_STAR - lo == pytest.approx(half, rel=1e-9)
    # and uncertainty() on the same data gives that interval (no widening, no shift)
    effect = catalog()["edge_support"]  # two parameters
    n = 10_000  # s^2 = max(1, chi2/(n - k)) = 1
    unc = uncertainty(
        effect,
        U_STAR,
        JAC,
        CHI2_MIN,
        n,
        region={"center": U_STAR.tolist(), "vt": vt.tolist(), "chi2_center": CHI2_MIN,
                "probes": solved(region_probes(U_STAR, JAC, 1.0), quadratic_chi2)},
    )  # fmt: skip
    names = [p.name for p in effect.params]
    half1 = Z_INTERVAL * np.sqrt(np.diag(np.linalg.inv(JAC.T @ JAC)))
    for j, name in enumerate(names):
        lo_j, hi_j = unc["intervals"][name]
        span = effect.params[j].max - effect.params[j].min
        assert (hi_j - lo_j) / span == pytest.approx(2 * half1[j], rel=1e-6)


def test_region_is_the_hull_where_chi2_is_rough():
    """A bump above the threshold next to the centre does not cut the region: points farther
    out that are inside still belong to it, and the edge is interpolated beyond them."""
    jac = np.array([[40.0]])
    u0 = np.array([0.5])
    t_lin = Z_INTERVAL / 40.0  # 0.075: 4 t_lin stays inside the range

    def rough(u):
        t = float(u[0] - u0[0])
        bump = 12.0 if abs(abs(t) - t_lin) < 1e-9 else 0.0  # over the threshold at t_lin only
        return CHI2_MIN + (40.0 * t / 3.0) ** 2 + bump  # chi2 + m^2 at m t_lin: flatter

    probes = solved(region_probes(u0, jac, 1.0), rough)
    edges = region_edges(probes, 1, CHI2_MIN, CHI2_MIN + Z_INTERVAL**2)
    # chi2 - CHI2_MIN at 1, 2, 4 t_lin: 13 (out), 4 (in), 16 (out); the threshold is 9 above,
    # so the edge is interpolated between 2 and 4 t_lin: (2 + 2 * 5/12) t_lin
    assert edges[0, 1] == pytest.approx((2.0 + 2.0 * 5.0 / 12.0) * t_lin, rel=1e-9)
    assert edges[0, 0] == pytest.approx((2.0 + 2.0 * 5.0 / 12.0) * t_lin, rel=1e-9)
    # the secant's own interval would be t_lin: the measured region is wider
    assert edges[0, 1] > 2.5 * t_lin
    # uncertainty() raises the bound by Z sqrt(2) times the line's measured roughness
    effect = catalog()["curvature_mismatch"]  # one parameter
    region = {"center": u0.tolist(), "vt": [[1.0]], "chi2_center": CHI2_MIN, "probes": probes}
    unc = uncertainty(effect, u0, jac, CHI2_MIN, 10_000, region=region)
    rough_chi2 = chi2_roughness(probes, 1, CHI2_MIN)
    assert rough_chi2 > 1.0 and unc["chi2_roughness"] == pytest.approx(rough_chi2)
    bound = CHI2_MIN + Z_INTERVAL**2 + Z_INTERVAL * np.sqrt(2.0) * rough_chi2
    assert unc["region_semi_axes"] == pytest.approx(region_edges(probes, 1, CHI2_MIN, bound))
    assert unc["region_semi_axes"][0, 1] > edges[0, 1]


def test_chi2_roughness_counts_bumps_not_the_quadratic():
    """Along each line the smooth part of chi2 is a quadratic in the distance: an exactly
    quadratic chi2 has no roughness, and bumps orthogonal to (1, t, t^2) over a line's points
    (and zero at the shared centre) are exactly the least-squares residual, so the roughness
    is their RMS over n - 3 degrees of freedom per line, pooled over the lines."""
    u0, jac = np.array([0.45, 0.55]), JAC[:2]
    probes = solved(region_probes(u0, jac, 1.0), quadratic_chi2)
    chi2_0 = quadratic_chi2(u0)
    assert chi2_roughness(probes, 2, chi2_0) == pytest.approx(0.0, abs=1e-9)
    rng = np.random.default_rng(3)
    ss, dof = 0.0, 0
    for i in range(2):
        line = [p for p in probes if p["direction"] == i]
        t = np.array([0.0] + [p["sign"] * p["t"] for p in line])
        centre = np.zeros_like(t)
        centre[0] = 1.0
        basis, _ = np.linalg.qr(np.vstack([np.ones_like(t), t, t * t, centre]).T)
        bumps = rng.normal(0.0, 4.0, t.size)
        bumps -= basis @ (basis.T @ bumps)  # nothing a quadratic takes up; 0 at the centre
        for p, b in zip(line, bumps[1:], strict=True):
            p["chi2"] += b
        ss += float(np.sum(bumps**2))
        dof += t.size - 3
    assert dof > 0 and ss > 1.0
    assert chi2_roughness(probes, 2, chi2_0) == pytest.approx(np.sqrt(ss / dof), rel=1e-9)
    # a probe that failed (chi2 inf) is left out of its line
    probes[0]["chi2"] = float("inf")
    assert np.isfinite(chi2_roughness(probes, 2, chi2_0))


def _one_channel_state(curves: dict[str, float]) -> DiagnosisState:
    state = DiagnosisState(spec={}, channels=["x"], candidates=[])
    state._errors = {"x": ChannelErrorModel("x", 1.0, 0.0, np.eye(1))}
    state._test = {"x": np.zeros(1)}
    state.curves = {k: {"x": np.array([v])} for k, v in curves.items()}
    return state


def test_a_rejected_trials_better_neighbour_becomes_the_centre(monkeypatch):
    effect = catalog()["curvature_mismatch"]  # one parameter
    centre, trial = np.array([0.6]), np.array([0.3])
    key = lambda u: effect_key(effect.name, to_params(effect, u))  # noqa: E731
    # chi2 = value^2: centre 4, trial 9 (rejected), its neighbour 1 (better than the centre)
    state = _one_channel_state({key(centre): 2.0, key(trial): 3.0, key(trial + FD_STEP): 1.0})
    requested: list[str] = []
    monkeypatch.setattr(
        "solver.validation.diagnosis.rounds._request", lambda s, k: requested.append(k)
    )
    fit = FitState(name=effect.name, center=centre, center_key=key(centre), chi2=4.0,
                   jac=np.array([[10.0]]), w=np.array([2.0]), trial=trial, predicted=0.5,
                   rounds=1, jac_fresh=True)  # fmt: skip
    state.fits = {effect.name: fit}
    fit_round(state)
    assert fit.center == pytest.approx(trial + FD_STEP)
    assert fit.chi2 == pytest.approx(1.0)
    assert fit.center_key == key(trial + FD_STEP)
    assert not fit.done and not fit.jac_fresh  # goes on; its Jacobian is the trial's secant
    assert fit.jac == pytest.approx(np.array([[(1.0 - 3.0) / FD_STEP]]))
    assert requested  # the next trial is asked for


def test_a_failed_region_probe_is_outside_the_region(monkeypatch):
    """A probe whose solve blew up (in ``state.failed``) counts as outside: chi2 inf, the reason
    kept on the probe, and the region's edge on that side stops at the last probe inside it
    (no interpolation toward a point the model could not solve); the other side is untouched.
    chi2 - min = m^2 at m t_lin (as in the rough test): inside at 1 and 2 t_lin, out at 4."""
    effect = catalog()["curvature_mismatch"]  # one parameter
    u0, jac = np.array([0.5]), np.array([[40.0]])
    t_lin = Z_INTERVAL / 40.0
    key = lambda u: effect_key(effect.name, to_params(effect, u))  # noqa: E731
    probes = region_probes(u0, jac, 1.0)
    for p in probes:
        p["key"], p["solved_before"] = key(np.asarray(p["u"])), False
    far_plus = max((p for p in probes if p["sign"] > 0), key=lambda p: p["t"])
    assert far_plus["t"] == pytest.approx(REGION_MULTIPLES[-1] * t_lin)
    curves = {
        p["key"]: float(np.sqrt(CHI2_MIN + (40.0 * p["t"] / 3.0) ** 2))
        for p in probes
        if p is not far_plus
    }
    state = _one_channel_state({key(u0): float(np.sqrt(CHI2_MIN)), **curves})
    why = "inverted_element: tissue element 1 (muscle) failed at 9 us"
    state.failed = {far_plus["key"]: why}
    monkeypatch.setattr("solver.validation.diagnosis.rounds.request_mesh_checks", lambda s: None)
    fit = FitState(name=effect.name, center=u0, center_key=key(u0), chi2=CHI2_MIN, jac=jac,
                   w=np.array([np.sqrt(CHI2_MIN)]), rounds=3, jac_fresh=True)  # fmt: skip
    fit.region = {"center": u0.tolist(), "chi2_center": CHI2_MIN, "vt": [[1.0]], "probes": probes}
    state.fits = {effect.name: fit}
    region_round(state)
    assert far_plus["chi2"] == float("inf") and far_plus["failed"] == why
    assert all(np.isfinite(p["chi2"]) for p in probes if p is not far_plus)
    assert fit.center == pytest.approx(u0)  # no probe is better than the centre
    edges = region_edges(probes, 1, CHI2_MIN, CHI2_MIN + Z_INTERVAL**2)
    assert edges[0, 1] == pytest.approx(2.0 * t_lin, rel=1e-9)  # stops at the last inside
    assert edges[0, 0] == pytest.approx((2.0 + 2.0 * 5.0 / 12.0) * t_lin, rel=1e-9)


def _two_mesh_state(effect, center, w_coarse, w_fine) -> DiagnosisState:
    """A fit at ``center`` with linear whitened residuals on both meshes (test = 0)."""
    from solver.validation.diagnosis.curves import fine_key
    from solver.validation.diagnosis.state import BASELINE, BASELINE_FINE

    key = effect_key(effect.name, to_params(effect, center))
    off = off_u(effect)
    state = DiagnosisState(spec={}, channels=["x"], candidates=[])
    state._errors = {"x": ChannelErrorModel("x", 1.0, 0.0, np.eye(3))}
    state._test = {"x": np.zeros(3)}
    state.curves = {
        key: {"x": w_coarse(center)},
        fine_key(key): {"x": w_fine(center)},
        BASELINE: {"x": w_coarse(off)},
        BASELINE_FINE: {"x": w_fine(off)},
    }
    return state, key


@pytest.mark.parametrize("effect_name", ["curvature_mismatch", "edge_support"])
def test_mesh_shift_is_the_difference_of_gauss_newton_steps_on_the_two_meshes(effect_name):
    """Linear models on the two meshes, ``w_c = J_c (u - a)`` and ``w_f = J_f (u - b)``, the fit
    at a. With one parameter the secant from off is each mesh's exact slope, whatever it is
    (J_f three times flatter than J_c, as measured on curvature_mismatch); with two, Broyden's
    update recovers a J_f that differs from J_c along the secant only. Either way the coarse
    step is 0 and the fine one b - a, so the shift is SHIFT_INFLATION (b - a)."""
    from solver.validation.diagnosis.likelihood import SHIFT_INFLATION
    from solver.validation.diagnosis.mesh_bias import fine_gauss_newton_shift

    effect = catalog()[effect_name]
    k = len(effect.params)
    a = np.array([0.45, 0.3])[:k]
    b = np.array([0.6, 0.26])[:k]
    j_c = JAC[:, :k]
    du = a - off_u(effect)
    j_f = j_c / 3.0 if k == 1 else j_c + np.outer(np.array([1.0, -2.0, 0.5]), du)
    state, key = _two_mesh_state(effect, a, lambda u: j_c @ (u - a), lambda u: j_f @ (u - b))
    state.fits = {effect.name: FitState(name=effect.name, center=a, center_key=key, jac=j_c)}
    shift = fine_gauss_newton_shift(state, effect.name)
    assert shift == pytest.approx(SHIFT_INFLATION * (b - a), abs=1e-9)
    # without the fitted point's finer run there is no such estimate (the report falls back
    # to the mesh difference alone)
    del state.curves[next(k_ for k_ in state.curves if k_.endswith("@mesh/2") and k_ != key)]
    assert fine_gauss_newton_shift(state, effect.name) is None


def test_a_fit_at_a_bound_is_pinned_only_when_its_interval_leaves_the_far_end():
    """edge_support (off: stiffness 0 at the lower bound, damping 0.1): a damping ratio fitted
    at its upper bound is pinned when its interval stays away from 0, and not when the
    interval reaches 0 (the data leave it free); an unidentifiable pair is never pinned."""
    from solver.validation.diagnosis.fit import to_u
    from solver.validation.diagnosis.report import _pinned

    effect = catalog()["edge_support"]
    (s_lo, s_hi), (d_lo, d_hi) = ((p.min, p.max) for p in effect.params)
    u = to_u(effect, {"stiffness_mn_m2": 450.0, "damping_ratio": 0.995 * d_hi})
    ident = {"separately": True}
    free = {"stiffness_mn_m2": [100.0, s_hi], "damping_ratio": [d_lo, d_hi]}
    bounded = {"stiffness_mn_m2": [100.0, s_hi], "damping_ratio": [0.6 * d_hi, d_hi]}
    assert not _pinned(effect, u, ident, free)
    assert _pinned(effect, u, ident, bounded)
    assert not _pinned(effect, u, {"separately": False}, bounded)
    inside = to_u(effect, {"stiffness_mn_m2": 450.0, "damping_ratio": 0.5 * d_hi})
    assert not _pinned(effect, inside, ident, bounded)
