"""Which physical effect is missing: the diagnosis of a model against a measurement.

VALIDATION.md 5; the report is API.md's ``diagnosis``. Steps: screen every candidate effect
not in the model by its probe signature, fit the leading ones by bounded least squares on
whitened residuals, score with BIC, report ranking, tie, unexplained residual
(``diagnosis_fit``, ``diagnosis_likelihood``, ``diagnosis_report``).

The solves are planned in rounds, so a service can fan each round out as child jobs:

    state = plan_diagnosis(spec, measurement)          # round 0: baseline, mesh check, probes
    while not state.done:
        results = {r.key: solve(r.spec) for r in state.requests}   # in parallel, anywhere
        advance_diagnosis(state, results, measurement)
    report = finish_diagnosis(state)

``diagnose(spec, measurement)`` does exactly that in process (threads: the kernels release
the GIL). ``state.to_json()`` / ``DiagnosisState.from_json`` carry a state between rounds.
Measurement-chain candidates need no solves (their transform acts on the baseline's channels).
Solves per diagnosis: 1 + 1 (mesh check) + one probe per physical candidate that changes the
model + (1 + k) per fit round for the leading ``max_fits`` physical candidates.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..effects import Effect, catalog
from ..result import Histories, Result
from ..spec import JobSpec, expand, parse_spec, with_effects
from .channelset import ChannelSet
from .compare import prepare_channel
from .diagnosis_fit import (
    MAX_TRIAL_ROUNDS,
    MIN_STEP,
    PRUNE_BIC,
    FitState,
    fd_points,
    jacobian,
    linearised_step,
    off_u,
    probe_u,
    screen_step,
    to_params,
    to_u,
    update_radius,
)
from .diagnosis_likelihood import BIC_TIE, ChannelErrorModel, channel_error_model
from .diagnosis_report import build_report, fit_measurement_effect
from .errors import ComparisonError

BASELINE = "baseline"
BASELINE_FINE = "baseline@mesh/2"
MAX_FITS = 3


@dataclass
class SolveRequest:
    key: str
    spec: JobSpec


@dataclass
class DiagnosisState:
    """Everything between rounds (see module docstring)."""

    spec: dict[str, Any]
    channels: list[str]
    candidates: list[str]
    mesh_error: bool = True
    max_fits: int = MAX_FITS
    stage: str = "screen"
    requests: list[SolveRequest] = field(default_factory=list)
    curves: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    full: dict[str, Histories] = field(default_factory=dict)
    fits: dict[str, FitState] = field(default_factory=dict)
    screen: dict[str, dict[str, Any]] = field(default_factory=dict)
    measurement_fits: dict[str, dict[str, Any]] = field(default_factory=dict)
    solves: int = 0
    rounds: int = 0
    report: dict[str, Any] | None = None
    _errors: dict[str, ChannelErrorModel] | None = None
    _test: dict[str, np.ndarray] | None = None
    _measurement: ChannelSet | None = None

    @property
    def done(self) -> bool:
        return self.stage == "done"

    def to_json(self) -> dict[str, Any]:
        """A JSON-able copy (arrays as lists); the measurement is not included."""
        from .diagnosis_report import state_to_json

        return state_to_json(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> DiagnosisState:
        from .diagnosis_report import state_from_json

        return state_from_json(cls, data)


def effect_key(name: str, params: dict[str, float]) -> str:
    return f"{name}:{json.dumps(params, sort_keys=True)}"


def _spec_for(state: DiagnosisState, key: str) -> JobSpec:
    base = parse_spec(state.spec)
    if key.endswith("@mesh/2"):
        data = copy.deepcopy(state.spec)
        solver = data.setdefault("solver", {})
        solver["mesh_scale"] = 0.5 * expand(base)["solver"]["mesh_scale"]
        base = parse_spec(data)
        key = key[: -len("@mesh/2")]
    if key == BASELINE:
        return base
    name, params = key.split(":", 1)
    return with_effects(base, [(name, json.loads(params))])


def _request(state: DiagnosisState, key: str) -> None:
    if key not in state.curves and all(r.key != key for r in state.requests):
        state.requests.append(SolveRequest(key, _spec_for(state, key)))


def _changes_model(spec: JobSpec, name: str, params: dict[str, float]) -> bool:
    """Whether a physical effect edits anything of this set-up's built arrays (no solve)."""
    from ..model import build_shot

    expanded = expand(spec)
    shot = {
        "velocity_m_s": expanded["projectile"]["velocity_m_s"],
        "obliquity_deg": expanded["projectile"]["obliquity_deg"],
    }
    a, b = build_shot(expanded, shot), build_shot(expanded, shot)
    catalog()[name].apply(b, params)
    for attr, value in vars(a).items():
        other = getattr(b, attr)
        if isinstance(value, np.ndarray) and not np.array_equal(value, other):
            return True
    pa, pb = a.plate, b.plate
    return any(not np.array_equal(getattr(pa, f), getattr(pb, f)) for f in vars(pa))


