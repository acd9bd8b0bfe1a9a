"""From an expanded spec to the arrays of one shot: projectile, laminate, tissue, contact, probes.

All choices happen here, in Python, as data: material rows, fixed-DOF masks, sensor indices,
effect parameters. The kernels never see a name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import presets
from .errors import SpecError
from .kernels import tissue_materials as tm
from .kernels.contact import contact_stable_dt
from .kernels.penetration import (
    init_penetration_state,
    normal_velocity,
    projectile_params,
)
from .plate_mesh import build_plate, equivalent_radius, plate_params
from .site import SiteGeometry, build_geometry, mesh_edges
from .spec import RIB_CAGE, ExpandedSpec
from .tissue_mesh import (
    axis_nodes,
    back_face_nodes,
    element_centroids,
    lumped_masses,
    structured_mesh,
    surface_nodes,
)

PLATE_SEGMENT_M = 2.5e-3  # laminate segment length at mesh_scale 1 [A]
CONTACT_DAMPING_RATIO = 0.1  # closing-only dashpot, fraction of critical [A]
HOURGLASS_COEFFICIENT = 0.1  # Flanagan-Belytschko stiffness coefficient (LS-DYNA QH) [L]

MODEL_IDS = {
    "elastic": tm.ELASTIC,
    "bone": tm.BONE,
    "cartilage": tm.CARTILAGE,
    "lung": tm.LUNG,
    "heart": tm.HEART,
}


@dataclass
class ShotModel:
    """Everything one shot's time loop reads and writes."""

    setup: str  # "thorax", "free_standing" or "filling_block"
    proj: np.ndarray
    proj_params: np.ndarray
    projectile_mass_kg: float
    plate: Any
    px: np.ndarray
    px0: np.ndarray
    pfix: np.ndarray
    half_thickness: float
    has_tissue: bool
    tx0: np.ndarray
    tconn: np.ndarray
    tmat: np.ndarray
    tmat_table: np.ndarray
    tissue_mass: np.ndarray
    tfix: np.ndarray
    tissue_names: list[str]
    elem_tissue: np.ndarray  # index into tissue_names per element
    surf: np.ndarray
    kc: np.ndarray
    cc: np.ndarray
    gap0: np.ndarray
    dt_contact: float
    probes: list[tuple[str, int, int]]  # (channel, probe kind, index)
    source: np.ndarray
    geometry: SiteGeometry | None
    d0_mm: float | None
    info: dict[str, Any] = field(default_factory=dict)
    # the CFC class D_local is filtered with before VClocal (None: unfiltered, RESULT.md)
    vc_filter_cfc: float | None = None
    # VClocal's reading (``vc_sampling``): its parameters and the muscle layer's (outer, inner)
    # node sets with their weights; empty without a thorax
    vc_reading: dict[str, Any] | None = None
    vc_node_sets: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    # plugin slot: compiled per-step source terms, each called between steps as
    # term(t, dt, params, px, pv, pf, tx, tv, tf, ledger) and adding forces (per radian) for the
    # next velocity update and its work to ledger[EXTERNAL]; see run_shot
    step_terms: list[tuple[Any, np.ndarray]] = field(default_factory=list)

    @property
    def n_elements(self) -> int:
        return int(self.tconn.shape[0]) if self.has_tissue else 0


def _param_values(d: dict[str, Any]) -> dict[str, float]:
    return {k: float(presets.value(v)) for k, v in d.items()}


