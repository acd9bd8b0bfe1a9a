"""Speed and memory of the solver on the paper's case (issue 2). Prints figures; asserts nothing.

Run from the repository root: ``.venv/bin/python benchmarks/bench_solver.py [--repeats N]``.
Figures (medians of N warm runs in one process, one numba thread):
- the paper's case (paper_b1.json) wall time of ``simulate`` and of the time loop alone,
  element-cycles (PHYSICS.md 3) and ns per element-cycle, and the same per subsystem (each
  kernel timed on the case's own arrays at a mid-run state);
- the same case at mesh_scale 0.5, and how the stable step scales with element size;
- first run with an empty numba cache and a cached start, each in a fresh process;
- peak memory (max RSS) of a process that runs the paper's case;
- the tissue kernel against a small C version of it (benchmarks/bench_tissue_kernel.py).
The machine is shared and noisy: compare ratios measured in one run, not absolute times.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from solver import parse_spec, simulate  # noqa: E402
from solver.kernels import contact, penetration, plate, tissue  # noqa: E402
from solver.kernels.ledger import N_SLOTS  # noqa: E402
from solver.model import build_shot, run_shot  # noqa: E402
from solver.spec import expand  # noqa: E402
from solver.tissue_mesh import new_tissue_state  # noqa: E402

SPEC = ROOT / "examples" / "paper_b1.json"


def _spec(mesh_scale: float = 1.0):
    data = json.loads(SPEC.read_text())
    data["solver"]["mesh_scale"] = mesh_scale
    return parse_spec(data)


def _median_time(fn, repeats: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def case_figures(mesh_scale: float, repeats: int) -> dict:
    spec = _spec(mesh_scale)
    simulate(spec)  # warm
    wall, result = _median_time(lambda: simulate(spec), repeats)
    e = expand(spec)
    shot = {"velocity_m_s": 872.1, "obliquity_deg": 7.2}

    def loop_only():
        model = build_shot(e, shot)
        return model, run_shot(model, e["solver"])

    loop, (model, raw) = _median_time(loop_only, repeats)
    prov = result.summary["provenance"]
    return {
        "mesh_scale": mesh_scale,
        "simulate_wall_s": wall,
        "time_loop_s": loop,
        "steps": raw["steps"],
        "dt_first_us": raw["dt_first_s"] * 1e6,
        "tissue_elements": model.n_elements,
        "element_cycles": prov["element_cycles"],
        "ns_per_element_cycle": loop / prov["element_cycles"] * 1e9,
        "model": model,
    }


def subsystem_figures(model, repeats: int = 200) -> dict:
    """ns per element-cycle of each kernel, timed alone on the case's arrays (first state)."""
    st = new_tissue_state(model.tx0, model.tconn)
    tx = model.tx0 + 1e-6
    tv = np.full_like(tx, 0.1)
    tf = np.zeros_like(tx)
    led = np.zeros(N_SLOTS)
    p = model.plate
    pf = np.zeros((p.n_nodes, 2))
    pm = np.zeros(p.n_nodes)
    pv = np.full((p.n_nodes, 2), 0.1)
    seg = p.seg_state.copy()
    seg_out = np.zeros((p.n_nodes - 1, plate.N_SEG_OUT))
    args_t = (tx, tv, model.tconn, model.tmat, model.tmat_table, st["stress"], st["hist"], st["hg"],
              1.5, 0.06, 0.1, 1e-8, tf, led, st["elem_pressure"], st["elem_vm"], st["status"])  # fmt: skip
    args_p = (p.r0, model.px, np.zeros(p.n_nodes), pv, np.zeros(p.n_nodes), seg, p.params, 1e-8,
              pf, pm, led, seg_out)  # fmt: skip
    args_c = (model.px, pv, pf, model.half_thickness, tx, tv, tf, model.surf, model.kc,
              model.cc, model.gap0, 1e-8, led, 4, np.zeros(1))  # fmt: skip
    proj = model.proj.copy()
    args_r = (proj, model.proj_params, 10.0, 0.1, 1e-8, led)
    out = {}
    for name, fn, args, count in (
        ("tissue", tissue.tissue_forces, args_t, model.n_elements),
        ("laminate", plate.plate_forces, args_p, p.n_nodes - 1),
        ("contact", contact.contact_forces, args_c, len(model.surf)),
        ("rod", penetration.penetration_step, args_r, 1),
    ):
        fn(*args)
        t = time.perf_counter()
        for _ in range(repeats):
            fn(*args)
        dt = (time.perf_counter() - t) / repeats
        out[name] = {
            "units": count,
            "ns_per_unit_cycle": dt / max(count, 1) * 1e9,
            "us_per_call": dt * 1e6,
        }
    return out


