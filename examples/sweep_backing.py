"""Which backing and ceramic keep the blunt trauma low for the least armour mass?

A Latin-hypercube sweep (``POST /v1/sweeps``) of the paper's case over the backing's thickness
(UHMWPE, ``armor.layers[1]``), the ceramic's thickness (SiC, ``armor.layers[0]``) and the
bullet's velocity, through ``service.client``. It prints the non-dominated designs on areal
density, back-face deformation and VClocal's AIS 4+ risk (all minimised), flags the designs
outside the envelope the presets were calibrated over, and saves the scatter matrix and the
Pareto front as PNG.

Against the service of ``make run`` (the key read from ``--key``, ``BABT_API_KEY`` or
``.babt_key``):

    .venv/bin/python examples/sweep_backing.py --designs 64 --out sweep_plots
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from service.client import Client
from service.client.command import api_key

HERE = Path(__file__).resolve().parent
BACKING = "armor.layers[1].thickness_mm"
CERAMIC = "armor.layers[0].thickness_mm"
VELOCITY = "projectile.velocity_m_s"
AXES = [
    {"path": BACKING, "range": {"min": 8.0, "max": 20.0}},
    {"path": CERAMIC, "range": {"min": 6.0, "max": 14.0}},
    {"path": VELOCITY, "range": {"min": 800.0, "max": 950.0}},
]
OBJECTIVES = ["/armor/areal_density_kg_m2", "/bfd/peak_mm", "/vc_local/risk/p_ais4_plus"]
OUTPUTS = [*OBJECTIVES, "/vc_local/vc_max_m_s", "/envelope/extrapolated"]


def base_spec(t_end_us: float | None, mesh_scale: float | None) -> dict[str, Any]:
    """The paper's case (examples/paper_b1.json), optionally shorter or coarser."""
    spec = json.loads((HERE / "paper_b1.json").read_text())
    spec.pop("name", None)
    if t_end_us is not None:
        spec["solver"]["t_end_us"] = t_end_us
    if mesh_scale is not None:
        spec["solver"]["mesh_scale"] = mesh_scale
    return spec


def _cell(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def print_front(front: Any, file: Any = sys.stdout) -> None:
    header = ["design", "backing_mm", "ceramic_mm", "velocity_m_s", "areal_kg_m2", "bfd_mm",
              "p_ais4_plus", "extrapolated"]  # fmt: skip
    rows = [
        [
            row.design,
            row.inputs[BACKING],
            row.inputs[CERAMIC],
            row.inputs[VELOCITY],
            *(row.outputs.get(p) for p in OBJECTIVES),
            row.outputs.get("/envelope/extrapolated"),
        ]
        for row in sorted(front.front, key=lambda r: r.outputs.get(OBJECTIVES[0]) or 0.0)
    ]
    table = [header, *[[_cell(v) for v in r] for r in rows]]
    widths = [max(len(r[i]) for r in table) for i in range(len(header))]
    for r in table:
        print("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)), file=file)


def run(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--designs", type=int, default=64, help="Latin-hypercube designs (64)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--url", default="http://127.0.0.1:8000")
    p.add_argument("--key", default=None, help="API key (default BABT_API_KEY or .babt_key)")
    p.add_argument("--out", type=Path, default=Path("sweep_backing"), help="folder of the PNGs")
    p.add_argument("--t-end-us", type=float, default=None, help="shorter runs (default 1600)")
    p.add_argument("--mesh-scale", type=float, default=None, help="coarser mesh (default 1)")
    p.add_argument("--timeout", type=float, default=3600.0, help="seconds to wait at most")
    args = p.parse_args(argv)
    key = api_key(args.key)
    if key is None:
        print("sweep_backing: no API key (--key, BABT_API_KEY or .babt_key)", file=sys.stderr)
        return 2

    with Client(args.url, key) as babt:
        sweep = babt.create_sweep(
            base_spec(args.t_end_us, args.mesh_scale),
            axes=AXES,
            design={"kind": "latin_hypercube", "n": args.designs, "seed": args.seed},
            name=f"backing x ceramic x velocity, {args.designs} designs",
            outputs=OUTPUTS,
        )
        print(f"sweep {sweep.id}: {sweep.designs_total} designs, {sweep.solves} solves")

        def show(s: Any) -> None:
            print(f"\r  {s.designs_done}/{s.designs_total} designs done", end="", file=sys.stderr)

        done = babt.wait_sweep(sweep, progress=show, timeout=args.timeout)
        print(file=sys.stderr)
        if done.status != "succeeded":
            print(f"sweep {done.id} {done.status}: {done.error}", file=sys.stderr)
            return 1
        front = babt.pareto(done, OBJECTIVES)
        extrapolated = sum(bool(r.outputs.get("/envelope/extrapolated")) for r in done.rows)
        print(
            f"{done.designs_done - done.designs_failed} designs succeeded, "
            f"{done.designs_failed} failed, {extrapolated} outside the calibrated envelope; "
            f"{len(front.front)} on the Pareto front of {front.designs_considered} "
            f"(minimising {', '.join(OBJECTIVES)}):"
        )
        print_front(front)
        args.out.mkdir(parents=True, exist_ok=True)
        for kind, pointers in (("scatter", OUTPUTS[:4]), ("pareto", OBJECTIVES)):
            path = args.out / f"{kind}.png"
            path.write_bytes(babt.sweep_plot(done, kind, pointers))  # type: ignore[arg-type]
            print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(run())
