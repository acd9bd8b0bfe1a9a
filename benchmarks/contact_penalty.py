"""How the body contact's penalty scale moves the outputs, on two meshes (issues 2, 4, 6).

Run from the repository root: ``.venv/bin/python benchmarks/contact_penalty.py [--scales ...]``.
For each ``solver.contact_penalty_scale`` s (``k = s M A / l``, ``kernels.contact``) it solves,
at mesh_scale 1 and 0.5:
- the paper's thorax case (``solver/data/paper_specs``): BFD peak, maximum compression and
  VClocal,max, with the coarse-against-fine difference (%);
- the same case with ``curvature_mismatch`` at a 350 mm chest: the RMS change of the BFD
  history it makes, in % of the baseline's BFD range (how strongly the mesh "sees" a
  sub-millimetre gap profile);
- the filling-block set-up: the filling's indentation.
A failed solve prints its SolverError in the cell. Asserts nothing; the figures are quoted in
docs/SOLVER.md ("Known limits"). About 25 s per scale on one core.
"""

from __future__ import annotations

import argparse
import sys
from importlib import resources
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from solver import SolverError, parse_spec, simulate  # noqa: E402
from solver.paper import PAPER_SPEC_FILES  # noqa: E402
from solver.spec import with_effects  # noqa: E402

MESHES = (1.0, 0.5)
CURVATURE = [("curvature_mismatch", {"chest_radius_mm": 350.0})]


def spec_of(setup: str, scale: float, mesh: float, effects=None):
    text = (
        resources.files("solver")
        .joinpath("data", "paper_specs", PAPER_SPEC_FILES[setup])
        .read_text()
    )
    spec = parse_spec(text)
    data = spec.model_dump(exclude_none=True)
    data["solver"].update(mesh_scale=mesh, contact_penalty_scale=scale)
    spec = parse_spec(data)
    return with_effects(spec, effects) if effects else spec


def figures(scale: float, mesh: float) -> dict[str, float | str]:
    out: dict[str, float | str] = {}
    try:
        base = simulate(spec_of("thorax", scale, mesh))
        curved = simulate(spec_of("thorax", scale, mesh, CURVATURE))
        bfd0 = base.histories[0].channels["bfd"]
        bfd1 = curved.histories[0].channels["bfd"]
        out["bfd_peak_mm"] = base.summary["bfd"]["peak_mm"]
        out["max_compression_mm"] = base.summary["vc_local"]["max_compression_mm"]
        out["vc_max_m_s"] = base.summary["vc_local"]["vc_max_m_s"]
        out["curvature_response_pct"] = float(
            100.0 * np.sqrt(np.mean((bfd1 - bfd0) ** 2)) / np.ptp(bfd0)
        )
    except SolverError as err:
        out["thorax"] = str(err)
    try:
        filling = simulate(spec_of("filling_block", scale, mesh))
        out["indentation_mm"] = filling.summary["bfd"]["indentation_mm"]
    except SolverError as err:
        out["indentation_mm"] = str(err)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description="Contact penalty scale against the outputs")
    ap.add_argument("--scales", type=float, nargs="+", default=[0.5, 1.0, 2.0, 4.0])
    args = ap.parse_args()
    simulate(spec_of("thorax", 0.5, 1.0))  # warm the numba cache
    keys = [
        "bfd_peak_mm",
        "max_compression_mm",
        "vc_max_m_s",
        "curvature_response_pct",
        "indentation_mm",
    ]
    print(f"{'s':>5} {'figure':<24} {'mesh 1':>12} {'mesh 0.5':>12} {'diff %':>8}")
    for scale in args.scales:
        rows = {mesh: figures(scale, mesh) for mesh in MESHES}
        for key in keys:
            a, b = rows[1.0].get(key, "-"), rows[0.5].get(key, "-")
            if isinstance(a, float) and isinstance(b, float):
                diff = f"{100.0 * (a - b) / b:+8.1f}"
                print(f"{scale:5.2f} {key:<24} {a:12.3f} {b:12.3f} {diff}")
            else:
                print(f"{scale:5.2f} {key:<24} {str(a)[:40]:>12} {str(b)[:40]:>12}")
        for mesh in MESHES:
            if "thorax" in rows[mesh]:
                print(f"{scale:5.2f} thorax at mesh {mesh}: {rows[mesh]['thorax']}")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
