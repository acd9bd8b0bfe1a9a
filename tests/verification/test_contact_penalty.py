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
    site = presets.load("impact_sites", expanded.impact_site.preset)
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
        np.zeros(N_SLOTS), 0, np.zeros(1),
    )  # fmt: skip
    return tissue_f[0], plate_f


def test_the_penalty_potential_is_continuous_across_the_inserts_edge():
    """A node standing 1 mm proud of the back face, moved in from beyond the edge to the
    middle of the full-strength segment: the work the contact does on it is minus the
    potential there, -1/2 k g^2 (conservative, and no step at the edge)."""
    k, g = 2.0e6, 1.0e-3
    # the radial force steps from k g to 0 where the back face becomes the nearer face, so the
    # trapezoid sum needs a fine path (its error is under k g dr / 2)
    r = np.linspace(20.5e-3, 5e-3, 31001)
    f_r = np.array([_edge_forces(ri, -g, k)[0][0] for ri in r])
    work = float(np.sum(0.5 * (f_r[1:] + f_r[:-1]) * np.diff(r)))
    assert work == pytest.approx(-0.5 * k * g * g, rel=1e-3)
    # at full strength the force is k g along the shot line; beyond the edge, nothing
    assert _edge_forces(5e-3, -g, k)[0][1] == pytest.approx(k * g)
    assert not np.any(_edge_forces(20.5e-3, -g, k)[0])


def test_edge_forces_conserve_momentum():
    # 0.5 mm inside the edge with 0.8 mm of overlap: the rim is the nearer face
    tissue_f, plate_f = _edge_forces(19.5e-3, -0.8e-3)
    assert tissue_f[0] == pytest.approx(2.0e6 * 0.5e-3)  # k p, radially outward
    assert tissue_f[1] == 0.0
    np.testing.assert_allclose(tissue_f + plate_f.sum(axis=0), 0.0, atol=1e-9)
    # 3 mm inside: the back face is the nearer face
    tissue_f, plate_f = _edge_forces(17e-3, -0.8e-3)
    assert tissue_f == pytest.approx([0.0, 2.0e6 * 0.8e-3])
    np.testing.assert_allclose(tissue_f + plate_f.sum(axis=0), 0.0, atol=1e-9)


def test_a_node_standing_proud_is_turned_back_by_the_rim_without_gaining_energy():
    """A tissue node 2.55 mm proud of the back face runs in at the insert's edge at 30 m/s
    (a fine thorax's figures: k 1.54e8 N/m and m 6.6e-4 kg per radian, step 0.5 us), with the
    solver's update order (velocity to n+1/2, position to n+1, forces there).

    The rim's spring starts at zero where the node first touches it, so the node turns back at
    the speed it came with. (The penalty faded across the last segment threw it out at 122 m/s:
    a ramp 1/2 k g^2 high over one segment, crossed in a fraction of a step.)"""
    from solver.kernels.contact import contact_forces
    from solver.kernels.ledger import N_SLOTS

    k, m, dt = 1.54e8, 6.6e-4, 0.5e-6
    n = 57
    plate_x = np.column_stack([np.linspace(0.0, 0.140, n), np.zeros(n)])
    x = np.array([[0.1405, -2.55e-3]])
    v = np.array([[-30.0, 0.0]])
    f = np.zeros((1, 2))
    ledger, potential = np.zeros(N_SLOTS), np.zeros(1)
    deepest, balance = 0.0, []
    for _ in range(400):
        v_old = v.copy()
        v += dt * f / m
        # at the whole step n: the kinetic energy as the solver's ledger takes it (the product
        # of the half steps' velocities) and what the contact holds at x_n
        balance.append(0.5 * m * float(np.sum(v_old * v)) + ledger[0])
        x += dt * v
        f[:] = 0.0
        contact_forces(
            plate_x, np.zeros((n, 2)), np.zeros((n, 2)), 0.0, x, v, f, np.array([0]),
            np.array([k]), np.array([0.0]), np.array([0.0]), dt, ledger, 0, potential,
        )  # fmt: skip
        deepest = max(deepest, 0.140 - x[0, 0])
    assert x[0, 0] > 0.140 and v[0, 1] == 0.0  # back out, radially only
    assert v[0, 0] == pytest.approx(30.0, rel=1e-3)
    # the ledger holds the rim's spring energy while the node is in, and gives it all back
    ke0 = 0.5 * m * 30.0**2
    assert abs(ledger[0]) < 1e-12 * ke0
    # during the bounce only the central difference's own wobble, about (omega dt)^2 / 4 =
    # 1.4 % here; afterwards 0.05 % (the spring energy is exact, not a sum of powers)
    balance = np.array(balance)
    assert np.max(np.abs(balance - ke0)) < 0.02 * ke0
    assert abs(balance[-1] - ke0) < 1e-3 * ke0
    # it went in by about v / omega = 30 / sqrt(k / m) = 62 um, far less than its overlap
    assert deepest == pytest.approx(30.0 / np.sqrt(k / m), rel=0.05)
