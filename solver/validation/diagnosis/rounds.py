"""The rounds of a diagnosis: screen, line search, fit rounds, the leaders' likelihood-ratio
region, mesh checks (``fit``).

Each function reads the solved curves in the state and adds the next round's requests.
"""

from __future__ import annotations

import json

import numpy as np

from ...effects import Effect, catalog
from ..channelset import ChannelSet
from .curves import fine_key, fit_measurement_effect, measurement_curves, whitened_of
from .fit import (
    LINE_FRACTIONS,
    MAX_TRIAL_ROUNDS,
    MIN_STEP,
    PROBE_FRACTION,
    PRUNE_BIC,
    START_RADIUS,
    FitState,
    fd_points,
    jacobian,
    line_point,
    linearised_step,
    off_u,
    parabola_min,
    probe_u,
    region_probes,
    screen_step,
    step_bounds,
    to_params,
    to_u,
    update_radius,
    variance_scale,
)
from .likelihood import BIC_TIE
from .state import BASELINE, MAX_FITS, DiagnosisState, _request, effect_key

LINE_CANDIDATES = 5  # physical candidates searched along their line (best by the screen) [A]


def screen(state: DiagnosisState, measurement: ChannelSet) -> None:
    known = catalog()
    w_base = whitened_of(state, state.curves[BASELINE])
    for name in state.candidates:
        effect = known[name]
        if name in state.screen:
            continue
        params = to_params(effect, probe_u(effect))
        if effect.kind == "measurement":
            curves, _ = measurement_curves(state, effect, params, measurement)
        elif effect_key(name, params) in state.failed:
            state.screen[name] = {
                "no_signal": False,
                "failed": state.failed[effect_key(name, params)],
                "step": 0.0,
                "reduction": 0.0,
                "start": to_params(effect, off_u(effect)),
            }
            continue
        else:
            curves = state.curves[effect_key(name, params)]
        s_w = whitened_of(state, curves) - w_base
        a, reduction = screen_step(w_base, s_w, step_bounds(effect))
        u0 = off_u(effect) + a * (probe_u(effect) - off_u(effect))
        state.screen[name] = {
            "no_signal": bool(np.all(s_w == 0.0)),
            "step": a,
            "reduction": reduction,
            "start": to_params(effect, u0),
        }


def start_fits(state: DiagnosisState, measurement: ChannelSet) -> None:
    known = catalog()
    physical = [
        n
        for n in state.candidates
        if known[n].kind != "measurement" and state.screen[n]["reduction"] > 0.0
    ]
    # physical and reference-model effects both edit the model: both are solved and fitted
    physical.sort(key=lambda n: -state.screen[n]["reduction"])
    for name in physical[: LINE_CANDIDATES + state.max_fits - MAX_FITS]:
        effect = known[name]
        fit = FitState(name=name)
        fit.center, fit.center_key = off_u(effect), BASELINE
        w0 = whitened_of(state, state.curves[BASELINE])
        fit.chi2, fit.w = float(w0 @ w0), w0
        state.fits[name] = fit
        fit.line = _line_fractions(state, name)
        for f in fit.line:
            _request(state, effect_key(name, to_params(effect, line_point(effect, f))))
    for name in state.candidates:
        effect = known[name]
        if effect.kind == "measurement" and state.screen[name]["reduction"] > 0.0:
            state.measurement_fits[name] = fit_measurement_effect(state, effect, measurement)


def _line_fractions(state: DiagnosisState, name: str) -> tuple[float, ...]:
    """The line points to solve: toward the far end of the range, or to the other side of an
    interior default when the screen's step points there."""
    if state.screen[name]["step"] < 0.0:
        return (-PROBE_FRACTION, -2.0 * PROBE_FRACTION)
    return LINE_FRACTIONS