def fresh_process(code: str, env: dict) -> tuple[float, str]:
    t = time.perf_counter()
    res = subprocess.run(
        [sys.executable, "-c", code], env=env, cwd=ROOT, capture_output=True, text=True, check=True
    )
    return time.perf_counter() - t, res.stdout.strip()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    fig1 = case_figures(1.0, args.repeats)
    fig05 = case_figures(0.5, max(1, args.repeats // 2))
    subs = subsystem_figures(fig1.pop("model"))
    fig05.pop("model")
    print("paper case, mesh_scale 1 (warm numba cache, one thread):")
    for k, v in fig1.items():
        print(f"  {k:24s} {v:.4g}" if isinstance(v, float) else f"  {k:24s} {v}")
    print("per subsystem (kernel alone, one call = one step):")
    for name, s in subs.items():
        print(
            f"  {name:10s} {s['units']:6d} units  {s['ns_per_unit_cycle']:9.1f} ns/unit-cycle  {s['us_per_call']:8.1f} us/step"
        )
    print("paper case, mesh_scale 0.5:")
    for k, v in fig05.items():
        print(f"  {k:24s} {v:.4g}" if isinstance(v, float) else f"  {k:24s} {v}")
    ratio = fig1["dt_first_us"] / fig05["dt_first_us"]
    print(
        f"  stable step ratio dt(1)/dt(0.5) = {ratio:.2f} (2 = scales with element size; 4 would be dr^2)"
    )
    print(f"  time ratio 0.5/1 = {fig05['simulate_wall_s'] / fig1['simulate_wall_s']:.1f}")

    run = (
        "import json,time,resource; t=time.perf_counter(); from solver import parse_spec, simulate; "
        f"r=simulate(parse_spec(open({str(SPEC)!r}).read())); "
        "print(json.dumps({'first_result_s': time.perf_counter()-t, "
        "'max_rss_mb': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss/1024}))"
    )
    start = (
        "import json,time; t=time.perf_counter(); import solver; solver.warm_up(); "
        "print(json.dumps({'ready_s': time.perf_counter()-t}))"
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT), NUMBA_NUM_THREADS="1")
    with tempfile.TemporaryDirectory() as cache:
        cold_env = dict(env, NUMBA_CACHE_DIR=cache)
        wall_cold, out_cold = fresh_process(run, cold_env)
        wall_cached, out_cached = fresh_process(run, cold_env)
        _, out_ready = fresh_process(start, cold_env)
    cold, cached = json.loads(out_cold), json.loads(out_cached)
    print("start-up (fresh processes):")
    print(
        f"  cached start (import + warm_up, kernels ready): {json.loads(out_ready)['ready_s']:.2f} s"
    )
    print(
        f"  empty numba cache: first result after {cold['first_result_s']:.1f} s (process {wall_cold:.1f} s)"
    )
    print(
        f"  cached:            first result after {cached['first_result_s']:.2f} s (process {wall_cached:.1f} s)"
    )
    print(f"  peak memory of a paper-case process: {cached['max_rss_mb']:.0f} MB RSS")

    bench_c = ROOT / "benchmarks" / "bench_tissue_kernel.py"
    if bench_c.exists():
        print("tissue kernel against C (benchmarks/bench_tissue_kernel.py):")
        res = subprocess.run(
            [sys.executable, str(bench_c)], env=env, cwd=ROOT, capture_output=True, text=True
        )
        print("  " + (res.stdout.strip() or res.stderr.strip()).replace("\n", "\n  "))


if __name__ == "__main__":
    main()
