"""Structured axisymmetric (r, z) quadrilateral mesh of the tissue, its masses and look-ups.

Conventions (PHYSICS.md 0, 2.3): r >= 0 from the shot line (axis r = 0), z positive into the
body, tissue surface at z = 0. Everything is per radian: an element's volume is
``V = r_bar A`` (r_bar the mean nodal radius, A the planar area) and its lumped nodal masses
are ``rho V / 4`` [L: the volume-weighted axisymmetric element, Belytschko, Liu & Moran 2000].

Node numbering: node (i, j) at (r_edges[i], z_edges[j]) has index ``j * nr_nodes + i``;
element (i, j) has index ``j * nr + i`` and nodes (i, j), (i+1, j), (i+1, j+1), (i, j+1),
counter-clockwise in the (r, z) plane, so its area is positive.
"""

from __future__ import annotations

import numpy as np

from solver.kernels.tissue_materials import H_V0, N_HIST


def graded_edges(length_m: float, first_m: float, ratio: float) -> np.ndarray:
    """Edges from 0 to ``length_m`` whose sizes start at ``first_m`` and grow by ``ratio``.

    The last interval is merged into the previous one when it would be under half a size.
    """
    if length_m <= 0.0 or first_m <= 0.0 or ratio < 1.0:
        raise ValueError("need length > 0, first size > 0 and ratio >= 1")
    edges = [0.0]
    h = first_m
    while edges[-1] + h < length_m - 1e-12 * length_m:
        edges.append(edges[-1] + h)
        h *= ratio
    if len(edges) > 1 and length_m - edges[-1] < 0.5 * h / ratio:
        edges.pop()
    edges.append(length_m)
    return np.asarray(edges, dtype=np.float64)


def structured_mesh(r_edges_m, z_edges_m) -> tuple[np.ndarray, np.ndarray]:
    """Nodes ``x0`` (nn, 2) float64 in (r, z) and connectivity ``conn`` (ne, 4) int64 (CCW).

    ``r_edges_m`` must start at 0 (the axis) or above and increase; ``z_edges_m`` increase
    (the surface is normally at z = 0). Graded edges are the caller's choice.
    """
    r = np.asarray(r_edges_m, dtype=np.float64)
    z = np.asarray(z_edges_m, dtype=np.float64)
    if r.ndim != 1 or z.ndim != 1 or r.size < 2 or z.size < 2:
        raise ValueError("need at least two r edges and two z edges")
    if np.any(np.diff(r) <= 0.0) or np.any(np.diff(z) <= 0.0) or r[0] < 0.0:
        raise ValueError("edges must increase and r must be >= 0")
    nrn, nzn = r.size, z.size
    rr, zz = np.meshgrid(r, z)  # shape (nzn, nrn): row j is z_edges[j]
    x0 = np.column_stack([rr.ravel(), zz.ravel()])
    i, j = np.meshgrid(np.arange(nrn - 1), np.arange(nzn - 1))
    n00 = (j * nrn + i).ravel()
    conn = np.column_stack([n00, n00 + 1, n00 + 1 + nrn, n00 + nrn]).astype(np.int64)
    return x0, conn


def element_areas(x: np.ndarray, conn: np.ndarray) -> np.ndarray:
    """Planar areas A of the quads (positive for CCW nodes), m2."""
    r = x[conn, 0]
    z = x[conn, 1]
    return 0.5 * (
        (r[:, 2] - r[:, 0]) * (z[:, 3] - z[:, 1]) - (r[:, 3] - r[:, 1]) * (z[:, 2] - z[:, 0])
    )


def element_volumes(x: np.ndarray, conn: np.ndarray) -> np.ndarray:
    """Volumes per radian ``V = r_bar A``, m3/rad (multiply by 2 pi for the full ring)."""
    return element_areas(x, conn) * x[conn, 0].mean(axis=1)


def tangled_elements(x: np.ndarray, conn: np.ndarray) -> int:
    """How many elements have a non-positive Jacobian at one of their four corners.

    The bilinear quad's Jacobian determinant is linear in xi and in eta (its xi eta terms
    cancel), so it is positive over the whole element if and only if it is positive at the four
    corners, where it is the cross product of the two edges leaving the corner (nodes
    counter-clockwise) [A: derived here].
    A tangled (bow-tie or folded) element fails this while its one-point (centroid) area, all
    the tissue kernel's inversion check sees, can still be positive.
    """
    if conn.shape[0] == 0:
        return 0
    p = x[conn]  # (ne, 4, 2)
    bad = np.zeros(conn.shape[0], dtype=bool)
    for a in range(4):
        p0, p1, p3 = p[:, a], p[:, (a + 1) % 4], p[:, (a + 3) % 4]
        cross = (p1[:, 0] - p0[:, 0]) * (p3[:, 1] - p0[:, 1]) - (p1[:, 1] - p0[:, 1]) * (
            p3[:, 0] - p0[:, 0]
        )
        bad |= cross <= 0.0
    return int(bad.sum())


def element_centroids(x: np.ndarray, conn: np.ndarray) -> np.ndarray:
    """Mean nodal position (r, z) of each element, (ne, 2)."""
    return x[conn].mean(axis=1)


