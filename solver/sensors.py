"""Where each history channel of RESULT.md is read: probes on the laminate, tissue and rod.

The thorax preset names its sensor places (band, radius, tissue, depth). A sensor sits at a
fixed place on the body, given here as a planar position relative to the first impact point:
the costal-cartilage and right-lung sensors at the first impact point, the sternum ring's
sensors (and the heart behind it) at the sternal band's middle radius on the medial side
(-x), the left lung at the left band's middle radius on the medial side [A]. A later shot of a
sequence is modelled axisymmetric about its own impact point, so a sensor is read at its
distance from that point, in the band of that radius when the band has the sensor's tissue,
else in the nearest band that has it (the re-centred anatomy is an approximation; see
``solver/sequence.py``). The muscle layer's outer and inner surfaces (VClocal) and
``rib.stress`` (the costal-cartilage element at the impact point, the paper's choice) are
read at the current impact point. An accelerometer is a node velocity differentiated on the
output grid (post-processing).
"""

from __future__ import annotations

import math

import numpy as np

from .kernels import timeloop as tl
from .kernels.penetration import PS_L, PS_V
from .site import Band, Layer, SiteGeometry
from .tissue_mesh import element_at, element_centroids

AXIS_R_M = 1.0e-5  # "at the impact point": inside the first element column
EPS_Z_M = 1.0e-5
EDGE_M = 1.0e-4  # keep a clipped radius inside its band


def _node_near(x0: np.ndarray, r: float, z: float) -> int:
    return int(np.argmin((x0[:, 0] - r) ** 2 + (x0[:, 1] - z) ** 2))


def _layer_in(band: Band, tissue: str) -> Layer | None:
    for layer in band.layers:
        if layer.tissue == tissue:
            return layer
    return None


def _band_mid(geom: SiteGeometry, band: str) -> float:
    b = geom.band(band)
    return 0.5 * (b.r_in_m + b.r_out_m)


def locate(geom: SiteGeometry, tissue: str, r: float) -> tuple[float, Layer]:
    """The radius and layer where a sensor of ``tissue`` at distance ``r`` is read."""
    best: tuple[float, float, Layer] | None = None
    for b in geom.bands:
        layer = _layer_in(b, tissue)
        if layer is None:
            continue
        lo, hi = b.r_in_m + (EDGE_M if b.r_in_m > 0 else 0.0), b.r_out_m - EDGE_M
        rr = min(max(r, lo), hi)
        miss = abs(rr - r)
        if best is None or miss < best[0]:
            best = (miss, rr, layer)
    if best is None:
        raise KeyError(f"the site has no {tissue}")
    return max(best[1], AXIS_R_M), best[2]


def sensor_positions(geom: SiteGeometry) -> dict[str, tuple[float, float]]:
    """Planar sensor positions (m) relative to the first impact point."""
    st = _band_mid(geom, "sternal")
    left = _band_mid(geom, "left")
    return {
        "costal_cartilage": (0.0, 0.0),
        "costal_soft": (0.0, 0.0),
        "right_lung": (0.0, 0.0),
        "sternum": (-st, 0.0),
        "sternum_soft": (-st, 0.0),
        "heart": (-st, 0.0),
        "left_lung": (-left, 0.0),
    }


def plate_probes() -> list[tuple[str, int, int]]:
    return [
        ("bfd", tl.PR_PLATE_DISP_W, 0),
        ("plate.back_velocity", tl.PR_PLATE_VEL_W, 0),
        ("projectile.velocity", tl.PR_PROJECTILE, PS_V),
        ("projectile.length", tl.PR_PROJECTILE, PS_L),
    ]


def thorax_probes(
    geom: SiteGeometry,
    x0: np.ndarray,
    conn: np.ndarray,
    offset_xy_m: tuple[float, float] = (0.0, 0.0),
) -> list[tuple[str, int, int]]:
    """Probes of the thorax channels of RESULT.md for a shot at ``offset_xy_m`` from the first."""
    out: list[tuple[str, int, int]] = []
    pos = sensor_positions(geom)

    centroids = element_centroids(x0, conn)

    def elem(r: float, z: float) -> int:
        return element_at(x0, conn, r, z, centroids)

    def radius(name: str) -> float:
        px, py = pos[name]
        return math.hypot(px - offset_xy_m[0], py - offset_xy_m[1])

    def front_back(prefix: str, tissue: str, r: float) -> Layer:
        rr, lay = locate(geom, tissue, r)
        out.append(
            (f"{prefix}.front.pressure", tl.PR_TISSUE_PRESSURE, elem(rr, lay.z_top_m + EPS_Z_M))
        )
        out.append(
            (f"{prefix}.back.pressure", tl.PR_TISSUE_PRESSURE, elem(rr, lay.z_bottom_m - EPS_Z_M))
        )
        return lay

    def disp_and_stress(prefix: str, tissue: str, r: float, *, stress: bool = True) -> int:
        rr, lay = locate(geom, tissue, r)
        if stress:
            mid = 0.5 * (lay.z_top_m + lay.z_bottom_m)
            out.append((f"{prefix}.stress", tl.PR_TISSUE_VM, elem(rr, mid)))
        node = _node_near(x0, rr if rr > AXIS_R_M else 0.0, lay.z_top_m)
        out.append((f"{prefix}.disp", tl.PR_TISSUE_DISP_Z, node))
        return node

    # VClocal at the current impact point
    _, muscle = locate(geom, "muscle", 0.0)
    out.append(("muscle.outer.disp", tl.PR_TISSUE_DISP_Z, _node_near(x0, 0.0, muscle.z_top_m)))
    out.append(("muscle.inner.disp", tl.PR_TISSUE_DISP_Z, _node_near(x0, 0.0, muscle.z_bottom_m)))
    _, cart = locate(geom, "costal_cartilage", 0.0)
    mid = 0.5 * (cart.z_top_m + cart.z_bottom_m)
    out.append(("rib.stress", tl.PR_TISSUE_VM, elem(AXIS_R_M, mid)))
    # fixed sensors
    front_back("costal_cartilage", "costal_cartilage", radius("costal_cartilage"))
    disp_and_stress("costal_cartilage", "costal_cartilage", radius("costal_cartilage"))
    front_back("costal_soft", "muscle", radius("costal_soft"))
    front_back("sternum", "sternum", radius("sternum"))
    node = disp_and_stress("sternum", "sternum", radius("sternum"))
    out.append(("sternum.velocity", tl.PR_TISSUE_VEL_Z, node))
    front_back("sternum_soft", "muscle", radius("sternum_soft"))
    # organs: PVDF-like sensors a few mm into the organ's front
    for name, sensor in geom.sensors.items():
        if "tissue" not in sensor or name not in pos:
            continue
        rr, lay = locate(geom, sensor["tissue"], radius(name))
        z = min(lay.z_top_m + sensor.get("depth_into_mm", 5.0) * 1e-3, lay.z_bottom_m - EPS_Z_M)
        e = elem(rr, z)
        out.append((f"{name}.pressure", tl.PR_TISSUE_PRESSURE, e))
        if name != "left_lung":
            out.append((f"{name}.stress", tl.PR_TISSUE_VM, e))
        out.append((f"{name}.disp", tl.PR_TISSUE_DISP_Z, _node_near(x0, rr, lay.z_top_m)))
    return out


def block_probes(x0: np.ndarray) -> list[tuple[str, int, int]]:
    """The filling block's surface at the impact point (indentation)."""
    return [("filling.surface.disp", tl.PR_TISSUE_DISP_Z, _node_near(x0, 0.0, 0.0))]