def line_round(state: DiagnosisState) -> None:
    """Pick each leading candidate's start on its probe line (``fit``)."""
    known = catalog()
    for fit in state.fits.values():
        effect = known[fit.name]
        fractions, chi2s = [0.0], [fit.chi2]
        for f in (PROBE_FRACTION, *fit.line):
            key = effect_key(fit.name, to_params(effect, line_point(effect, f)))
            if key in state.failed:  # the model blows up there: no point on the line
                fit.history.append({"failed": key, "reason": state.failed[key]})
                continue
            w = whitened_of(state, state.curves[key])
            fractions.append(f)
            chi2s.append(float(w @ w))
            fit.evaluated.append((line_point(effect, f).tolist(), float(w @ w)))
        fit.solves += len(fit.line)
        fit.history.append({"line": dict(zip(fractions, chi2s, strict=True))})
        fit.trial = line_point(effect, parabola_min(fractions, chi2s))
        fit.predicted = min(chi2s)
    # only the best max_fits (by their line's best solved chi2) go on to the fit rounds; the
    # others are reported from their line's best point (a solved point, not fitted)
    ranked = sorted(state.fits.values(), key=lambda f: f.predicted)
    for fit in ranked[state.max_fits :]:
        effect = known[fit.name]
        best = min(fit.evaluated, key=lambda e: e[1])
        state.screen[fit.name]["line_best"] = {
            "params": to_params(effect, np.asarray(best[0])),
            "chi2": best[1],
        }
        del state.fits[fit.name]
    for fit in ranked[: state.max_fits]:
        _request_trial(state, known[fit.name], fit)


def _key_point(effect: Effect, key: str) -> np.ndarray:
    """The normalised parameters a solve's key was run with (rounded to 6 digits in the spec)."""
    return to_u(effect, json.loads(key.split(":", 1)[1]))


def _trial_keys(effect: Effect, u: np.ndarray) -> list[str]:
    return [effect_key(effect.name, to_params(effect, v)) for v in [u, *fd_points(u)]]


def _request_trial(state: DiagnosisState, effect: Effect, fit: FitState) -> None:
    assert fit.trial is not None
    for key in _trial_keys(effect, fit.trial):
        _request(state, key)


def _stop(fit: FitState) -> None:
    """End a fit, unless its Jacobian is a secant taken away from its centre (the centre moved
    to a better forward-difference neighbour) and trial rounds are left: then the next round
    takes the Jacobian at the centre and the fit goes on from there with a fresh trust radius,
    so that a fit does not stop on a stale linear model [A]. Such a round (k solves, no trial
    point) does not count toward ``MAX_TRIAL_ROUNDS``; it follows a trial round, so there are
    at most as many."""
    if fit.jac_fresh or fit.rounds > MAX_TRIAL_ROUNDS:
        fit.done, fit.trial = True, None
        return
    fit.refresh, fit.trial, fit.radius = True, fit.center, START_RADIUS
    fit.history.append({"refresh": "the Jacobian at the centre"})


def _refreshed(fit: FitState, points, keys, ws) -> None:
    """A round that took the Jacobian at the centre (``points[0]``); a better neighbour still
    becomes the centre (the next trial round's secant is then taken about it)."""
    fit.jac = jacobian(ws[0], points[0], list(zip(points[1:], ws[1:], strict=True)))
    chi2s = [float(w @ w) for w in ws]
    b = int(np.argmin(chi2s))
    fit.jac_fresh = True  # even if a neighbour became the centre: refreshes do not chain
    fit.center, fit.center_key, fit.chi2, fit.w = points[b], keys[b], chi2s[b], ws[b]
    fit.refresh = False


