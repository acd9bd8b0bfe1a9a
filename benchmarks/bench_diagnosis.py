"""Benchmark: a full-catalog diagnosis of the paper's thorax case on four channels.

Prints wall time, solves and the solves' share, for one hidden effect (default
``armor_body_gap`` at 6 mm) in synthetic data solved at mesh_scale 0.5 (not timed: it is the
"measurement"). The diagnosis itself runs at mesh_scale 1 with two solver threads. No timing
assertion anywhere: figures only.

    .venv/bin/python benchmarks/bench_diagnosis.py [EFFECT [PARAM=VALUE ...]]
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from solver import simulate, warm_up
from solver.spec import parse_spec, with_effects
from solver.validation.diagnosis.diagnose import diagnose
from solver.validation.diagnosis.synthetic import synthetic_measurement

ROOT = Path(__file__).resolve().parents[1]


def paper_spec(mesh_scale: float):
    data = json.loads((ROOT / "examples" / "paper_b1.json").read_text())
    data["solver"]["mesh_scale"] = mesh_scale
    return parse_spec(data)


def main(argv: list[str]) -> None:
    name = argv[0] if argv else "armor_body_gap"
    params = dict(a.split("=") for a in argv[1:]) if len(argv) > 1 else {"gap_mm": "6"}
    params_f = {k: float(v) for k, v in params.items()}
    warm_up()
    t0 = time.perf_counter()
    one = simulate(paper_spec(1.0))
    t_solve = time.perf_counter() - t0
    truth = simulate(with_effects(paper_spec(0.5), [(name, params_f)])).histories[0]
    measurement = synthetic_measurement(truth, seed=1)
    solve_times: list[float] = []

    def timed_solve(spec):
        t = time.perf_counter()
        out = simulate(spec).histories[0]
        solve_times.append(time.perf_counter() - t)
        return out

    t0 = time.perf_counter()
    report = diagnose(paper_spec(1.0), measurement, solve=timed_solve, workers=2)
    wall = time.perf_counter() - t0
    top = report["ranking"][0]
    print(f"hidden effect      : {name} {params_f}")
    print(f"one solve (scale 1): {t_solve:.2f} s  ({one.summary['provenance']['steps']} steps)")
    print(f"diagnosis wall     : {wall:.1f} s  (target < 60 s, aim 30 s)")
    print(f"solves             : {report['solves']} in {report['rounds']} rounds")
    print(f"solve time, summed : {sum(solve_times):.1f} s over 2 threads")
    print(f"verdict            : {report['verdict']}")
    print(f"top                : {top['effect']} {top['params']} delta BIC {top['delta_bic']:.1f}")
    print(f"its intervals      : {top['param_intervals']}")
    print(f"failed solves      : {len(report['failed_solves'])} (the model blew up there)")


if __name__ == "__main__":
    main(sys.argv[1:])
