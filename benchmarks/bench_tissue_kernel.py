"""Benchmark of the tissue kernel: ns per element-cycle of tissue_forces, numba against C.

Mesh: 60 x 50 = 3000 axisymmetric elements of muscle (ELASTIC), a smooth velocity field so
that q and the hourglass forces are active. The C version (benchmarks/c_kernel/
tissue_elastic.c, compiled here with ``cc -O2``) does the same element update for the
ELASTIC material only (elastic law + Jaumann rotation + q + hourglass + energies + step);
both are called n times in a compiled loop and the median of several repeats is printed,
with the ratio numba / C. The two force vectors are compared first (they must agree).

Run from the repository root: ``PYTHONPATH=. .venv/bin/python benchmarks/bench_tissue_kernel.py``
"""

from __future__ import annotations

import ctypes
import pathlib
import shutil
import subprocess
import tempfile
import time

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

C_SOURCE = pathlib.Path(__file__).parent / "c_kernel" / "tissue_elastic.c"


@numba.njit(cache=True, nogil=True)
def _repeat(n, x, v, conn, mat, table, stress, hist, hg, q1, q2, hgc, dt, f, led, ep, evm, st):
    out = 0.0
    for _ in range(n):
        out = tissue_forces(
            x, v, conn, mat, table, stress, hist, hg, q1, q2, hgc, dt, f, led, ep, evm, st
        )
    return out


def _problem():
    x0, conn = structured_mesh(np.linspace(0.0, 0.06, 61), np.linspace(0.0, 0.05, 51))
    table = material_table([material_row(ELASTIC)])
    mat = np.zeros(conn.shape[0], dtype=np.int64)
    r, z = x0[:, 0], x0[:, 1]
    v = np.column_stack([0.5 * np.sin(60.0 * r) * np.cos(40.0 * z), -2.0 * np.cos(50.0 * r)])
    x = x0 + 2e-8 * v
    return x0, x, v, conn, mat, table


def _build_c(workdir: pathlib.Path):
    cc = shutil.which("cc")
    if cc is None:
        return None
    lib = workdir / "libtissue_elastic.so"
    subprocess.run(
        [cc, "-O2", "-shared", "-fPIC", str(C_SOURCE), "-o", str(lib), "-lm"], check=True
    )
    so = ctypes.CDLL(str(lib))
    fn = so.tissue_forces_elastic_repeat
    fn.restype = ctypes.c_double
    ptr = ctypes.c_void_p
    i64, dbl = ctypes.c_int64, ctypes.c_double
    fn.argtypes = [i64, ptr, ptr, ptr, i64, dbl, dbl, dbl, dbl, ptr, ptr, i64, ptr, dbl, dbl,
                   dbl, dbl, ptr, ptr, ptr, ptr, ptr]  # fmt: skip
    return fn


def main(repeats: int = 7, calls: int = 300) -> None:
    x0, x, v, conn, mat, table = _problem()
    ne = conn.shape[0]
    q1, q2, hgc, dt = 1.5, 0.06, 0.1, 1e-8
    row = table[0]

    def fresh():
        s = new_tissue_state(x0, conn)
        return s, np.zeros_like(x0), np.zeros(N_SLOTS)

    s, f, led = fresh()
    args = (x, v, conn, mat, table, s["stress"], s["hist"], s["hg"], q1, q2, hgc, dt, f, led,
            s["elem_pressure"], s["elem_vm"], s["status"])  # fmt: skip
    _repeat(1, *args)  # compile / load cache
    f_numba = f.copy()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        _repeat(calls, *args)
        times.append(time.perf_counter() - t0)
    ns_numba = float(np.median(times)) / calls / ne * 1e9
    print(f"numba tissue_forces: {ns_numba:.1f} ns per element-cycle ({ne} elements)")

    with tempfile.TemporaryDirectory() as tmp:
        fn = _build_c(pathlib.Path(tmp))
        if fn is None:
            print("no C compiler (cc) found: C comparison skipped")
            return
        s, f, led = fresh()
        p = lambda a: a.ctypes.data  # noqa: E731

        def call(n):
            return fn(n, p(x), p(v), p(conn), ne, row[C_RHO0], row[C_K], row[C_G],
                      row[C_HG_BULK], p(s["stress"]), p(s["hist"]), N_HIST, p(s["hg"]), q1, q2,
                      hgc, dt, p(f), p(led), p(s["elem_pressure"]), p(s["elem_vm"]),
                      p(s["status"]))  # fmt: skip

        call(1)
        err = np.abs(f - f_numba).max() / np.abs(f_numba).max()
        print(f"C vs numba forces after one call: max relative difference {err:.1e}")
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            call(calls)
            times.append(time.perf_counter() - t0)
        ns_c = float(np.median(times)) / calls / ne * 1e9
    print(f"C (cc -O2, elastic + q + hourglass): {ns_c:.1f} ns per element-cycle")
    print(f"ratio numba / C: {ns_numba / ns_c:.2f}")


if __name__ == "__main__":
    main()