def lumped_masses(x0: np.ndarray, conn: np.ndarray, rho_e) -> np.ndarray:
    """Nodal masses per radian ``m_i = sum_e rho_e V_e / 4``, kg/rad, shape (nn,)."""
    rho_e = np.broadcast_to(np.asarray(rho_e, dtype=np.float64), (conn.shape[0],))
    m = np.zeros(x0.shape[0])
    np.add.at(m, conn.ravel(), np.repeat(0.25 * rho_e * element_volumes(x0, conn), 4))
    return m


def _tol(x: np.ndarray) -> float:
    return 1e-9 * max(float(np.ptp(x[:, 0])), float(np.ptp(x[:, 1])), 1e-30)


def axis_nodes(x0: np.ndarray) -> np.ndarray:
    """Nodes on the axis r = 0, ordered by z."""
    idx = np.flatnonzero(np.abs(x0[:, 0]) <= _tol(x0))
    return idx[np.argsort(x0[idx, 1], kind="stable")]


def surface_nodes(x0: np.ndarray, z_surface_m: float = 0.0) -> np.ndarray:
    """Nodes on the tissue surface z = z_surface_m, ordered by r."""
    idx = np.flatnonzero(np.abs(x0[:, 1] - z_surface_m) <= _tol(x0))
    return idx[np.argsort(x0[idx, 0], kind="stable")]


def back_face_nodes(x0: np.ndarray) -> np.ndarray:
    """Nodes on the deepest face z = max z, ordered by r."""
    return surface_nodes(x0, float(x0[:, 1].max()))


def outer_nodes(x0: np.ndarray) -> np.ndarray:
    """Nodes on the outer radius r = max r, ordered by z."""
    idx = np.flatnonzero(np.abs(x0[:, 0] - x0[:, 0].max()) <= _tol(x0))
    return idx[np.argsort(x0[idx, 1], kind="stable")]


def element_at(
    x: np.ndarray,
    conn: np.ndarray,
    r_m: float,
    z_m: float,
    centroids: np.ndarray | None = None,
) -> int:
    """Index of the element containing the point (r_m, z_m); ValueError if none does.

    A point on a shared edge goes to the lowest-numbered element. Works on a deformed mesh
    (each quad is split into two triangles for the test). ``centroids``: the elements'
    ``element_centroids(x, conn)``, for a caller that looks up many points on one mesh.
    """
    p = np.array([r_m, z_m])
    if centroids is None:
        centroids = element_centroids(x, conn)
    cand = np.argsort(np.sum((centroids - p) ** 2, axis=1))[:16]
    tol = 1e-12 * max(float(np.ptp(x)), 1e-30)
    q = x[conn[cand]]  # (n_cand, 4, 2)
    span = q.reshape(q.shape[0], -1)
    limit = -tol * np.maximum(span.max(axis=1) - span.min(axis=1), 1e-30)
    hit = np.zeros(cand.size, dtype=bool)
    for a, b, c in ((0, 1, 2), (0, 2, 3)):
        qa, qb, qc = q[:, a], q[:, b], q[:, c]
        d1 = _cross2(qb - qa, p - qa)
        d2 = _cross2(qc - qb, p - qb)
        d3 = _cross2(qa - qc, p - qc)
        hit |= np.minimum(np.minimum(d1, d2), d3) >= limit
    if not np.any(hit):
        raise ValueError(f"no element contains (r, z) = ({r_m}, {z_m}) m")
    return int(cand[hit].min())


def _cross2(u: np.ndarray, w: np.ndarray) -> np.ndarray:
    """z component of u x w for rows of 2-vectors."""
    return u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0]


def segment_pressure_loads(x0: np.ndarray, nodes: np.ndarray, pressure_pa) -> np.ndarray:
    """Nodal forces per radian of a normal pressure on a surface line of nodes, pushing in +z.

    ``nodes`` ordered by r along a z = const face; ``pressure_pa`` per segment (or scalar).
    A segment [r_i, r_j] carries ``F = p (r_j^2 - r_i^2) / 2`` per radian, split equally
    between its two nodes: the same lumping as the volume-weighted element's masses and
    internal forces (each node of an element gets a quarter of ``rho V`` and of ``V s b``), so
    a uniform pressure on a uniform column gives a uniform motion (no hourglassing). Returns
    (nn, 2). Contact forces on the surface should be lumped the same way.
    """
    f = np.zeros_like(x0)
    r = x0[nodes, 0]
    p = np.broadcast_to(np.asarray(pressure_pa, dtype=np.float64), (r.size - 1,))
    half = 0.25 * p * (r[1:] ** 2 - r[:-1] ** 2)
    np.add.at(f[:, 1], nodes[:-1], half)
    np.add.at(f[:, 1], nodes[1:], half)
    return f


def new_tissue_state(x0: np.ndarray, conn: np.ndarray) -> dict[str, np.ndarray]:
    """Zeroed state arrays for ``tissue_forces``: stress (ne, 4), hist (ne, N_HIST), hg (ne, 2),
    elem_pressure, elem_vm (ne,), status (2,) int64; hist[:, H_V0] holds the initial volumes."""
    ne = conn.shape[0]
    hist = np.zeros((ne, N_HIST))
    hist[:, H_V0] = element_volumes(x0, conn)
    if np.any(hist[:, H_V0] <= 0.0):
        raise ValueError("mesh has elements of zero or negative volume (node order must be CCW)")
    return {
        "stress": np.zeros((ne, 4)),
        "hist": hist,
        "hg": np.zeros((ne, 2)),
        "elem_pressure": np.zeros(ne),
        "elem_vm": np.zeros(ne),
        "status": np.zeros(2, dtype=np.int64),
    }
