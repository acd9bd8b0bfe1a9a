"""VClocal under mesh refinement on the paper's case (PHYSICS.md 5.8). Prints figures;
asserts nothing.

Run from the repository root:
``.venv/bin/python benchmarks/vc_convergence.py [--scales 1 0.5 0.35] [--contact-damping Z]``.

For each mesh_scale: the BFD peak, the contract reading's maximum compression and VClocal,max
(``/vc_local``: node-set means sampled by the solver), and the axis pair's VClocal,max read
four ways from its D_local history (``solver.outputs.vc_local``): unfiltered at any instant,
only at compressing instants (D_local > 0 and dD_local/dt > 0), and after the SAE J211-1 CFC
1000 and 600 filters; then the
peak compression rate and the peak velocities of the muscle's outer surface node and of the
laminate's back face on the axis, from first contact to 300 us, with the RMS of their
difference. ``--contact-damping`` replaces the contact's closing-only dashpot ratio
(``solver.assembly.CONTACT_DAMPING_RATIO``, 0.1 stored) for the run, to measure how much of
the spread is the surface node rebounding off the penalty contact. ``--laminate-factor F``
scales the laminate's segment length (``solver.assembly.PLATE_SEGMENT_M``) and
``--inner-refine R_MM Z_MM`` halves the tissue's elements inside r < R_MM and z < Z_MM (so at
every radius for the depth: the tissue mesh is structured), both at every mesh_scale, to
measure where the refinement has to go (docs/SOLVER.md, known limits). Mesh 0.25 takes about
45 s, 0.35 about 15 s, 0.5 about 5 s on one core.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from solver import assembly, parse_spec, simulate  # noqa: E402
from solver.outputs.vc_local import (  # noqa: E402
    compression_history,
    compression_rate,
    vc_local_history,
)

SPEC = ROOT / "examples" / "paper_b1.json"
EARLY_US = 300  # the contact phase over which the surface node and the back face are compared


def vc_readings(hist, d0_mm: float) -> dict[str, float]:
    """VClocal,max (m/s) read from one history: raw, compressing instants only, CFC 1000, 600."""
    out = {}
    for label, cfc in (("raw", None), ("cfc1000", 1000.0), ("cfc600", 600.0)):
        vc = vc_local_history(hist, d0_mm, cfc)
        out[label] = float(np.max(vc))
        if cfc is None:
            d = compression_history(hist)
            rate = compression_rate(d, hist.dt_s)
            out["raw_compressing"] = float(np.max(np.where((d > 0) & (rate > 0), vc, 0.0)))
            out["rate_max_m_s"] = float(np.max(rate))
    return out


def surface_figures(hist) -> dict[str, float]:
    """Peak velocities (m/s) of the muscle's outer surface node and the laminate's back face
    on the axis over the first EARLY_US, and the RMS of their difference."""
    n = min(hist.n, int(round(EARLY_US * 1e-6 / hist.dt_s)) + 1)
    outer = np.gradient(np.asarray(hist.channels["muscle.outer.disp"], dtype=float), hist.dt_s)
    plate = np.asarray(hist.channels["plate.back_velocity"], dtype=float)
    return {
        "outer_v_max": float(outer[:n].max()),
        "plate_v_max": float(plate[:n].max()),
        "rel_rms": float(np.sqrt(np.mean((outer[:n] - plate[:n]) ** 2))),
    }


def run(scale: float) -> dict[str, float]:
    data = json.loads(SPEC.read_text())
    data["solver"]["mesh_scale"] = scale
    t = time.perf_counter()
    result = simulate(parse_spec(data))
    wall = time.perf_counter() - t
    s, hist = result.summary, result.histories[0]
    return {
        "scale": scale,
        "wall_s": wall,
        "bfd_mm": s["bfd"]["peak_mm"],
        "compression_mm": s["vc_local"]["max_compression_mm"],
        "vc_reading_m_s": s["vc_local"]["vc_max_m_s"],
        **vc_readings(hist, s["vc_local"]["d0_mm"]),
        **surface_figures(hist),
    }


def halved_inside(edges: np.ndarray, limit_m: float) -> np.ndarray:
    """``edges`` with every interval that ends at or inside ``limit_m`` split in two."""
    out = [float(edges[0])]
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        if hi <= limit_m + 1e-9:
            out.append(0.5 * (lo + hi))
        out.append(float(hi))
    return np.asarray(out)


def refine_inner(r_mm: float, z_mm: float) -> None:
    """Make the solver's tissue mesh halve its elements inside r < r_mm and z < z_mm."""
    edges = assembly.mesh_edges

    def patched(geom, mesh_scale):
        r, z = edges(geom, mesh_scale)
        return halved_inside(r, 1e-3 * r_mm), halved_inside(z, 1e-3 * z_mm)

    assembly.mesh_edges = patched


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scales", type=float, nargs="+", default=[1.0, 0.5, 0.35])
    ap.add_argument("--contact-damping", type=float, default=None)
    ap.add_argument("--laminate-factor", type=float, default=1.0)
    ap.add_argument("--inner-refine", type=float, nargs=2, metavar=("R_MM", "Z_MM"))
    args = ap.parse_args()
    if args.contact_damping is not None:
        assembly.CONTACT_DAMPING_RATIO = args.contact_damping
    assembly.PLATE_SEGMENT_M *= args.laminate_factor
    if args.inner_refine:
        refine_inner(*args.inner_refine)
    print(
        f"contact damping ratio {assembly.CONTACT_DAMPING_RATIO} (closing-only), laminate "
        f"segment {1e3 * assembly.PLATE_SEGMENT_M:.3g} mm at mesh_scale 1, inner refinement "
        f"{args.inner_refine or 'none'} (mm)"
    )
    cols = [
        ("scale", "{:.2f}"),
        ("bfd_mm", "{:.3f}"),
        ("compression_mm", "{:.3f}"),
        ("vc_reading_m_s", "{:.2f}"),
        ("raw", "{:.2f}"),
        ("raw_compressing", "{:.2f}"),
        ("cfc1000", "{:.2f}"),
        ("cfc600", "{:.2f}"),
        ("rate_max_m_s", "{:.1f}"),
        ("outer_v_max", "{:.1f}"),
        ("plate_v_max", "{:.1f}"),
        ("rel_rms", "{:.1f}"),
        ("wall_s", "{:.1f}"),
    ]
    print("  ".join(f"{c:>15s}" for c, _ in cols))
    rows = []
    for scale in args.scales:
        row = run(scale)
        rows.append(row)
        print("  ".join(f"{fmt.format(row[c]):>15s}" for c, fmt in cols), flush=True)
    ref = rows[-1]
    print(f"differences from the finest (mesh_scale {ref['scale']}), %:")
    for row in rows[:-1]:
        diffs = {
            c: 100.0 * (row[c] - ref[c]) / ref[c]
            for c in (
                "bfd_mm",
                "compression_mm",
                "vc_reading_m_s",
                "raw",
                "raw_compressing",
                "cfc1000",
                "cfc600",
            )
        }
        print(f"  {row['scale']:.2f}: " + ", ".join(f"{c} {v:+.1f}" for c, v in diffs.items()))


if __name__ == "__main__":
    main()
