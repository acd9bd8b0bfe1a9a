"""What is read off a sweep's table: the Pareto set of chosen objectives and, for a ``sobol``
design, SALib's Sobol' first-order and total indices of one output.

The indices are ``SALib.analyze.sobol.analyze`` on the outputs in design order (the order the
Saltelli sample was drawn in), first order and total only (``calc_second_order=False``, as the
designs were sampled), confidence half-widths from 1000 bootstrap resamples at 95 %.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from ..fields import field_problem
from ..problems import Problem
from . import designs, pareto
from .models import Sweep
from .table import is_number

MAX_OBJECTIVES = 8
BOOTSTRAP = 1000
CONF_LEVEL = 0.95


def numeric_axes(sweep: Sweep) -> list[str]:
    return [a["path"] for a in sweep.axes if "values" not in a
            or all(is_number(v) for v in a["values"])]  # fmt: skip


def objective_value(row: dict[str, Any], name: str) -> Any:
    return row["outputs"][name] if name in row["outputs"] else row["inputs"].get(name)


def parse_objectives(
    sweep: Sweep, text: str | None, *, field: str = "objectives"
) -> list[tuple[str, str]]:
    """The objectives asked for (default: the sweep's first two numeric outputs); 422 naming
    ``objectives`` for one that is neither an output nor a numeric axis of the sweep."""
    objectives = pareto.parse_objectives(text) if text else []
    if not objectives:
        if text:
            raise field_problem(field, "name 1 to 8 objectives, comma-separated")
        objectives = [(p, "min") for p in sweep.outputs[:2]]
    if len(objectives) > MAX_OBJECTIVES:
        raise field_problem(field, f"{len(objectives)} objectives; at most {MAX_OBJECTIVES}")
    known = list(sweep.outputs) + numeric_axes(sweep)
    for name, _ in objectives:
        if name not in known:
            raise field_problem(
                field,
                f"'{name}' is neither an output of the sweep nor one of its numeric axes "
                f"(it has: {', '.join(known)})",
            )
    if len({n for n, _ in objectives}) != len(objectives):
        raise field_problem(field, "an objective is named twice")
    return objectives


def require_success(sweep: Sweep, table: list[dict[str, Any]]) -> None:
    if not any(r["status"] == "succeeded" for r in table):
        raise Problem(
            409,
            f"sweep {sweep.id} has no succeeded design yet",
            slug="result-not-ready",
        )


def front(
    sweep: Sweep, table: list[dict[str, Any]], objectives: list[tuple[str, str]]
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """(the designs considered, the non-dominated ones among them): the succeeded designs
    whose every objective is a number; ``max`` objectives are negated before minimising."""
    require_success(sweep, table)
    considered = [
        r for r in table
        if r["status"] == "succeeded"
        and all(is_number(objective_value(r, n)) for n, _ in objectives)
    ]  # fmt: skip
    if not considered:
        return [], []
    signs = np.array([-1.0 if sense == "max" else 1.0 for _, sense in objectives])
    f = np.array([[float(objective_value(r, n)) for n, _ in objectives] for r in considered])
    keep = pareto.non_dominated(f * signs)
    return considered, [considered[i] for i in keep]


def _clean(x: Any) -> float | None:
    v = float(x)
    return v if math.isfinite(v) else None


def sensitivity(sweep: Sweep, table: list[dict[str, Any]], output: str | None) -> dict[str, Any]:
    """SALib's Sobol' indices of ``output`` over the sweep's axes (module docstring)."""
    from SALib.analyze import sobol

    if sweep.design.get("kind") != "sobol":
        raise Problem(
            409,
            f"sweep {sweep.id} is a {sweep.design.get('kind')} design; Sobol' indices need a "
            "sobol design (Saltelli sampling): make the sweep with design.kind 'sobol'",
            slug="not-a-sobol-design",
        )
    if output is None or output not in sweep.outputs:
        raise field_problem(
            "output",
            f"'{output}' is not an output of the sweep (it has: {', '.join(sweep.outputs)})",
        )
    pending = [r["design"] for r in table if r["status"] in ("queued", "running")]
    if pending:
        raise Problem(
            409,
            f"{len(pending)} of the sweep's {len(table)} designs have not ended; the indices "
            "need every design",
            slug="result-not-ready",
        )
    missing = [r["design"] for r in table if not is_number(r["outputs"].get(output))]
    if missing:
        shown = ", ".join(str(d) for d in missing[:10]) + (" ..." if len(missing) > 10 else "")
        raise Problem(
            409,
            f"{len(missing)} designs have no number for {output} (designs {shown}: failed, "
            "cancelled, or the result lacks it); the Saltelli estimator needs every design",
            slug="incomplete-design",
            designs=missing[:100],
        )
    y = np.array([float(r["outputs"][output]) for r in table])
    problem = designs.sobol_problem(sweep.axes)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        s = sobol.analyze(
            problem,
            y,
            calc_second_order=False,
            num_resamples=BOOTSTRAP,
            conf_level=CONF_LEVEL,
            seed=int(sweep.design.get("seed") or 0),
        )
    indices = {
        name: {
            "S1": _clean(s["S1"][i]),
            "S1_conf": _clean(s["S1_conf"][i]),
            "ST": _clean(s["ST"][i]),
            "ST_conf": _clean(s["ST_conf"][i]),
        }
        for i, name in enumerate(problem["names"])
    }
    return {
        "output": output,
        "method": "SALib.analyze.sobol (Saltelli sampling, first-order and total indices, "
        f"{BOOTSTRAP} bootstrap resamples)",
        "n_base": int(sweep.design["n"]),
        "conf_level": CONF_LEVEL,
        "indices": indices,
    }
