"""Typed state of the explicit integrator: one NamedTuple of arrays per subsystem.

``kernels.timeloop.advance(n_steps, clock, projectile, laminate, contact, body, sources,
energy, recorder)`` takes these; numba compiles them as tuples, so a field is read by name
inside the kernels and the argument list does not grow with a new subsystem (a new subsystem
is a new state type, its kernels and one call in ``evaluate_forces``). A subsystem that is
absent from a run (no body on the free stand, no laminate and projectile in a tissue-only
verification case) is its empty state (``active`` False), so every case runs the one loop.

All arrays are float64 and C-contiguous unless an integer type is named; lengths per radian
for the axisymmetric subsystems (PHYSICS.md 0). Fixed degrees of freedom are masks holding
1.0 where the velocity is prescribed (``prescribed_velocity``, zero for a support).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .kernels import ledger as lg
from .kernels import plate as plate_kernel
from .kernels import timeloop as tl
from .kernels.penetration import N_PEN_PARAMS, N_PEN_STATE
from .kernels.tissue_materials import N_COLS as N_MATERIAL_COLUMNS
from .kernels.tissue_materials import N_HIST, element_density
from .tissue_mesh import lumped_masses, new_tissue_state


class ProjectileState(NamedTuple):
    """Eroding rod against the strike face (``kernels.penetration``: PS_* and PP_* slots)."""

    state: np.ndarray  # (N_PEN_STATE,) velocity, length, depth, phase, ...
    params: np.ndarray  # (N_PEN_PARAMS,) densities, strengths, conoid geometry
    active: bool


class LaminateState(NamedTuple):
    """Axisymmetric Mindlin membrane-shell of the backing laminate (``kernels.plate``)."""

    reference_radius: np.ndarray  # (n,) r of each node in the flat reference
    position: np.ndarray  # (n, 2) current (r, w) of the mid-surface
    initial_position: np.ndarray  # (n, 2)
    rotation: np.ndarray  # (n,) psi, the normal's rotation
    velocity: np.ndarray  # (n, 2) at the half step
    rotation_rate: np.ndarray  # (n,)
    mass: np.ndarray  # (n,) lumped, per radian
    rotary_inertia: np.ndarray  # (n,)
    fixed: np.ndarray  # (n, 3) masks of r, w, psi
    prescribed_velocity: np.ndarray  # (n, 3) velocity of a fixed degree of freedom
    segment_state: np.ndarray  # (n-1, N_SEG) strains, slip, damage (``plate_mesh``)
    params: np.ndarray  # (N_PARAMS,) moduli, strengths
    force: np.ndarray  # (n, 2) total nodal force
    rod_force: np.ndarray  # (n, 2) the conoid's load alone (its work is booked apart)
    held_force: np.ndarray  # (n, 2) contact and source forces, held over the sub-steps
    moment: np.ndarray  # (n,)
    segment_output: np.ndarray  # (n-1, N_SEG_OUT) per-segment outputs of the last call
    half_thickness: float  # m: the back face is the mid-surface offset by this
    damping_alpha: float  # 1/s, mass-proportional damping (dynamic relaxation only)
    active: bool


class ContactState(NamedTuple):
    """Push-only penalty contact of the back face with the body's surface nodes."""

    surface_nodes: np.ndarray  # (k,) int64 body node ids
    stiffness: np.ndarray  # (k,) N/m per radian
    damping: np.ndarray  # (k,) N s/m per radian, closing only
    gap: np.ndarray  # (k,) initial gap subtracted from the overlap
    potential: np.ndarray  # (1,) stored penalty energy at the last call


