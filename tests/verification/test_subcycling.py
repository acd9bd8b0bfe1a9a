"""The laminate's sub-steps inside the body's step (``kernels.timeloop``, PHYSICS.md 3).

The paper's thorax solved with the laminate and rod sub-stepped (the product's loop) against
the same model with every subsystem at the laminate's step (the loop's step bounded from
outside, ``CL_DT_LIMIT``), over the first 300 us: the back face's and the muscle's inner
surface's histories agree within 1 % of their peaks, both ledgers close within 1 %. The muscle's
outer surface on the axis, in the crater under the bulge, is held to 5 %: it moves by a few
per cent with the body's own step (halving the global step changes it about as much as the
sub-steps do), which is the body's time discretisation, not the sub-steps'.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from solver.model import balance_error_pct, build_shot, run_shot
from solver.sequence import new_memory, prepare_shot
from solver.spec import expand, parse_spec

T_END_US = 300.0
TOLERANCE = {"bfd": 0.01, "muscle.inner.disp": 0.01, "muscle.outer.disp": 0.05}
CHANNELS = tuple(TOLERANCE)


EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "paper_b1.json"


def _run(global_step_s: float | None):
    spec = json.loads(EXAMPLE.read_text())
    spec["solver"]["t_end_us"] = T_END_US
    expanded = expand(parse_spec(spec))
    model = build_shot(expanded, expanded.shot_list()[0])
    prepare_shot(model, new_memory(expanded), (0.0, 0.0), expanded)  # the struck tile's cone
    if global_step_s is not None:
        model.dt_contact = global_step_s  # bounds the loop's step from outside
    raw = run_shot(model, expanded.solver)
    out, lc = raw["out"], raw["ledger_cols"]
    worst = max(balance_error_pct(out[k, lc], raw["e0"]) for k in range(out.shape[0]))
    names = raw["names"]
    return raw, {c: out[:, names.index(c)] for c in CHANNELS}, worst


def test_substepped_laminate_matches_a_global_laminate_step():
    sub, sub_h, sub_err = _run(None)
    assert sub["laminate_steps"] > 1.5 * sub["steps"]  # the sub-steps are in use
    dt_laminate = 0.9 * 1e-6 * T_END_US / sub["laminate_steps"]
    ref, ref_h, ref_err = _run(dt_laminate)
    assert ref["laminate_steps"] == ref["steps"]
    assert sub_err < 1.0 and ref_err < 1.0
    for c in CHANNELS:
        scale = np.max(np.abs(ref_h[c]))
        assert np.max(np.abs(sub_h[c] - ref_h[c])) < TOLERANCE[c] * scale, c