def plan_diagnosis(
    spec: JobSpec,
    measurement: ChannelSet,
    *,
    channels: list[str] | None = None,
    candidates: list[str] | None = None,
    mesh_error: bool = True,
    max_fits: int = MAX_FITS,
) -> DiagnosisState:
    """Round 0 of a diagnosis: the baseline, its mesh check and one probe per candidate.

    ``candidates`` default to every catalog effect not already in the spec. ``mesh_error``
    adds one solve at half the element size, whose difference from the baseline enters the
    error model (``diagnosis_likelihood``).
    """
    names = list(channels) if channels is not None else list(measurement.names)
    missing = [c for c in names if c not in measurement]
    if missing:
        raise ComparisonError(f"the measurement has no channel {', '.join(missing)}")
    in_model = {e.name for e in spec.effects}
    known = catalog()
    cands = [n for n in (candidates or list(known)) if n not in in_model]
    unknown = [n for n in cands if n not in known]
    if unknown:
        raise ComparisonError(f"unknown candidate effect(s): {', '.join(unknown)}")
    state = DiagnosisState(
        spec=spec.model_dump(exclude_none=True),
        channels=names,
        candidates=cands,
        mesh_error=mesh_error,
        max_fits=max_fits,
    )
    _request(state, BASELINE)
    if mesh_error:
        _request(state, BASELINE_FINE)
    for name in cands:
        effect = known[name]
        if effect.kind == "measurement":
            continue
        params = to_params(effect, probe_u(effect))
        if _changes_model(spec, name, params):
            _request(state, effect_key(name, params))
        else:
            state.screen[name] = {"no_signal": True, "reduction": 0.0}
    return state


def _store(state: DiagnosisState, results: dict[str, Any], measurement: ChannelSet) -> None:
    for req in state.requests:
        if req.key not in results:
            raise ComparisonError(f"no result for the solve {req.key!r}")
        hist = results[req.key]
        if isinstance(hist, Result):
            hist = hist.histories[0]
        state.curves[req.key] = {
            c: prepare_channel(hist, measurement[c]).model for c in state.channels
        }
        state.full[req.key] = hist
        state.solves += 1
    state.requests = []


def _setup_errors(state: DiagnosisState, measurement: ChannelSet) -> None:
    if state._errors is not None:
        return
    base = state.full[BASELINE]
    errors, test = {}, {}
    for c in state.channels:
        p = prepare_channel(base, measurement[c])
        delta = None
        if state.mesh_error and BASELINE_FINE in state.curves:
            delta = state.curves[BASELINE_FINE][c] - state.curves[BASELINE][c]
        errors[c] = channel_error_model(c, p.grid.n, p.grid.dt_s, p.sigma, p.cfc, delta)
        test[c] = p.test
    state._errors, state._test = errors, test