class BodyState(NamedTuple):
    """2D axisymmetric Lagrangian body mesh (``kernels.tissue``)."""

    position: np.ndarray  # (nn, 2) (r, z)
    initial_position: np.ndarray  # (nn, 2)
    velocity: np.ndarray  # (nn, 2) at the half step
    mass: np.ndarray  # (nn,) lumped, per radian
    fixed: np.ndarray  # (nn, 2) masks of r, z
    prescribed_velocity: np.ndarray  # (nn, 2)
    connectivity: np.ndarray  # (ne, 4) int64, counter-clockwise
    material: np.ndarray  # (ne,) int64 rows of material_table
    material_table: np.ndarray  # (nmat, N_COLS)
    stress: np.ndarray  # (ne, 4) Cauchy rr, zz, tt, rz
    history: np.ndarray  # (ne, N_HIST)
    hourglass: np.ndarray  # (ne, 2) hourglass forces
    force: np.ndarray  # (nn, 2)
    pressure: np.ndarray  # (ne,) without q
    von_mises: np.ndarray  # (ne,)
    status: np.ndarray  # (2,) int64 [code, element] of the first failure
    bulk_q1: float  # artificial bulk viscosity, quadratic
    bulk_q2: float  # and linear coefficient (PHYSICS.md 3)
    hourglass_coefficient: float
    damping_alpha: float  # 1/s, mass-proportional damping (quasi-static runs only)
    active: bool


class Sources(NamedTuple):
    """Per-step source terms (``kernels.timeloop`` SRC_* columns): forces and springs."""

    rows: np.ndarray  # (k, N_SRC)


class EnergyLedger(NamedTuple):
    """The energy ledger (``kernels.ledger`` slots): as booked, and at the last whole step."""

    slots: np.ndarray  # (N_SLOTS,)
    at_step: np.ndarray  # (N_SLOTS,) kinetic energy at step n with every slot booked to n


class Recorder(NamedTuple):
    """History probes (``kernels.timeloop`` PR_* kinds) on a uniform output grid."""

    probe_kind: np.ndarray  # (p,) int64 PR_* kind
    probe_index: np.ndarray  # (p,) int64 node, element, slot or segment it reads
    previous: np.ndarray  # (p,) probe values at the last step
    current: np.ndarray  # (p,)
    rows: np.ndarray  # (n_out, p) interpolated to phase_s + k * interval_s
    interval_s: float
    phase_s: float
    next_row: np.ndarray  # (1,) int64
    # node sets read by PR_NODESET_DISP_Z: set s holds set_nodes[set_offsets[s]:set_offsets[s+1]]
    # with weights summing to one (area-weighted means)
    set_offsets: np.ndarray  # (n_sets + 1,) int64
    set_nodes: np.ndarray  # int64
    set_weights: np.ndarray


def f64(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


def empty_projectile() -> ProjectileState:
    return ProjectileState(np.zeros(N_PEN_STATE), np.zeros(N_PEN_PARAMS), False)


def empty_laminate() -> LaminateState:
    z1, z2 = np.zeros(0), np.zeros((0, 2))
    return LaminateState(
        reference_radius=z1, position=z2, initial_position=z2.copy(), rotation=z1.copy(),
        velocity=z2.copy(), rotation_rate=z1.copy(), mass=z1.copy(), rotary_inertia=z1.copy(),
        fixed=np.zeros((0, 3)), prescribed_velocity=np.zeros((0, 3)),
        segment_state=np.zeros((0, plate_kernel.N_SEG_STATE)),
        params=np.zeros(plate_kernel.N_PLATE_PARAMS),
        force=z2.copy(), rod_force=z2.copy(), held_force=z2.copy(), moment=z1.copy(),
        segment_output=np.zeros((0, plate_kernel.N_SEG_OUT)), half_thickness=0.0,
        damping_alpha=0.0, active=False,
    )  # fmt: skip


def empty_contact() -> ContactState:
    return ContactState(np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0), np.zeros(0),
                        np.zeros(1))  # fmt: skip


