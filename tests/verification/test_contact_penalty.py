"""The body contact's penalty scale (``solver.contact_penalty_scale``) against its closed forms.

``kernels.contact``/``assembly.contact_arrays``: ``k = s M A / l``, so the stiffness is linear
in s and the surface node's contact step ``2 sqrt(m/k)`` goes as ``1/sqrt(s)``; with the
surface node's lumped mass ``m = rho A l / 2`` that step is ``2 l / (c sqrt(2 s))``, the
surface element's own ``l/c`` at s = 2. The paper's case is run at a scale that is not the
default and differs from it (the scale reaches the solve).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from solver import parse_spec, presets, simulate
from solver.assembly import build_tissue, contact_arrays
from solver.kernels import tissue_materials as tm
from solver.spec import expand, spec_sha256
from solver.tissue_mesh import element_centroids

SPEC = Path(__file__).resolve().parents[2] / "examples" / "paper_b1.json"


@pytest.fixture(scope="module")
def body():
    expanded = expand(parse_spec(json.loads(SPEC.read_text())))
    site = presets.load("impact_sites", expanded["impact_site"]["preset"])
    _, x0, conn, _, table, mat, _, mass, _ = build_tissue(site, expanded, 1.0)
    return x0, conn, table, mat, mass


def test_stiffness_is_linear_and_step_goes_as_inverse_root_of_the_scale(body):
    x0, conn, table, mat, mass = body
    _, k1, _, _, dt1 = contact_arrays(x0, conn, mat, table, mass, 0.0, 0.5)
    _, k2, _, _, dt2 = contact_arrays(x0, conn, mat, table, mass, 0.0, 2.0)
    np.testing.assert_allclose(k2, 4.0 * k1, rtol=1e-12)
    assert dt2 == pytest.approx(0.5 * dt1, rel=1e-12)


def test_contact_step_at_scale_two_is_the_surface_elements_wave_transit(body):
    x0, conn, table, mat, mass = body
    *_, dt = contact_arrays(x0, conn, mat, table, mass, 0.0, 2.0)
    cen = element_centroids(x0, conn)
    top = np.where(np.isclose(cen[:, 1], cen[:, 1].min()))[0]
    c = np.sqrt(tm.wave_modulus0(table)[mat[top]] / tm.element_density(mat, table)[top])
    depth = np.abs(x0[conn[top, 3], 1] - x0[conn[top, 0], 1])
    # lumped axisymmetric masses are r-weighted, so m = rho A l / 2 holds to about 1 %
    assert dt == pytest.approx(float(np.min(depth / c)), rel=0.02)


def test_the_scale_reaches_the_solve_and_the_spec_hash():
    data = json.loads(SPEC.read_text())
    data["solver"]["t_end_us"] = 150.0
    base = parse_spec(data)
    data["solver"]["contact_penalty_scale"] = 2.0
    stiff = parse_spec(data)
    assert spec_sha256(base) != spec_sha256(stiff)
    d_base = simulate(base).histories[0].channels["muscle.outer.disp"]
    d_stiff = simulate(stiff).histories[0].channels["muscle.outer.disp"]
    assert np.max(np.abs(d_stiff - d_base)) > 1e-5  # the contact differs by more than 10 um


def _edge_forces(r: float, z: float, k: float = 2.0e6):
    """Contact forces on one tissue node at (r, z) under a flat 3-node plate whose back face
    is at z = 0 and whose edge is at r = 20 mm (no dashpot, no gap)."""
    from solver.kernels.contact import contact_forces
    from solver.kernels.ledger import N_SLOTS

    plate_x = np.array([[0.0, -1e-3], [10e-3, -1e-3], [20e-3, -1e-3]])  # mid-surface
    plate_f = np.zeros((3, 2))
    tissue_f = np.zeros((1, 2))
    contact_forces(
        plate_x, np.zeros((3, 2)), plate_f, 1e-3, np.array([[r, z]]), np.zeros((1, 2)),
        tissue_f, np.array([0]), np.array([k]), np.array([0.0]), np.array([0.0]), 1e-7,
        np.zeros(N_SLOTS), 0,
    )  # fmt: skip
    return tissue_f[0], plate_f


def test_the_penalty_potential_is_continuous_across_the_inserts_edge():
    """A node standing 1 mm proud of the back face, moved in from beyond the edge to the
    middle of the full-strength segment: the work the contact does on it is minus the
    potential there, -1/2 k g^2 (conservative, and no step at the edge)."""
    k, g = 2.0e6, 1.0e-3
    r = np.linspace(20.5e-3, 5e-3, 3001)
    f_r = np.array([_edge_forces(ri, -g, k)[0][0] for ri in r])
    work = float(np.sum(0.5 * (f_r[1:] + f_r[:-1]) * np.diff(r)))
    assert work == pytest.approx(-0.5 * k * g * g, rel=1e-3)
    # at full strength the force is k g along the shot line; beyond the edge, nothing
    assert _edge_forces(5e-3, -g, k)[0][1] == pytest.approx(k * g)
    assert not np.any(_edge_forces(20.5e-3, -g, k)[0])


def test_edge_forces_conserve_momentum():
    tissue_f, plate_f = _edge_forces(17e-3, -0.8e-3)
    assert tissue_f[0] > 0.0  # the edge's corner pushes the tissue outward
    np.testing.assert_allclose(tissue_f + plate_f.sum(axis=0), 0.0, atol=1e-9)
