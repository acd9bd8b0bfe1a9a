"""Which physical effect is missing: the diagnosis of a model against a measurement.

VALIDATION.md 5; the report is API.md's ``diagnosis``. Steps: screen every candidate effect
not in the model by its probe signature, fit the leading ones by bounded least squares on
whitened residuals, score with BIC, report ranking, tie, unexplained residual
(``fit``, ``likelihood``, ``report``).

The solves are planned in rounds, so a service can fan each round out as child jobs:

    state = plan_diagnosis(spec, measurement)          # round 0: baseline, mesh check, probes
    while not state.done:
        results = {r.key: solve(r.spec) for r in state.requests}   # in parallel, anywhere
        advance_diagnosis(state, results, measurement)
    report = finish_diagnosis(state)

``diagnose(spec, measurement)`` does exactly that in process (threads: the kernels release
the GIL). ``state.to_json()`` / ``DiagnosisState.from_json`` carry a state between rounds.
Measurement-chain candidates need no solves (their transform acts on the baseline's channels).
A spec with ``shots[]`` is diagnosed on every shot at once: the measurement is one ChannelSet
per shot and each solve answers with every shot's histories (``sequence``).
Solves per diagnosis: 1 + 1 (mesh check) + one probe per physical candidate that changes the
model + (1 + k) per fit round for the leading ``max_fits`` physical candidates + for the leader
(and a tied second) up to 6 k likelihood-ratio region probes and one solve at half the element
size at its fitted point (its own mesh difference and the parameters' mesh shift).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from ...effects import catalog
from ...errors import SolverError
from ...result import Histories
from ...spec import JobSpec
from ..channelset import ChannelSet
from ..compare import prepare_channel
from ..errors import ComparisonError
from .curves import fine_key, measurement_curves, whitened_of
from .fit import probe_u, to_params
from .likelihood import channel_error_model
from .report import build_report
from .rounds import (
    fit_round,
    line_round,
    region_round,
    request_mesh_checks,
    screen,
    start_fits,
)
from .sequence import as_measurement, changes_model, histories_of, sequence_channels
from .state import (
    BASELINE,
    BASELINE_FINE,
    MAX_FITS,
    DiagnosisState,
    SolveFailed,
    SolveRequest,
    _request,
    effect_key,
)

__all__ = [
    "BASELINE",
    "BASELINE_FINE",
    "DiagnosisState",
    "SolveFailed",
    "SolveRequest",
    "advance_diagnosis",
    "diagnose",
    "effect_key",
    "fine_key",
    "finish_diagnosis",
    "measurement_curves",
    "plan_diagnosis",
    "whitened_of",
]


def _changes_model(spec: JobSpec, name: str, params: dict[str, float]) -> bool:
    """Whether a physical effect edits anything of this set-up's built arrays, for a sequence
    of any of its shots (no solve; ``sequence.changes_model``)."""
    apply = catalog()[name].apply
    assert apply is not None
    return changes_model(spec, apply, params)


def plan_diagnosis(
    spec: JobSpec,
    measurement: ChannelSet | Sequence[ChannelSet],
    *,
    channels: list[str] | None = None,
    candidates: list[str] | None = None,
    mesh_error: bool = True,
    max_fits: int = MAX_FITS,
) -> DiagnosisState:
    """Round 0 of a diagnosis: the baseline, its mesh check and one probe per candidate.

    ``candidates`` default to every catalog effect not already in the spec. ``mesh_error``
    adds one solve at half the element size, whose difference from the baseline enters the
    error model (``likelihood``). For a spec with ``shots[]`` the measurement is one
    ChannelSet per shot (``sequence``); ``channels`` then name a channel of every
    shot (``bfd``) or of one (``shot2.bfd``).
    """
    measurement = as_measurement(spec, measurement)
    names = sequence_channels(spec, channels, measurement)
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
        answer = results[req.key]
        if isinstance(answer, SolveFailed):
            if req.key in (BASELINE, BASELINE_FINE):
                what = "the model" if req.key == BASELINE else "the model at half the element size"
                raise ComparisonError(f"{what} fails, nothing to diagnose: {answer.reason}")
            state.failed[req.key] = answer.reason
            state.solves += 1
            continue
        hist = histories_of(answer, state.shots is not None)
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


def advance_diagnosis(
    state: DiagnosisState,
    results: dict[str, Any],
    measurement: ChannelSet | Sequence[ChannelSet],
) -> DiagnosisState:
    """Take the results of ``state.requests`` (key -> Histories or Result; for a sequence a
    Result, a list of Histories, one per shot, or those merged) and plan the next round; when
    nothing is left to solve, the report is built and ``state.done`` is True."""
    measurement = as_measurement(state.spec, measurement)
    _store(state, results, measurement)
    _setup_errors(state, measurement)
    state.rounds += 1
    if state.stage == "screen":
        screen(state, measurement)
        start_fits(state, measurement)
        state.stage = "line"
        if not state.requests:
            request_mesh_checks(state)
    elif state.stage == "line":
        line_round(state)
        state.stage = "fit"
    elif state.stage == "fit":
        fit_round(state)
    elif state.stage == "region":
        region_round(state)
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


def _simulate_histories(spec: JobSpec) -> Histories | list[Histories]:
    """The histories of a solve: a single shot's, or one per shot of a sequence."""
    from ...model import simulate

    hists = simulate(spec).histories
    return hists if spec.shots else hists[0]


def diagnose(
    spec: JobSpec,
    measurement: ChannelSet | Sequence[ChannelSet],
    *,
    channels: list[str] | None = None,
    candidates: list[str] | None = None,
    mesh_error: bool = True,
    max_fits: int = MAX_FITS,
    solve: SolveFn | None = None,
    workers: int = 2,
) -> dict[str, Any]:
    """Plan, solve every round in process (``workers`` threads) and return the report.

    For a spec with ``shots[]``: ``measurement`` is one ChannelSet per shot and ``solve``
    returns the Result or the list of every shot's Histories (``sequence``).
    """
    run = solve or _simulate_histories
    measurement = as_measurement(spec, measurement)
    state = plan_diagnosis(
        spec,
        measurement,
        channels=channels,
        candidates=candidates,
        mesh_error=mesh_error,
        max_fits=max_fits,
    )

    def attempt(req: SolveRequest) -> Any:
        try:
            return run(req.spec)
        except SolverError as exc:  # the model blew up at this point: a bad point, not a crash
            return SolveFailed(str(exc))

    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        while not state.done:
            reqs = list(state.requests)
            outs = list(pool.map(attempt, reqs))
            advance_diagnosis(
                state, {r.key: o for r, o in zip(reqs, outs, strict=True)}, measurement
            )
    return finish_diagnosis(state)
