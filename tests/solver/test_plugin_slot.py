"""The plugin slot: a compiled per-step source term from outside the core, with its work booked."""

from __future__ import annotations

import numba
import numpy as np
from solver_cases import paper_spec

from solver.kernels.ledger import EXTERNAL
from solver.model import build_shot, run_shot
from solver.spec import expand, parse_spec


@numba.njit(cache=True, nogil=True)
def push_plate_centre(t, dt, params, px, pv, pf, tx, tv, tf, ledger):
    """A constant force params[0] (N/rad) on the laminate's centre node, along the shot line."""
    pf[0, 1] += params[0]
    ledger[EXTERNAL] += params[0] * pv[0, 1] * dt


def _run(with_term: bool):
    e = expand(parse_spec(paper_spec("paper_free_standing", solver={"t_end_us": 300})))
    model = build_shot(e, e.shot_list()[0])
    if with_term:
        model.step_terms.append((push_plate_centre, np.array([200.0])))
    return run_shot(model, e.solver)


def test_plugin_term_changes_the_run_and_the_ledger_still_closes():
    base, pushed = _run(False), _run(True)
    bfd = base["names"].index("bfd")
    assert pushed["out"][-1, bfd] > base["out"][-1, bfd]
    assert pushed["ledger"][EXTERNAL] > 0.0
    from solver.model import balance_error_pct

    assert balance_error_pct(pushed["ledger"], pushed["e0"]) < 1.0