def build_projectile(expanded: ExpandedSpec, velocity_m_s: float, obliquity_deg: float):
    proj = expanded.projectile
    pp = presets.parameters("projectiles", proj.preset)
    layers = expanded.armor.layers
    ceramic = layers[0]
    cer = presets.parameters("materials", ceramic.material)
    if "target_resistance_pa" not in cer:
        raise SpecError(
            "armor.layers[0].material", f"'{ceramic.material}' is not a strike-face ceramic"
        )
    mass = proj.mass_g * 1e-3
    params = projectile_params(
        mass=mass,
        diameter=proj.diameter_mm * 1e-3,
        rod_density=pp["rod_density_kg_m3"],
        flow_stress=pp["flow_stress_pa"],
        target_density=cer["density_kg_m3"],
        target_resistance=cer["target_resistance_pa"],
        ceramic_thickness=ceramic.thickness_mm * 1e-3,
        conoid_half_angle_deg=cer["conoid_half_angle_deg"],
        crack_speed=cer["crack_speed_m_s"],
        residual_length_fraction=pp["residual_length_fraction"],
        momentum_flux_factor=pp["momentum_flux_factor"],
    )
    v_n = normal_velocity(velocity_m_s, obliquity_deg)
    return init_penetration_state(params, mass, v_n), params, mass


def build_laminate(expanded: ExpandedSpec, mesh_scale: float, clamped: bool):
    layers = expanded.armor.layers
    if len(layers) < 2:
        raise SpecError("armor.layers", "need a strike face and a backing laminate")
    ceramic, back = layers[0], layers[-1]
    lam = presets.parameters("materials", back.material)
    if "drawin_flow_stress_pa" not in lam:
        raise SpecError(
            f"armor.layers[{len(layers) - 1}].material",
            f"'{back.material}' is not a backing laminate",
        )
    cer = presets.parameters("materials", ceramic.material)
    h = back.thickness_mm * 1e-3
    params = plate_params(
        h=h,
        rho=lam["density_kg_m3"],
        E1=lam["e1_pa"],
        E2=lam["e2_pa"],
        G12=lam["g12_pa"],
        nu12=lam["nu12"],
        G13=lam["g13_pa"],
        kappa=lam["shear_correction"],
        slip_stress=lam["drawin_flow_stress_pa"],
        slip_hardening=lam.get("drawin_hardening_pa", 0.0),
        fail_strain=lam["failure_strain"],
        bending_residual=lam["delaminated_bending_factor"],
        delamination_strength=lam["interlaminar_shear_strength_pa"],
        delamination_soften=lam["delamination_softening"],
        tile_modulus=cer.get("youngs_modulus_pa", 0.0),
        tile_poisson=cer.get("poisson_ratio", 0.0),
        tile_shear_modulus=cer.get("shear_modulus_pa", 0.0),
    )
    radius = equivalent_radius(back.width_mm * 1e-3, back.height_mm * 1e-3)
    n_seg = max(8, int(math.ceil(radius / (PLATE_SEGMENT_M * mesh_scale))))
    # ceramic layers between strike face and backing add mass too (their thickness summed)
    cer_mu = sum(
        layer.thickness_mm * 1e-3 * presets.parameters("materials", layer.material)["density_kg_m3"]
        for layer in layers[:-1]
    )
    cer_rho = cer["density_kg_m3"]
    # the struck tile: its own size, or the whole strike face when it is one piece
    tile = ceramic.tile_mm or math.sqrt(ceramic.width_mm * ceramic.height_mm)
    plate = build_plate(
        radius=radius,
        n_segments=n_seg,
        params=params,
        ceramic_thickness=cer_mu / cer_rho,
        ceramic_density=cer_rho,
        ceramic_radius=equivalent_radius(ceramic.width_mm * 1e-3, ceramic.height_mm * 1e-3),
        tile_thickness=ceramic.thickness_mm * 1e-3 if "youngs_modulus_pa" in cer else 0.0,
        tile_radius=equivalent_radius(tile * 1e-3, tile * 1e-3),
    )
    n = plate.n_nodes
    pfix = np.zeros((n, 3))
    pfix[0, 0] = 1.0  # symmetry: no radial motion on the axis
    pfix[0, 2] = 1.0  # and no rotation
    if clamped:
        pfix[-1, :] = 1.0  # rigid frame holds the edge
    return plate, pfix, h