def _failed_trial(state: DiagnosisState, fit: FitState, keys: list[str]) -> None:
    """A trial (or a neighbour of it) whose solve failed: a rejected step. The trust radius
    shrinks to a quarter of the step, as for a step that made chi2 worse; a failed refresh
    (the Jacobian at the centre) ends the fit on the Jacobian it has."""
    bad = [k for k in keys if k in state.failed]
    fit.history.append({"failed": bad, "reason": state.failed[bad[0]]})
    fit.solves += sum(1 for k in keys if k in state.failed or k in state.curves)
    if fit.refresh:
        fit.refresh, fit.jac_fresh = False, True
        _stop(fit)
        return
    assert fit.trial is not None and fit.center is not None
    fit.rounds += 1
    step = float(np.max(np.abs(fit.trial - fit.center)))
    fit.radius = 0.25 * step
    if fit.radius < MIN_STEP or fit.rounds > MAX_TRIAL_ROUNDS:
        _stop(fit)


def fit_round(state: DiagnosisState) -> None:
    known = catalog()
    for fit in state.fits.values():
        if fit.done or fit.trial is None:
            continue
        effect = known[fit.name]
        keys = _trial_keys(effect, fit.trial)
        if any(k in state.failed for k in keys):
            _failed_trial(state, fit, keys)
            continue
        # parameters are rounded to 6 digits in the spec: use the values actually run
        points = [_key_point(effect, k) for k in keys]
        ws = [whitened_of(state, state.curves[k]) for k in keys]
        chi2 = float(ws[0] @ ws[0])
        fit.evaluated.extend((p.tolist(), float(w @ w)) for p, w in zip(points, ws, strict=True))
        fit.solves += len(keys) - (1 if fit.refresh else 0)
        if fit.refresh:
            _refreshed(fit, points, keys, ws)
            continue
        fit.rounds += 1
        fit.history.append({"params": to_params(effect, points[0]), "chi2": chi2})
        step = float(np.max(np.abs(points[0] - fit.center)))
        actual, predicted = fit.chi2 - chi2, fit.chi2 - fit.predicted
        if fit.jac is not None:
            fit.radius = update_radius(fit.radius, step, actual, predicted)
        if chi2 < fit.chi2:
            first = fit.jac is None
            jac = jacobian(ws[0], points[0], list(zip(points[1:], ws[1:], strict=True)))
            # the forward difference is a secant: it holds at either end, so the best of the
            # trial and its neighbours becomes the centre
            chi2s = [float(w @ w) for w in ws]
            b = int(np.argmin(chi2s))
            fit.center, fit.center_key, fit.chi2, fit.w = points[b], keys[b], chi2s[b], ws[b]
            fit.jac, fit.jac_fresh = jac, b == 0
            converged = not first and (step < MIN_STEP or actual < 1e-3 * chi2)
        else:
            converged = fit.radius < MIN_STEP
            chi2s = [float(w @ w) for w in ws]
            b = int(np.argmin(chi2s))
            if chi2s[b] < fit.chi2:
                # the trial is worse but one of its neighbours beats the centre: that solved
                # point becomes the centre (a fit must not report a point worse than one it has
                # solved); the trial's secant is the linear model there, not taken at it
                fit.jac = jacobian(ws[0], points[0], list(zip(points[1:], ws[1:], strict=True)))
                fit.center, fit.center_key, fit.chi2, fit.w = points[b], keys[b], chi2s[b], ws[b]
                fit.jac_fresh, converged = False, False
                fit.history.append({"centre": "a neighbour of the rejected trial"})
        if converged or fit.rounds > MAX_TRIAL_ROUNDS:
            _stop(fit)
    leader = min((f.chi2 for f in state.fits.values()), default=np.inf)
    for fit in state.fits.values():
        if fit.done or fit.trial is None:
            continue
        if fit.chi2 - leader > PRUNE_BIC:
            fit.done, fit.trial = True, None
            fit.history.append({"stopped": "far behind the leading candidate"})
            continue
        effect = known[fit.name]
        if fit.refresh:
            _request_trial(state, effect, fit)
            continue
        assert fit.center is not None and fit.w is not None and fit.trial is not None
        if fit.jac is None:  # still at off without a Jacobian: shorten the screen's step
            trial = fit.center + 0.25 * (fit.trial - fit.center)
            fit.predicted = 0.0
        else:
            trial = linearised_step(fit.w, fit.jac, fit.center, fit.radius)
            fit.predicted = float(np.sum((fit.w + fit.jac @ (trial - fit.center)) ** 2))
        if np.max(np.abs(trial - fit.center)) < MIN_STEP:
            _stop(fit)
            if fit.refresh:
                _request_trial(state, effect, fit)
            continue
        fit.trial = trial
        _request_trial(state, effect, fit)
    if all(f.done for f in state.fits.values()):
        request_region(state)