def whitened_of(state: DiagnosisState, curves: dict[str, np.ndarray]) -> np.ndarray:
    assert state._errors is not None and state._test is not None
    return np.concatenate(
        [state._errors[c].whiten(curves[c] - state._test[c]) for c in state.channels]
    )


def measurement_curves(
    state: DiagnosisState, effect: Effect, params: dict[str, float], measurement: ChannelSet
) -> tuple[dict[str, np.ndarray], Histories]:
    """A measurement-chain effect on the baseline's channels (no solve)."""
    base = state.full[BASELINE]
    hist = Histories(base.t0_s, base.dt_s, {k: v.copy() for k, v in base.channels.items()})
    effect.transform(hist, params)
    return {c: prepare_channel(hist, measurement[c]).model for c in state.channels}, hist


def _screen(state: DiagnosisState, measurement: ChannelSet) -> None:
    known = catalog()
    w_base = whitened_of(state, state.curves[BASELINE])
    for name in state.candidates:
        effect = known[name]
        if name in state.screen:
            continue
        params = to_params(effect, probe_u(effect))
        if effect.kind == "measurement":
            curves, _ = measurement_curves(state, effect, params, measurement)
        else:
            curves = state.curves[effect_key(name, params)]
        s_w = whitened_of(state, curves) - w_base
        a, reduction = screen_step(w_base, s_w)
        u0 = off_u(effect) + a * (probe_u(effect) - off_u(effect))
        state.screen[name] = {
            "no_signal": bool(np.all(s_w == 0.0)),
            "step": a,
            "reduction": reduction,
            "start": to_params(effect, u0),
        }


def _start_fits(state: DiagnosisState, measurement: ChannelSet) -> None:
    known = catalog()
    physical = [
        n
        for n in state.candidates
        if known[n].kind == "physical" and state.screen[n]["reduction"] > 0.0
    ]
    physical.sort(key=lambda n: -state.screen[n]["reduction"])
    for name in physical[: state.max_fits]:
        effect = known[name]
        fit = FitState(name=name, trial=to_u(effect, state.screen[name]["start"]))
        fit.center, fit.center_key = off_u(effect), BASELINE
        w0 = whitened_of(state, state.curves[BASELINE])
        fit.chi2, fit.w = float(w0 @ w0), w0
        state.fits[name] = fit
        _request_trial(state, effect, fit)
    for name in state.candidates:
        effect = known[name]
        if effect.kind == "measurement" and state.screen[name]["reduction"] > 0.0:
            state.measurement_fits[name] = fit_measurement_effect(state, effect, measurement)


def _trial_keys(effect: Effect, u: np.ndarray) -> list[str]:
    return [effect_key(effect.name, to_params(effect, v)) for v in [u, *fd_points(u)]]


def _request_trial(state: DiagnosisState, effect: Effect, fit: FitState) -> None:
    for key in _trial_keys(effect, fit.trial):
        _request(state, key)


def _fit_round(state: DiagnosisState) -> None:
    known = catalog()
    for fit in state.fits.values():
        if fit.done or fit.trial is None:
            continue
        effect = known[fit.name]
        keys = _trial_keys(effect, fit.trial)
        # parameters are rounded to 6 digits in the spec: use the values actually run
        points = [to_u(effect, json.loads(k.split(":", 1)[1])) for k in keys]
        ws = [whitened_of(state, state.curves[k]) for k in keys]
        chi2 = float(ws[0] @ ws[0])
        fit.solves += len(keys)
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
            fit.jac = jac
            converged = not first and (step < MIN_STEP or actual < 1e-3 * chi2)
        else:
            converged = fit.radius < MIN_STEP
        if converged or fit.rounds > MAX_TRIAL_ROUNDS:
            fit.done, fit.trial = True, None
    leader = min((f.chi2 for f in state.fits.values()), default=np.inf)
    for fit in state.fits.values():
        if fit.done or fit.trial is None:
            continue
        if fit.chi2 - leader > PRUNE_BIC:
            fit.done, fit.trial = True, None
            fit.history.append({"stopped": "far behind the leading candidate"})
            continue
        effect = known[fit.name]
        if fit.jac is None:  # still at off without a Jacobian: shorten the screen's step
            trial = fit.center + 0.25 * (fit.trial - fit.center)
            fit.predicted = 0.0
        else:
            trial = linearised_step(fit.w, fit.jac, fit.center, fit.radius)
            fit.predicted = float(np.sum((fit.w + fit.jac @ (trial - fit.center)) ** 2))
        if np.max(np.abs(trial - fit.center)) < MIN_STEP:
            fit.done, fit.trial = True, None
            continue
        fit.trial = trial
        _request_trial(state, effect, fit)
    if all(f.done for f in state.fits.values()):
        _request_mesh_checks(state)


