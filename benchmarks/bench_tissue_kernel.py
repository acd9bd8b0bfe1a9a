"""C yardsticks: the tissue kernel and the 1D Lagrangian floor, numba against ``cc -O3``.

Two measurements, each in ns per element-cycle with the ratio numba / C:

- the tissue kernel ``tissue_forces`` against ``c_kernel/tissue_elastic.c``, the same element
  update (elastic law, Jaumann rotation, bulk viscosity q, hourglass control, energies, stable
  step) for the ELASTIC material on a 60 x 50 mesh of muscle (3000 elements) with a smooth
  velocity field, so that q and the hourglass forces are active. Both run ``calls`` updates in
  a compiled loop; the force vectors after one call are compared first (the C file is compiled
  with ``-ffp-contract=off``, so that its arithmetic is the kernel's and the forces agree
  bitwise);
- the floor of one element-cycle on this machine: ``c_kernel/lagrange1d.c`` (a 1D elastic
  column with bulk viscosity, the cheapest explicit Lagrangian update) against the same loop in
  numba (``lagrange1d_numba`` below).

The C files are compiled with ``cc -O3 -march=native`` into a temporary folder. The machine is
shared: the figures are medians of repeats taken in turn, and the ratios are the medians of the
per-repeat ratios.

Run from the repository root: ``PYTHONPATH=. .venv/bin/python benchmarks/bench_tissue_kernel.py``
"""

from __future__ import annotations

import solver  # noqa: F401  (first: it points numba's cache at the kernels' digest folder)

# isort: split
import ctypes
import math
import pathlib
import re
import shutil
import statistics
import subprocess
import tempfile
import time
from typing import Any

import numba
import numpy as np

from solver.kernels.ledger import N_SLOTS
from solver.kernels.tissue import tissue_forces
from solver.kernels.tissue_materials import (
    C_G,
    C_HG_BULK,
    C_K,
    C_RHO0,
    ELASTIC,
    N_HIST,
    material_row,
    material_table,
)
from solver.tissue_mesh import new_tissue_state, structured_mesh

C_DIR = pathlib.Path(__file__).parent / "c_kernel"
C_TISSUE = C_DIR / "tissue_elastic.c"
C_LAGRANGE = C_DIR / "lagrange1d.c"
C_FLAGS = ("-O3", "-march=native", "-ffp-contract=off")
WALL = time.perf_counter  # the 1D C program times itself by the wall clock


@numba.njit(cache=True, nogil=True)
def _repeat(n, x, v, conn, mat, table, stress, hist, hg, q1, q2, hgc, dt, f, led, ep, evm, st):
    out = 0.0
    for _ in range(n):
        out = tissue_forces(
            x, v, conn, mat, table, stress, hist, hg, q1, q2, hgc, dt, f, led, ep, evm, st
        )
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def lagrange1d_numba(ne, ns):
    """The loop of ``c_kernel/lagrange1d.c`` in numba: 1D elastic column, hypo-elastic
    pressure update and LS-DYNA bulk viscosity (Q1, Q2); returns the sum of the positions.
    The numpy error model, as the tissue kernels (no division-by-zero branches)."""
    nn = ne + 1
    length, rho0, kb, q1, q2 = 0.1, 1000.0, 2.2e9, 1.5, 0.06
    h = length / ne
    c = math.sqrt(kb / rho0)
    dt = 0.9 * h / c * 0.8
    x = np.empty(nn)
    v = np.zeros(nn)
    m = np.zeros(nn)
    s = np.zeros(ne)
    len0 = np.empty(ne)
    f = np.zeros(nn)
    for i in range(nn):
        x[i] = i * h
    for e in range(ne):
        len0[e] = h
        m[e] += 0.5 * rho0 * h
        m[e + 1] += 0.5 * rho0 * h
    for n in range(ns):
        t = n * dt
        v[0] = 10.0 * (t / 50e-6 if t < 50e-6 else 1.0)
        for i in range(nn):
            f[i] = 0.0
        for e in range(ne):
            le = x[e + 1] - x[e]
            rate = (v[e + 1] - v[e]) / le
            rho = rho0 * len0[e] / le
            s[e] += kb * rate * dt
            q = 0.0
            if rate < 0.0:
                q = rho * le * (q1 * le * rate * rate - q2 * c * rate)
            sig = s[e] - q
            f[e] += sig
            f[e + 1] -= sig
        for i in range(1, nn):
            v[i] += dt * f[i] / m[i]
        for i in range(nn):
            x[i] += dt * v[i]
    return x.sum()


def _compile(source: pathlib.Path, out: pathlib.Path, shared: bool) -> bool:
    cc = shutil.which("cc")
    if cc is None:
        return False
    extra = ["-shared", "-fPIC"] if shared else []
    subprocess.run([cc, *C_FLAGS, *extra, str(source), "-o", str(out), "-lm"], check=True)
    return True


def _tissue_problem():
    x0, conn = structured_mesh(np.linspace(0.0, 0.06, 61), np.linspace(0.0, 0.05, 51))
    table = material_table([material_row(ELASTIC)])
    mat = np.zeros(conn.shape[0], dtype=np.int64)
    r, z = x0[:, 0], x0[:, 1]
    v = np.column_stack([0.5 * np.sin(60.0 * r) * np.cos(40.0 * z), -2.0 * np.cos(50.0 * r)])
    x = x0 + 2e-8 * v
    return x0, x, v, conn, mat, table