def _leaders(state: DiagnosisState) -> list[str]:
    """The best fitted physical candidate and those within the tie margin of it (at most 2)."""
    known = catalog()
    assert state._errors is not None
    n_total = state.n_whitened

    def score(f: FitState) -> float:
        return f.chi2 + len(known[f.name].params) * np.log(n_total)

    fitted = sorted((f for f in state.fits.values() if f.jac is not None), key=score)
    if not fitted:
        return []
    best = score(fitted[0])
    return [f.name for f in fitted[:2] if score(f) - best < BIC_TIE]


def request_mesh_checks(state: DiagnosisState) -> None:
    """One solve at half the element size at each leader's fitted point (its own mesh error,
    and with the baseline's pair the finer mesh's secant for the parameters' mesh shift:
    ``mesh_bias.fine_gauss_newton_shift``)."""
    if not state.mesh_error or state.stage == "mesh_check":
        return
    state.stage = "mesh_check"
    for name in _leaders(state):
        key = state.fits[name].center_key
        if key is not None:
            _request(state, fine_key(key))


def _s2(state: DiagnosisState, fit: FitState) -> float:
    """The covariance scale ``fit.uncertainty`` will take for this fit."""
    assert state._errors is not None
    n_total = state.n_whitened
    return variance_scale(fit.chi2, n_total, len(catalog()[fit.name].params))


def request_region(state: DiagnosisState) -> None:
    """Solve the leaders' likelihood-ratio region probes (``fit.region_probes``);
    with none left to solve, read them at once and go on to the mesh checks."""
    if state.stage == "region":
        return
    known = catalog()
    for name in _leaders(state):
        fit = state.fits[name]
        assert fit.center is not None and fit.jac is not None
        effect = known[name]
        probes = region_probes(fit.center, fit.jac, _s2(state, fit))
        _, _, vt = np.linalg.svd(fit.jac, full_matrices=False)
        for p in probes:
            p["key"] = effect_key(name, to_params(effect, np.asarray(p["u"])))
            p["solved_before"] = p["key"] in state.curves
            _request(state, p["key"])
        fit.region = {
            "center": fit.center.tolist(),
            "chi2_center": fit.chi2,
            "vt": vt.tolist(),
            "probes": probes,
        }
    state.stage = "region"
    if not state.requests:  # every probe solved (or failed) already
        region_round(state)


def region_round(state: DiagnosisState) -> None:
    """Read the region probes' chi2; a probe better than the fit's centre becomes the centre
    (a point solved and better is the fit's answer), then the mesh checks."""
    known = catalog()
    for fit in state.fits.values():
        if fit.region is None or "solved" in fit.region:
            continue
        effect = known[fit.name]
        for p in fit.region["probes"]:
            if p["key"] in state.failed:  # the model blows up there: outside the region
                p["chi2"] = float("inf")
                p["failed"] = state.failed[p["key"]]
                continue
            w = whitened_of(state, state.curves[p["key"]])
            p["chi2"] = float(w @ w)
            point = _key_point(effect, p["key"])
            fit.evaluated.append((point.tolist(), p["chi2"]))
            fit.solves += 0 if p["solved_before"] else 1
            if p["chi2"] < fit.chi2:
                fit.center, fit.center_key, fit.chi2, fit.w = point, p["key"], p["chi2"], w
                fit.history.append({"centre": "a likelihood-ratio region probe"})
        fit.region["solved"] = True
    request_mesh_checks(state)
