"""The plate carrier's straps (``solver.carrier``, source kind 7 of ``kernels.timeloop``).

A tension-only preloaded spring on the insert's rim: ``F = max(0, F0 - k w_edge)`` toward the
body. Checked on the laminate alone resting on a Winkler foundation of springs (a stand-in for
the chest, so that the equilibrium is reached by dynamic relaxation in a few thousand steps):
the straps' force at equilibrium is the foundation's total reaction and equals
``F0 - k w_edge``; and in a thorax run the insert stays on the chest.
"""

import math

import numpy as np
import pytest

from solver.carrier import strap_rows
from solver.kernels import ledger as lg
from solver.kernels import timeloop as tl
from solver.plate_mesh import build_plate, plate_params_from_moduli
from solver.state import (
    EnergyLedger,
    empty_body,
    empty_contact,
    empty_laminate,
    empty_projectile,
    empty_recorder,
    new_sources,
)

PRELOAD_N = 60.0
STRAP_N_M = 5.0e3


def _foundation_rows(n, k_per_node):
    rows = np.zeros((n, tl.N_SRC))
    rows[:, tl.SRC_KIND] = 3.0
    rows[:, tl.SRC_INDEX] = np.arange(n)
    rows[:, tl.SRC_COMP] = 1.0
    rows[:, tl.SRC_AMP] = k_per_node
    rows[:, tl.SRC_T_OFF] = 1.0e30
    return rows


def _relaxed_insert(foundation_n_m3):
    """The laminate (h 12 mm, E 2 GPa) on springs of ``foundation_n_m3`` per unit area, pulled
    down at its rim by the straps; returns (the laminate state, its per-node springs)."""
    params = plate_params_from_moduli(
        h=0.012, rho=970.0, E_membrane=2e9, E_bending=2e9, nu_bending=0.0, G13=1e9,
        hoop_tension_only=False,
    )  # fmt: skip
    mesh = build_plate(radius=0.143, n_segments=30, params=params)
    n = mesh.n_nodes
    area = mesh.mass / (970.0 * 0.012)  # tributary int r dr per node (lumped shares)
    k_nodes = foundation_n_m3 * area
    fixed = np.zeros((n, 3))
    fixed[0, 0] = fixed[0, 2] = 1.0
    laminate = empty_laminate()._replace(
        reference_radius=mesh.r0, position=mesh.X0.copy(), initial_position=mesh.X0.copy(),
        rotation=np.zeros(n), velocity=np.zeros((n, 2)), rotation_rate=np.zeros(n),
        mass=mesh.mass, rotary_inertia=mesh.mass_psi, fixed=fixed,
        prescribed_velocity=np.zeros((n, 3)), segment_state=mesh.seg_state, params=params,
        force=np.zeros((n, 2)), rod_force=np.zeros((n, 2)), held_force=np.zeros((n, 2)),
        moment=np.zeros(n), segment_output=np.zeros((n - 1, 14)), half_thickness=0.006,
        damping_alpha=830.0, active=True,
    )  # fmt: skip
    rows = np.vstack([_foundation_rows(n, k_nodes), strap_rows(n - 1, PRELOAD_N, STRAP_N_M)])
    energy = EnergyLedger(np.zeros(lg.N_SLOTS), np.zeros(lg.N_SLOTS))
    states = (empty_projectile(), laminate, empty_contact(), empty_body(), new_sources(rows),
              energy)  # fmt: skip
    dt_springs = min(2.0 * math.sqrt(m / k) for m, k in zip(mesh.mass, k_nodes, strict=True))
    clock = tl.new_clock(0.06, 0.9, dt_springs)
    clock[tl.CL_DT_RAW] = tl.evaluate_forces(0.0, 0.0, clock, *states)
    while (
        tl.advance(100_000, clock, *states, empty_recorder(), empty_recorder()) == tl.RUN_CHUNK_DONE
    ):
        pass
    return laminate, k_nodes


def test_strap_preload_is_in_static_equilibrium_with_the_support():
    laminate, k_nodes = _relaxed_insert(2.0e6)
    w = laminate.position[:, 1] - laminate.initial_position[:, 1]
    assert np.max(np.abs(laminate.velocity[:, 1])) < 1e-6
    reaction_n = 2.0 * math.pi * float(np.sum(k_nodes * w))
    strap_n = max(0.0, PRELOAD_N - STRAP_N_M * w[-1])
    assert w[-1] > 0.0  # the rim is pressed into the support
    assert reaction_n == pytest.approx(strap_n, rel=1e-3)
    assert strap_n < PRELOAD_N


def test_straps_pull_only_toward_the_body():
    rows = strap_rows(0, PRELOAD_N, STRAP_N_M)
    n = 2
    laminate = empty_laminate()._replace(
        position=np.zeros((n, 2)), initial_position=np.zeros((n, 2)),
        velocity=np.zeros((n, 2)), force=np.zeros((n, 2)),
    )  # fmt: skip
    for w, expected in ((-0.01, PRELOAD_N + 50.0), (0.005, PRELOAD_N - 25.0), (0.02, 0.0)):
        laminate.position[0, 1] = w
        laminate.force[:, :] = 0.0
        tl.apply_sources(new_sources(rows), 0.0, 0.0, laminate, empty_body(), np.zeros(8))
        assert 2.0 * math.pi * laminate.force[0, 1] == pytest.approx(expected)


def test_the_insert_stays_on_the_chest(paper_result):
    """The paper's thorax: the BFD never goes below -2 mm (the carrier holds the insert)."""
    assert float(np.min(paper_result.histories[0].channels["bfd"])) > -2e-3