def tissue_rows(site: dict[str, Any], overrides: dict[str, str]) -> tuple[list[str], np.ndarray]:
    """Material rows of the site's tissues, after ``impact_site.materials`` overrides."""
    tissues = site["tissues"]
    mapping = {name: name for name in tissues}
    for tissue, material in overrides.items():
        targets = RIB_CAGE if tissue == "rib_cage" else (tissue,)
        if material not in tissues:
            raise SpecError("impact_site.materials", f"this site has no tissue '{material}'")
        for t in targets:
            if t in mapping:
                mapping[t] = material
    names = list(tissues)
    rows = []
    for name in names:
        src = tissues[mapping[name]]
        rows.append(tm.material_row(MODEL_IDS[src["model"]], **_param_values(src["params"])))
    return names, tm.material_table(rows)


def build_tissue(site: dict[str, Any], expanded: ExpandedSpec, mesh_scale: float):
    d0 = expanded.impact_site.muscle_d0_mm
    geom = build_geometry(site, _param_values(site.get("parameters", {})), d0)
    r_edges, z_edges = mesh_edges(geom, mesh_scale)
    x0, conn = structured_mesh(r_edges, z_edges)
    names, table = tissue_rows(site, expanded.impact_site.materials)
    cen = element_centroids(x0, conn)
    elem_tissue = geom.tissue_indices(cen[:, 0], cen[:, 1], names)
    mat = elem_tissue.copy()  # one material row per tissue name
    mass = lumped_masses(x0, conn, tm.element_density(mat, table))
    fix = np.zeros_like(x0)
    fix[axis_nodes(x0), 0] = 1.0
    fix[back_face_nodes(x0), :] = 1.0
    return geom, x0, conn, names, table, mat, elem_tissue, mass, fix


def contact_arrays(x0, conn, mat, table, mass, gap_extra_m: float, penalty_scale: float):
    """Contact arrays of the body's surface nodes: ids, penalty stiffness, dashpot, gap, step.

    Penalty ``k = s M A / l`` (``kernels.contact``): ``s`` = ``penalty_scale`` (the spec's
    ``solver.contact_penalty_scale``), M the surface element's wave modulus K + 4G/3, A the
    node's tributary area (per radian), l the surface element's depth. The surface node's
    contact step ``2 sqrt(m/k)`` then scales as ``1/sqrt(s)``: with ``m = rho A l / 2`` it is
    ``2 l / (c sqrt(2 s))``, the element's own ``l/c`` at s = 2 [A].
    """
    surf = surface_nodes(x0)
    r = x0[surf, 0]
    edges = np.concatenate([[0.0], 0.5 * (r[1:] + r[:-1]), [r[-1]]])
    area = 0.5 * (edges[1:] ** 2 - edges[:-1] ** 2)  # tributary int r dr per radian
    # modulus and depth of the surface element under each node
    cen = element_centroids(x0, conn)
    top = np.where(np.isclose(cen[:, 1], cen[:, 1].min()))[0]
    top = top[np.argsort(cen[top, 0])]
    modulus = tm.wave_modulus0(table)[mat[top]]
    depth = np.abs(x0[conn[top, 3], 1] - x0[conn[top, 0], 1])
    depth = np.where(depth > 0, depth, np.abs(x0[conn[top, 2], 1] - x0[conn[top, 1], 1]))
    node_mod = np.empty(len(surf))
    node_depth = np.empty(len(surf))
    for k, rk in enumerate(r):
        e = min(np.searchsorted(cen[top, 0], rk), len(top) - 1)
        node_mod[k] = modulus[e]
        node_depth[k] = depth[e]
    kc = penalty_scale * node_mod * area / node_depth
    cc = 2.0 * CONTACT_DAMPING_RATIO * np.sqrt(kc * mass[surf])
    gap0 = np.full(len(surf), gap_extra_m)
    return (
        surf.astype(np.int64),
        kc,
        cc,
        gap0,
        float(contact_stable_dt(kc, surf.astype(np.int64), mass)),
    )