def tissue_vs_c(repeats: int = 9, calls: int = 100) -> dict[str, Any]:
    """ns per element-cycle of ``tissue_forces`` and of its C version (module docstring)."""
    x0, x, v, conn, mat, table = _tissue_problem()
    ne = conn.shape[0]
    q1, q2, hgc, dt = 1.5, 0.06, 0.1, 1e-8
    row = table[0]
    s = new_tissue_state(x0, conn)
    f, led = np.zeros_like(x0), np.zeros(N_SLOTS)
    args = (x, v, conn, mat, table, s["stress"], s["hist"], s["hg"], q1, q2, hgc, dt, f, led,
            s["elem_pressure"], s["elem_vm"], s["status"])  # fmt: skip
    _repeat(1, *args)  # compile or load from the cache
    f_numba = f.copy()
    out: dict[str, Any] = {"elements": ne}
    with tempfile.TemporaryDirectory() as tmp:
        lib = pathlib.Path(tmp) / "libtissue_elastic.so"
        if not _compile(C_TISSUE, lib, shared=True):
            out["numba_ns"] = _median_ns(lambda: _repeat(calls, *args), repeats, calls * ne)
            return out
        fn = ctypes.CDLL(str(lib)).tissue_forces_elastic_repeat
        fn.restype = ctypes.c_double
        ptr, i64, dbl = ctypes.c_void_p, ctypes.c_int64, ctypes.c_double
        fn.argtypes = [i64, ptr, ptr, ptr, i64, dbl, dbl, dbl, dbl, ptr, ptr, i64, ptr, dbl, dbl,
                       dbl, dbl, ptr, ptr, ptr, ptr, ptr]  # fmt: skip
        sc, fc, ledc = new_tissue_state(x0, conn), np.zeros_like(x0), np.zeros(N_SLOTS)

        def p(a: np.ndarray) -> int:
            return a.ctypes.data

        def call_c(n: int) -> None:
            fn(n, p(x), p(v), p(conn), ne, row[C_RHO0], row[C_K], row[C_G], row[C_HG_BULK],
               p(sc["stress"]), p(sc["hist"]), N_HIST, p(sc["hg"]), q1, q2, hgc, dt, p(fc),
               p(ledc), p(sc["elem_pressure"]), p(sc["elem_vm"]), p(sc["status"]))  # fmt: skip

        call_c(1)
        out["max_force_difference"] = float(np.abs(fc - f_numba).max() / np.abs(f_numba).max())
        t_numba, t_c = [], []
        for _ in range(repeats):
            t_numba.append(_once(lambda: _repeat(calls, *args)) / (calls * ne) * 1e9)
            t_c.append(_once(lambda: call_c(calls)) / (calls * ne) * 1e9)
    out["numba_ns"] = statistics.median(t_numba)
    out["c_ns"] = statistics.median(t_c)
    out["ratio"] = statistics.median(a / b for a, b in zip(t_numba, t_c, strict=True))
    return out


def lagrange1d_vs_c(ne: int = 2000, ns: int = 20000, repeats: int = 3) -> dict[str, Any]:
    """ns per element-cycle of ``c_kernel/lagrange1d.c`` (run as a program) and its numba
    port; ``check`` compares their position sums (relative)."""
    lagrange1d_numba(10, 10)  # compile or load from the cache
    out: dict[str, Any] = {"elements": ne, "steps": ns}
    with tempfile.TemporaryDirectory() as tmp:
        exe = pathlib.Path(tmp) / "lagrange1d"
        have_c = _compile(C_LAGRANGE, exe, shared=False)
        t_numba, t_c = [], []
        check_numba = lagrange1d_numba(ne, ns)
        for _ in range(repeats):
            t_numba.append(_once(lambda: lagrange1d_numba(ne, ns), WALL) / (ne * ns) * 1e9)
            if have_c:
                text = subprocess.run(
                    [str(exe), str(ne), str(ns)], capture_output=True, text=True, check=True
                ).stdout
                ns_c = re.search(r"([0-9.]+) ns/element-cycle \(check ([-+0-9.e]+)\)", text)
                if ns_c:
                    t_c.append(float(ns_c.group(1)))
                    out["check"] = abs(float(ns_c.group(2)) / check_numba - 1.0)
    out["numba_ns"] = statistics.median(t_numba)
    if t_c:
        out["c_ns"] = statistics.median(t_c)
        out["ratio"] = out["numba_ns"] / out["c_ns"]
    return out


def _once(fn, clock=time.thread_time) -> float:
    """Time of one call of fn; by default CPU time (a shared machine's descheduling left out)."""
    t = clock()
    fn()
    return clock() - t


def _median_ns(fn, repeats: int, units: int) -> float:
    return statistics.median(_once(fn) for _ in range(repeats)) / units * 1e9


def format_yardstick(name: str, fig: dict[str, Any]) -> str:
    """One line: numba and C ns per element-cycle and their ratio."""
    if "c_ns" not in fig:
        return f"{name}: numba {fig['numba_ns']:.1f} ns/element-cycle (no C compiler: no C figure)"
    return (
        f"{name}: numba {fig['numba_ns']:.1f} ns/element-cycle, C (cc {' '.join(C_FLAGS)}) "
        f"{fig['c_ns']:.1f}, ratio numba/C {fig['ratio']:.2f}"
    )


def main() -> None:
    t = tissue_vs_c()
    print(format_yardstick(f"tissue kernel ({t['elements']} elastic elements)", t))
    if "max_force_difference" in t:
        print(
            f"  C vs numba forces after one call: max relative difference {t['max_force_difference']:.1e}"
        )
    ll = lagrange1d_vs_c()
    print(format_yardstick(f"1D Lagrangian floor ({ll['elements']} elements)", ll))
    if "check" in ll:
        print(f"  C vs numba position sums: relative difference {ll['check']:.1e}")


if __name__ == "__main__":
    main()