def fine_key(key: str) -> str:
    return f"{key}@mesh/2"


def _leaders(state: DiagnosisState) -> list[str]:
    """The best fitted physical candidate and those within the tie margin of it (at most 2)."""
    known = catalog()
    n_total = sum(e.n for e in state._errors.values())

    def score(f: FitState) -> float:
        return f.chi2 + len(known[f.name].params) * np.log(n_total)

    fitted = sorted((f for f in state.fits.values() if f.jac is not None), key=score)
    if not fitted:
        return []
    best = score(fitted[0])
    return [f.name for f in fitted[:2] if score(f) - best < BIC_TIE]


def _request_mesh_checks(state: DiagnosisState) -> None:
    """One solve at half the element size at each leader's fitted point (its own mesh error)."""
    if not state.mesh_error or state.stage == "mesh_check":
        return
    state.stage = "mesh_check"
    for name in _leaders(state):
        _request(state, fine_key(state.fits[name].center_key))


def advance_diagnosis(
    state: DiagnosisState, results: dict[str, Any], measurement: ChannelSet
) -> DiagnosisState:
    """Take the results of ``state.requests`` (key -> Histories or Result) and plan the next
    round; when nothing is left to solve, the report is built and ``state.done`` is True."""
    _store(state, results, measurement)
    _setup_errors(state, measurement)
    state.rounds += 1
    if state.stage == "screen":
        _screen(state, measurement)
        _start_fits(state, measurement)
        state.stage = "fit"
        if not state.requests:
            _request_mesh_checks(state)
    elif state.stage == "fit":
        _fit_round(state)
    if not state.requests:
        state.report = build_report(state, measurement)
        state.stage = "done"
    return state


def finish_diagnosis(state: DiagnosisState) -> dict[str, Any]:
    """The diagnosis report (API.md) of a finished state."""
    if not state.done or state.report is None:
        raise ComparisonError("the diagnosis still has solves to run")
    return state.report


SolveFn = Callable[[JobSpec], Any]


def _simulate_histories(spec: JobSpec) -> Histories:
    from .. import simulate

    return simulate(spec).histories[0]


def diagnose(
    spec: JobSpec,
    measurement: ChannelSet,
    *,
    channels: list[str] | None = None,
    candidates: list[str] | None = None,
    mesh_error: bool = True,
    max_fits: int = MAX_FITS,
    solve: SolveFn | None = None,
    workers: int = 2,
) -> dict[str, Any]:
    """Plan, solve every round in process (``workers`` threads) and return the report."""
    run = solve or _simulate_histories
    state = plan_diagnosis(
        spec,
        measurement,
        channels=channels,
        candidates=candidates,
        mesh_error=mesh_error,
        max_fits=max_fits,
    )
    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        while not state.done:
            reqs = list(state.requests)
            outs = list(pool.map(lambda r: run(r.spec), reqs))
            advance_diagnosis(state, {r.key: o for r, o in zip(reqs, outs, strict=True)}, measurement)
    return finish_diagnosis(state)
