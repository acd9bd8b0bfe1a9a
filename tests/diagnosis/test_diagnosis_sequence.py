"""The hidden-effect protocol (VALIDATION.md 6) for ``compaction``, on a shot sequence.

``compaction`` acts only on tissue hit by earlier shots, so on a single shot its signal is
exactly zero; VALIDATION.md 6 tests it "the same way on a shot sequence instead". The case:
the paper's thorax case (``examples/paper_b1.json``) hit three times, at (0, 0), (0, 30) and
(30, 0) mm on the insert: shots 2 and 3 meet tissue compacted by the earlier hits (30 mm and
42 mm away, inside the compacted zone's 10-80 mm radius range; ``solver/sequence.py`` passes
each shot the earlier impact points, ``apply_compaction`` reads them). The truth is the
sequence plus ``compaction`` at ``HIDDEN`` (inside every range, none at its default) solved at
mesh_scale 0.5; each shot's channels ``bfd``, ``right_lung.pressure``, ``heart.pressure``,
``sternum.accel`` get noise and CFC bandwidth as in the single-shot protocol (shot k's noise
from seed ``SEED + k - 1``). The diagnosis runs from the baseline sequence at mesh_scale 1.0
with every effect of the built-in catalog as a candidate (all of them act on every shot of a
sequence, and shot 1, which compaction leaves alone, is what tells them apart from it; the
whole catalog costs about 60 solves of the three shots at mesh 1.0 and three at 0.5, some
three minutes on two cores, so no subset is needed). Required: compaction ranks first (or
in a reported tie), its stiffening interval leaves out the off state, and with it added
every shot's channel's NRMSE is within 1.5 x its noise
floor plus the baseline sequence's mesh difference on that channel (the run at 1.0 against
0.5, each filtered like the measurement, as ``diagnosis_cases.mesh_difference_pct``). The
figures are printed (``pytest -s``), with whether the intervals hold the hidden parameters:
that is reported, not required, because the intervals' first-order mesh bias does not always
cover a sequence's mesh difference (5-15 % NRMSE between the truth's mesh and the fit's;
docs/SOLVER.md, known limits).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from diagnosis_cases import channel_difference_pct

from solver import simulate
from solver.effects import BUILTIN_EFFECTS, catalog
from solver.result import Histories
from solver.spec import parse_spec, spec_sha256, with_effects
from solver.validation.diagnosis.diagnose import (
    DiagnosisState,
    advance_diagnosis,
    diagnose,
    finish_diagnosis,
    plan_diagnosis,
)
from solver.validation.diagnosis.fit import to_u
from solver.validation.diagnosis.sequence import (
    as_measurement,
    changes_model,
    merge_histories,
    sequence_channels,
    split_histories,
    transformed,
)
from solver.validation.diagnosis.synthetic import synthetic_sequence_measurement
from solver.validation.errors import ComparisonError

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
DIAGNOSIS_MESH = 1.0
TRUTH_MESH = 0.5
SHOTS_MM = ((0.0, 0.0), (0.0, 30.0), (30.0, 0.0))
# hidden: inside each declared range, none at its default (0.5, 0.0039, 40 mm)
HIDDEN = {"stiffening": 0.6, "permanent_set": 0.02, "radius_mm": 50.0}
SEED = 40
CANDIDATES = [e.name for e in BUILTIN_EFFECTS]  # the built-in catalog, not plugins
FIGURES: dict[str, object] = {}
_SOLVES: dict[str, list[Histories]] = {}


def sequence_spec(mesh_scale=DIAGNOSIS_MESH, effects=None, shots=SHOTS_MM, solver=None):
    data = json.loads((EXAMPLES / "paper_b1.json").read_text())
    data["solver"]["mesh_scale"] = mesh_scale
    data["solver"].update(solver or {})
    velocity = data["projectile"]["velocity_m_s"]
    data["shots"] = [
        {"velocity_m_s": velocity, "offset_x_mm": x, "offset_y_mm": y} for x, y in shots
    ]
    spec = parse_spec(data)
    return with_effects(spec, effects) if effects else spec


def solve_sequence(spec) -> list[Histories]:
    """Every shot's histories, cached for the session by the spec's hash."""
    key = spec_sha256(spec)
    if key not in _SOLVES:
        _SOLVES[key] = simulate(spec).histories
    return _SOLVES[key]


def mesh_difference_pct(effects, measurement) -> dict[str, float]:
    """Per shot's channel: NRMSE (%) of the sequence at mesh_scale 1 against 0.5, each
    filtered like the measurement's channel, normalised by the fine run's range."""
    coarse = merge_histories(solve_sequence(sequence_spec(DIAGNOSIS_MESH, effects)))
    fine = merge_histories(solve_sequence(sequence_spec(TRUTH_MESH, effects)))
    return channel_difference_pct(coarse, fine, measurement)


def hidden_inside(effect, item, hidden) -> bool:
    ident = item["identifiable"] or {}
    if not ident.get("separately", True):
        v = ident["combination"]
        u = to_u(effect, hidden)
        value = sum(v[p.name] * u[i] for i, p in enumerate(effect.params))
        lo, hi = ident["interval"]
        return bool(lo - 1e-9 <= value <= hi + 1e-9)
    return all(
        item["param_intervals"][k][0] - 1e-9 <= val <= item["param_intervals"][k][1] + 1e-9
        for k, val in hidden.items()
    )


# --- the plumbing (fast: a coarse, short sequence) -------------------------------------------

FAST = {"t_end_us": 400.0, "output_interval_us": 1.0}


@pytest.mark.slow
def test_sequence_plumbing_merges_shots_and_asks_every_shot():
    spec = sequence_spec(2.0, shots=SHOTS_MM[:2], solver=FAST)
    single = parse_spec(json.loads((EXAMPLES / "paper_b1.json").read_text()))
    result = simulate(spec)
    hists = result.histories
    merged = merge_histories(hists)
    assert "shot2.bfd" in merged.channels and merged.units["shot1.bfd"] == hists[0].units["bfd"]
    back = split_histories(merged, 2)
    assert np.array_equal(back[1].channels["bfd"], hists[1].channels["bfd"])

    # one ChannelSet per shot, in the spec's order; a channel named without its shot means
    # every shot's
    meas = synthetic_sequence_measurement(hists, seed=1)
    m = as_measurement(spec, meas)
    assert m["shot2.heart.pressure"].sigma == meas[1]["heart.pressure"].sigma
    assert sequence_channels(spec, ["bfd"], m) == ["shot1.bfd", "shot2.bfd"]
    with pytest.raises(ComparisonError, match="2 shots but 1"):
        as_measurement(spec, meas[:1])
    with pytest.raises(ComparisonError, match="needs a spec with shots"):
        as_measurement(single, meas)

    # compaction changes nothing on one shot and shot 2 of a sequence
    apply = catalog()["compaction"].apply
    assert not changes_model(sequence_spec(2.0, shots=SHOTS_MM[:1], solver=FAST), apply, HIDDEN)
    assert changes_model(spec, apply, HIDDEN)

    # a measurement-chain transform acts shot by shot under each shot's own channel names
    mount = catalog()["accelerometer_mount"]
    params = {"period_us": 100.0, "damping_ratio": 0.1}
    t = transformed(merged, mount.transform, params, 2)
    for k in (1, 2):
        alone = transformed(hists[k - 1], mount.transform, params, None)
        assert np.array_equal(t.channels[f"shot{k}.sternum.accel"], alone.channels["sternum.accel"])
        assert not np.array_equal(
            t.channels[f"shot{k}.sternum.accel"], merged.channels[f"shot{k}.sternum.accel"]
        )

    # the rounds take a Result, a list per shot or merged histories; the state survives JSON
    kwargs = {"candidates": ["sensor_interface"], "mesh_error": False}
    truth = simulate(with_effects(spec, [("sensor_interface", {"gain": 0.8, "lag_us": 10.0})]))
    meas = synthetic_sequence_measurement(truth.histories, seed=2)
    state = plan_diagnosis(spec, meas, channels=["bfd", "right_lung.pressure"], **kwargs)
    assert state.shots == 2 and len(state.channels) == 4
    for answer in (result, list(hists), merged):
        s = DiagnosisState.from_json(json.loads(json.dumps(state.to_json())))
        advance_diagnosis(s, {r.key: answer for r in s.requests}, meas)
        report = finish_diagnosis(s)
        assert report["shots"] == 2
        top = report["ranking"][0]
        assert top["effect"] == "sensor_interface"
        assert top["param_intervals"]["gain"][0] <= 0.8 <= top["param_intervals"]["gain"][1]
        assert set(top["nrmse_pct"]) == {
            "shot1.bfd", "shot2.bfd", "shot1.right_lung.pressure", "shot2.right_lung.pressure"
        }  # fmt: skip
    direct = diagnose(spec, meas, **kwargs, solve=lambda s: simulate(s))
    assert direct["ranking"][0]["effect"] == "sensor_interface"


# --- the protocol (slow: fine truths and a diagnosis on the whole catalog) ------------------


@pytest.mark.slow
def test_compaction_is_found_fitted_and_closes_the_error_on_a_sequence():
    truth = solve_sequence(sequence_spec(TRUTH_MESH, [("compaction", HIDDEN)]))
    measurement = synthetic_sequence_measurement(truth, seed=SEED)
    spec = sequence_spec()
    report = diagnose(spec, measurement, candidates=CANDIDATES, solve=solve_sequence)
    merged = as_measurement(spec, measurement)
    item = next(e for e in report["ranking"] if e["effect"] == "compaction")
    base_mesh = mesh_difference_pct(None, merged)
    floor = report["baseline"]["noise_floor_nrmse_pct"]
    tol = {c: 1.5 * floor[c] + base_mesh[c] for c in merged.names}
    FIGURES.update(
        ranking=[(e["effect"], e["delta_bic"], e["plausible"]) for e in report["ranking"]],
        tie=report["tie"],
        verdict=report["verdict"],
        hidden=HIDDEN,
        fitted=item["params"],
        intervals=item["param_intervals"],
        identifiable=item["identifiable"],
        delta_bic=item["delta_bic"],
        nrmse=item["nrmse_pct"],
        noise_floor_pct=floor,
        # the hidden effect's own mesh difference, for comparison (the bound uses the baseline's)
        mesh_pct={
            "baseline": base_mesh,
            "with_compaction": mesh_difference_pct([("compaction", HIDDEN)], merged),
        },
        tolerance=tol,
        solves=report["solves"],
    )
    print("\ncompaction on a sequence, figures:\n" + json.dumps(FIGURES, indent=1, default=str))
    assert report["shots"] == len(SHOTS_MM)
    assert report["significant"], report["verdict"]
    top = report["ranking"][0]["effect"]
    assert top == "compaction" or (report["tie"] and "compaction" in report["tie"]), report[
        "verdict"
    ]
    assert item["plausible"]
    # the data ask for compaction: the stiffening's interval leaves out its off state (0)
    assert item["param_intervals"]["stiffening"][0] > 0.0, item["param_intervals"]
    FIGURES["hidden_inside_intervals"] = hidden_inside(catalog()["compaction"], item, HIDDEN)
    for channel, values in item["nrmse_pct"].items():
        assert values["after"] <= tol[channel], (channel, values, tol[channel])
