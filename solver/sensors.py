"""Where each history channel of RESULT.md is read: probes on the laminate, tissue and rod.

The thorax preset names its sensor places (band, radius, tissue, depth); here they become
element and node indices. Elements "at the impact point" are those of the first mesh column
(r just off the axis); ring sensors (sternum, heart, left lung) read the band's middle radius.
An accelerometer is a node velocity differentiated on the output grid (post-processing).
"""

from __future__ import annotations

import numpy as np

from .kernels import timeloop as tl
from .kernels.penetration import PS_L, PS_V
from .site import SiteGeometry
from .tissue_mesh import element_at

AXIS_R_M = 1.0e-5  # "at the impact point": inside the first element column
EPS_Z_M = 1.0e-5


def _node_near(x0: np.ndarray, r: float, z: float) -> int:
    return int(np.argmin((x0[:, 0] - r) ** 2 + (x0[:, 1] - z) ** 2))


def _layer(geom: SiteGeometry, band: str, tissue: str):
    for layer in geom.band(band).layers:
        if layer.tissue == tissue:
            return layer
    raise KeyError(f"band '{band}' has no {tissue} layer")


def _band_r(geom: SiteGeometry, band: str, where) -> float:
    b = geom.band(band)
    if where == "mid":
        return 0.5 * (b.r_in_m + b.r_out_m)
    return max(float(where) * 1e-3, AXIS_R_M) if float(where) == 0.0 else float(where) * 1e-3


def plate_probes() -> list[tuple[str, int, int]]:
    return [
        ("bfd", tl.PR_PLATE_DISP_W, 0),
        ("plate.back_velocity", tl.PR_PLATE_VEL_W, 0),
        ("projectile.velocity", tl.PR_PROJECTILE, PS_V),
        ("projectile.length", tl.PR_PROJECTILE, PS_L),
    ]


def thorax_probes(
    geom: SiteGeometry, x0: np.ndarray, conn: np.ndarray
) -> list[tuple[str, int, int]]:
    """Probes of the thorax channels of RESULT.md (plus velocities for the accelerometer)."""
    out: list[tuple[str, int, int]] = []

    def elem(r: float, z: float) -> int:
        return element_at(x0, conn, r, z)

    def layer_probes(
        prefix: str, band: str, tissue: str, r: float, *, front_back=True, stress=True
    ):
        lay = _layer(geom, band, tissue)
        rr = max(r, AXIS_R_M)
        if front_back:
            out.append(
                (f"{prefix}.front.pressure", tl.PR_TISSUE_PRESSURE, elem(rr, lay.z_top_m + EPS_Z_M))
            )
            out.append(
                (
                    f"{prefix}.back.pressure",
                    tl.PR_TISSUE_PRESSURE,
                    elem(rr, lay.z_bottom_m - EPS_Z_M),
                )
            )
        if stress:
            mid = 0.5 * (lay.z_top_m + lay.z_bottom_m)
            out.append((f"{prefix}.stress", tl.PR_TISSUE_VM, elem(rr, mid)))
        node = _node_near(x0, r, lay.z_top_m)
        out.append((f"{prefix}.disp", tl.PR_TISSUE_DISP_Z, node))
        return lay, node

    muscle_c = _layer(geom, "costal", "muscle")
    out.append(("muscle.outer.disp", tl.PR_TISSUE_DISP_Z, _node_near(x0, 0.0, muscle_c.z_top_m)))
    out.append(("muscle.inner.disp", tl.PR_TISSUE_DISP_Z, _node_near(x0, 0.0, muscle_c.z_bottom_m)))
    # costal cartilage at the impact point; rib.stress is its element there (the paper's choice)
    lay, _ = layer_probes("costal_cartilage", "costal", "costal_cartilage", 0.0)
    out.append(
        ("rib.stress", tl.PR_TISSUE_VM, elem(AXIS_R_M, 0.5 * (lay.z_top_m + lay.z_bottom_m)))
    )
    out.append(
        (
            "costal_soft.front.pressure",
            tl.PR_TISSUE_PRESSURE,
            elem(AXIS_R_M, muscle_c.z_top_m + EPS_Z_M),
        )
    )
    out.append(
        (
            "costal_soft.back.pressure",
            tl.PR_TISSUE_PRESSURE,
            elem(AXIS_R_M, muscle_c.z_bottom_m - EPS_Z_M),
        )
    )
    # sternum ring
    r_st = _band_r(geom, "sternal", "mid")
    lay, node = layer_probes("sternum", "sternal", "sternum", r_st)
    out.append(("sternum.velocity", tl.PR_TISSUE_VEL_Z, node))
    muscle_s = _layer(geom, "sternal", "muscle")
    out.append(
        (
            "sternum_soft.front.pressure",
            tl.PR_TISSUE_PRESSURE,
            elem(r_st, muscle_s.z_top_m + EPS_Z_M),
        )
    )
    out.append(
        (
            "sternum_soft.back.pressure",
            tl.PR_TISSUE_PRESSURE,
            elem(r_st, muscle_s.z_bottom_m - EPS_Z_M),
        )
    )
    # organs: PVDF-like sensors a few mm into the organ's front
    for name, sensor in geom.sensors.items():
        if "tissue" not in sensor:
            continue
        lay = _layer(geom, sensor["band"], sensor["tissue"])
        r = _band_r(geom, sensor["band"], sensor["r_mm"])
        z = min(lay.z_top_m + sensor.get("depth_into_mm", 5.0) * 1e-3, lay.z_bottom_m - EPS_Z_M)
        e = elem(max(r, AXIS_R_M), z)
        out.append((f"{name}.pressure", tl.PR_TISSUE_PRESSURE, e))
        if name != "left_lung":
            out.append((f"{name}.stress", tl.PR_TISSUE_VM, e))
        out.append((f"{name}.disp", tl.PR_TISSUE_DISP_Z, _node_near(x0, r, lay.z_top_m)))
    return out


def block_probes(x0: np.ndarray) -> list[tuple[str, int, int]]:
    """The filling block's surface at the impact point (indentation)."""
    return [("filling.surface.disp", tl.PR_TISSUE_DISP_Z, _node_near(x0, 0.0, 0.0))]
