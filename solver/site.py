"""Impact-site geometry: the preset's radial bands and tissue stacks as a graded (r, z) mesh.

The body under the plate is axisymmetric about the impact point (PHYSICS.md 2.3). A preset
gives radial bands, each a stack of tissue layers from the surface (z = 0) inwards; the mesh
edges contain every band boundary and layer interface, so every tissue boundary is a mesh
line and the sensors read the elements and nodes at the places the preset names.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import SpecError

# Element sizes at mesh_scale 1 [A]: fine where the load enters, coarser far away; the
# convergence test (PHYSICS.md 5.8) checks that halving them changes the answers by < 2 %.
FINE_SIZE_M = 3.0e-3
COARSE_SIZE_M = 7.0e-3
FINE_RADIUS_M = 0.100
FINE_DEPTH_M = 0.080
# Bony layers are meshed two elements through their thickness: cortical bone's wave speed
# (3.1 km/s) sets the explicit step, and two elements keep distinct front and back elements
# for the sternum's pressure sensors [A].
BONY_TISSUES = ("sternum", "ribs")
BONY_ELEMENTS_THROUGH = 2


@dataclass
class Layer:
    tissue: str
    z_top_m: float
    z_bottom_m: float


@dataclass
class Band:
    name: str
    r_in_m: float
    r_out_m: float
    layers: list[Layer]


@dataclass
class SiteGeometry:
    radius_m: float
    depth_m: float
    bands: list[Band]
    sensors: dict[str, dict[str, Any]] = field(default_factory=dict)

    def band(self, name: str) -> Band:
        for b in self.bands:
            if b.name == name:
                return b
        raise KeyError(name)

    def tissue_at(self, r_m: float, z_m: float) -> str:
        for b in self.bands:
            if b.r_in_m <= r_m < b.r_out_m or (b is self.bands[-1] and r_m >= b.r_out_m):
                for layer in b.layers:
                    if layer.z_top_m <= z_m < layer.z_bottom_m:
                        return layer.tissue
                return b.layers[-1].tissue
        raise ValueError(f"r = {r_m} m lies outside the body")

    def tissue_indices(self, r_m: np.ndarray, z_m: np.ndarray, names: list[str]) -> np.ndarray:
        """``names.index(tissue_at(r, z))`` for arrays of points at once (int64), the same
        first-band, first-layer rule; ValueError if a point lies outside the body."""
        r = np.asarray(r_m, dtype=float)
        z = np.asarray(z_m, dtype=float)
        out = np.full(r.shape, -1, dtype=np.int64)
        todo = np.ones(r.shape, dtype=bool)
        for b in self.bands:
            in_band = todo & (b.r_in_m <= r) & (r < b.r_out_m)
            if b is self.bands[-1]:
                in_band |= todo & (r >= b.r_out_m)
            left = in_band.copy()
            for layer in b.layers:
                in_layer = left & (layer.z_top_m <= z) & (z < layer.z_bottom_m)
                if in_layer.any():
                    out[in_layer] = names.index(layer.tissue)
                left &= ~in_layer
            if left.any():
                out[left] = names.index(b.layers[-1].tissue)
            todo &= ~in_band
        if np.any(todo):
            raise ValueError(f"r = {float(r[todo][0])} m lies outside the body")
        return out


def build_geometry(
    site: dict[str, Any], params: dict[str, float], d0_mm: float | None
) -> SiteGeometry:
    """Bands and layers in metres from a site preset's ``body`` block and its parameters."""
    body = site["body"]
    radius = body["radius_mm"] * 1e-3
    depth = body["depth_mm"] * 1e-3

    def radius_of(word: str) -> float:
        if word == "axis":
            return 0.0
        if word == "edge":
            return radius
        return params[word] * 1e-3

    bands: list[Band] = []
    for spec_band in body["bands"]:
        r_in, r_out = radius_of(spec_band["r_from"]), radius_of(spec_band["r_to"])
        if not 0.0 <= r_in < r_out <= radius:
            raise SpecError(
                "impact_site",
                f"band '{spec_band['name']}' spans {r_in} to {r_out} m, not inside the body",
            )
        fixed = 0.0
        for _tissue, thick in spec_band["stack"]:
            if thick == "d0":
                if d0_mm is None:
                    raise SpecError("impact_site.muscle_d0_mm", "this site needs a muscle D0")
                fixed += d0_mm * 1e-3
            elif thick != "rest":
                fixed += float(thick) * 1e-3
        rest = depth - fixed
        if rest <= 0:
            raise SpecError(
                "impact_site.muscle_d0_mm",
                f"the layers of band '{spec_band['name']}' ({fixed * 1e3:.1f} mm) do not fit the "
                f"body's depth ({depth * 1e3:.1f} mm)",
            )
        z = 0.0
        layers = []
        for tissue, thick in spec_band["stack"]:
            if thick == "d0":
                t = d0_mm * 1e-3  # type: ignore[operator]
            elif thick == "rest":
                t = rest
            else:
                t = float(thick) * 1e-3
            layers.append(Layer(tissue, z, z + t))
            z += t
        bands.append(Band(spec_band["name"], r_in, r_out, layers))
    return SiteGeometry(radius, depth, bands, dict(body.get("sensors", {})))


def _graded_edges(
    breaks: list[float],
    fine: float,
    coarse: float,
    fine_until: float,
    sized: dict[tuple[float, float], float] | None = None,
) -> np.ndarray:
    """Edges through every break, each interval cut evenly at the local target size.

    ``sized`` gives a target size for intervals lying inside a named span (a, b).
    """
    pts = sorted(set(round(b, 9) for b in breaks))
    edges = [pts[0]]
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        mid = 0.5 * (a + b)
        # target size grows linearly from fine to coarse beyond fine_until
        grow = max(0.0, (mid - fine_until) / max(fine_until, 1e-9))
        size = min(coarse, fine * (1.0 + 1.5 * grow))
        for (lo, hi), span_size in (sized or {}).items():
            if lo - 1e-9 <= a and b <= hi + 1e-9:
                size = max(size, span_size)
        n = max(1, int(np.ceil((b - a) / size - 1e-9)))
        edges.extend(np.linspace(a, b, n + 1)[1:].tolist())
    return np.asarray(edges)


def mesh_edges(geom: SiteGeometry, mesh_scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Radial and depth edges (m) of the structured mesh at ``mesh_scale``."""
    r_breaks = (
        [0.0, geom.radius_m] + [b.r_in_m for b in geom.bands] + [b.r_out_m for b in geom.bands]
    )
    z_breaks = [0.0, geom.depth_m]
    for b in geom.bands:
        for layer in b.layers:
            z_breaks += [layer.z_top_m, layer.z_bottom_m]
    fine, coarse = FINE_SIZE_M * mesh_scale, COARSE_SIZE_M * mesh_scale
    bony = {
        (layer.z_top_m, layer.z_bottom_m): (layer.z_bottom_m - layer.z_top_m)
        / BONY_ELEMENTS_THROUGH
        * mesh_scale
        for b in geom.bands
        for layer in b.layers
        if layer.tissue in BONY_TISSUES
    }
    r = _graded_edges(r_breaks, fine, coarse, FINE_RADIUS_M)
    z = _graded_edges(z_breaks, fine, coarse, FINE_DEPTH_M, bony)
    return r, z