def empty_body() -> BodyState:
    z2 = np.zeros((0, 2))
    return BodyState(
        position=z2, initial_position=z2.copy(), velocity=z2.copy(), mass=np.zeros(0),
        fixed=z2.copy(), prescribed_velocity=z2.copy(),
        connectivity=np.zeros((0, 4), dtype=np.int64), material=np.zeros(0, dtype=np.int64),
        material_table=np.zeros((1, N_MATERIAL_COLUMNS)), stress=np.zeros((0, 4)),
        history=np.zeros((0, N_HIST)), hourglass=np.zeros((0, 2)), force=z2.copy(),
        pressure=np.zeros(0), von_mises=np.zeros(0), status=np.zeros(2, dtype=np.int64),
        bulk_q1=0.0, bulk_q2=0.0, hourglass_coefficient=0.0, damping_alpha=0.0, active=False,
    )  # fmt: skip


def body_state(
    initial_position: np.ndarray,
    connectivity: np.ndarray,
    material: np.ndarray,
    material_table: np.ndarray,
    *,
    mass: np.ndarray | None = None,
    fixed: np.ndarray | None = None,
    bulk_q1: float = 1.5,
    bulk_q2: float = 0.06,
    hourglass_coefficient: float = 0.1,
    damping_alpha: float = 0.0,
) -> BodyState:
    """A body at rest in its initial configuration (lumped masses from the material table
    unless given; nothing fixed unless given)."""
    x0 = f64(initial_position)
    conn = np.ascontiguousarray(connectivity, dtype=np.int64)
    mat = np.ascontiguousarray(material, dtype=np.int64)
    table = f64(material_table)
    if mass is None:
        mass = lumped_masses(x0, conn, element_density(mat, table))
    st = new_tissue_state(x0, conn)
    return BodyState(
        position=x0.copy(), initial_position=x0, velocity=np.zeros_like(x0), mass=f64(mass),
        fixed=f64(np.zeros_like(x0) if fixed is None else fixed),
        prescribed_velocity=np.zeros_like(x0), connectivity=conn, material=mat,
        material_table=table, stress=st["stress"], history=st["hist"], hourglass=st["hg"],
        force=np.zeros_like(x0), pressure=st["elem_pressure"], von_mises=st["elem_vm"],
        status=st["status"], bulk_q1=float(bulk_q1), bulk_q2=float(bulk_q2),
        hourglass_coefficient=float(hourglass_coefficient), damping_alpha=float(damping_alpha),
        active=True,
    )  # fmt: skip


def new_ledger() -> EnergyLedger:
    return EnergyLedger(np.zeros(lg.N_SLOTS), np.zeros(lg.N_SLOTS))


def new_recorder(
    kind, index, n_out: int, interval_s: float, phase_s: float = 0.0, node_sets=()
) -> Recorder:
    """A recorder of ``n_out`` rows at ``phase_s + k interval_s``; ``node_sets`` is a sequence
    of (nodes, weights) pairs, the sets PR_NODESET_DISP_Z probes name by position."""
    kind = np.ascontiguousarray(kind, dtype=np.int64)
    sizes = [len(nodes) for nodes, _weights in node_sets]
    n = kind.shape[0]
    return Recorder(
        probe_kind=kind,
        probe_index=np.ascontiguousarray(index, dtype=np.int64),
        previous=np.zeros(n),
        current=np.zeros(n),
        rows=np.zeros((n_out, n)),
        interval_s=float(interval_s),
        phase_s=float(phase_s),
        next_row=np.zeros(1, dtype=np.int64),
        set_offsets=np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64),
        set_nodes=np.ascontiguousarray(
            np.concatenate([np.zeros(0)] + [n for n, _w in node_sets]), dtype=np.int64
        ),
        set_weights=f64(np.concatenate([np.zeros(0)] + [w for _n, w in node_sets])),
    )


def empty_recorder() -> Recorder:
    """A recorder with no probes and no rows (a sampler a run does not need)."""
    return new_recorder([], [], 0, 1.0)


def new_sources(rows=None) -> Sources:
    return Sources(f64(np.zeros((0, tl.N_SRC)) if rows is None else np.atleast_2d(rows)))
