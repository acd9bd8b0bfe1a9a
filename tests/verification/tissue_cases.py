"""Small builders shared by the tissue verification tests (tests only, not product code).

``TissueRun`` drives a body on its own through the product's integrator
(``solver.kernels.timeloop.advance`` with empty laminate, projectile and contact states): loads
are source rows of kind 5 (nodal forces ramped over ``t_ramp``), records are the product's
probes on an output grid of ``stride`` steps.
"""

from __future__ import annotations

import numpy as np

from solver.kernels import ledger as lg
from solver.kernels import timeloop as tl
from solver.kernels.bulk_viscosity import TSSFAC
from solver.kernels.tissue_materials import material_table
from solver.state import (
    body_state,
    empty_contact,
    empty_laminate,
    empty_projectile,
    empty_recorder,
    new_ledger,
    new_recorder,
    new_sources,
)
from solver.tissue_mesh import (
    element_centroids,
    segment_pressure_loads,
    structured_mesh,
    surface_nodes,
)


class TissueRun:
    """A body-only run: set ``fixed``, ``v_presc``, ``v``, ``f_unit``, ``alpha``, ``t_ramp``
    before the first ``advance``; ``x``, ``v``, ``state`` and ``ledger`` are the live arrays."""

    def __init__(self, x0, conn, mat, mat_table, q1=1.5, q2=0.06, hg_coef=0.1, alpha=0.0,
                 t_ramp=0.0):  # fmt: skip
        self.alpha, self.t_ramp = alpha, t_ramp
        self.body = body_state(x0, conn, mat, mat_table, bulk_q1=q1, bulk_q2=q2,
                               hourglass_coefficient=hg_coef)  # fmt: skip
        self.x0, self.conn, self.x, self.v = x0, conn, self.body.position, self.body.velocity
        self.mass = self.body.mass
        self.fixed = np.zeros(x0.shape, dtype=np.bool_)
        self.v_presc = self.body.prescribed_velocity
        self.f_unit = np.zeros_like(x0)
        self.energy = new_ledger()
        self.ledger = self.energy.slots
        self.state = {
            "stress": self.body.stress, "hist": self.body.history,
            "elem_pressure": self.body.pressure, "elem_vm": self.body.von_mises,
            "status": self.body.status,
        }  # fmt: skip
        self.clock = tl.new_clock(1.0e30, TSSFAC)
        self.started = False

    def start(self) -> None:
        """Sources from ``f_unit``, the initial force evaluation and the first stable step."""
        self.fixed[self.x0[:, 0] <= 1e-12 * np.ptp(self.x0), 0] = True  # axis: v_r = 0
        self.body.fixed[:] = self.fixed
        self.v[self.fixed] = self.v_presc[self.fixed]
        self.body = self.body._replace(damping_alpha=float(self.alpha))
        nodes, comps = np.nonzero(self.f_unit)
        rows = np.zeros((nodes.size, tl.N_SRC))
        rows[:, tl.SRC_KIND] = 5.0
        rows[:, tl.SRC_INDEX] = nodes
        rows[:, tl.SRC_COMP] = comps
        rows[:, tl.SRC_AMP] = self.f_unit[nodes, comps]
        rows[:, tl.SRC_T_OFF] = 1.0e30
        rows[:, tl.SRC_RAMP] = self.t_ramp
        self.states = (empty_projectile(), empty_laminate(), empty_contact(), self.body,
                       new_sources(rows), self.energy)  # fmt: skip
        self.clock[tl.CL_DT_RAW] = tl.evaluate_forces(0.0, 0.0, self.clock, *self.states)
        self.ledger[lg.KINETIC] = 0.5 * np.sum(self.mass[:, None] * self.v**2)
        self.energy.at_step[:] = self.ledger
        self.ke0 = float(self.ledger[lg.KINETIC])
        self.started = True

    @property
    def next_dt(self) -> float:
        """The step the next ``advance`` starts with (s)."""
        if not self.started:
            self.start()
        return float(self.clock[tl.CL_TSSFAC] * self.clock[tl.CL_DT_RAW])

    def advance(self, n_steps: int, rec_elems=(), rec_nodes=(), stride: int = 0) -> dict:
        """Run n_steps; record szz, p, vm of rec_elems and u_z, v_z of rec_nodes every
        ``stride`` steps' worth of time (from t = 0: only the first call records)."""
        if not self.started:
            self.start()
        elems = np.asarray(rec_elems, dtype=np.int64)
        nodes = np.asarray(rec_nodes, dtype=np.int64)
        kinds = ([tl.PR_TISSUE_STRESS_ZZ] * elems.size + [tl.PR_TISSUE_PRESSURE] * elems.size
                 + [tl.PR_TISSUE_VM] * elems.size + [tl.PR_TISSUE_DISP_Z] * nodes.size
                 + [tl.PR_TISSUE_VEL_Z] * nodes.size)  # fmt: skip
        index = np.concatenate([elems, elems, elems, nodes, nodes])
        n_out = n_steps // stride + 1 if stride > 0 else 0
        if n_out and self.t > 0.0:
            raise ValueError("records start at t = 0")
        interval = stride * self.next_dt if stride > 0 else 1.0
        recorder = new_recorder(kinds, index, n_out, interval)
        tl.start_recording(recorder, *self.states[:2], self.body, self.energy.at_step,
                           self.clock)  # fmt: skip
        steps0 = self.clock[tl.CL_STEPS]
        tl.advance(n_steps, self.clock, *self.states, recorder, empty_recorder())
        k = int(recorder.next_row[0])
        cols = np.cumsum([0, elems.size, elems.size, elems.size, nodes.size, nodes.size])
        out = {"t": interval * np.arange(k)}
        for name, lo, hi in zip(("szz", "p", "vm", "uz", "vz"), cols[:-1], cols[1:], strict=True):
            out[name] = recorder.rows[:k, lo:hi]
        out["steps"] = int(self.clock[tl.CL_STEPS] - steps0)
        return out

    @property
    def t(self) -> float:
        return float(self.clock[tl.CL_T])

    def total_energy(self) -> float:
        """KE + internal + viscous + hourglass at the last whole step."""
        e = self.energy.at_step
        return float(e[lg.KINETIC] + e[lg.INTERNAL] + e[lg.VISCOUS] + e[lg.HOURGLASS])

    def balance_error(self) -> float:
        """(KE + internal + viscous + hourglass - KE0 - external) / max(stored, KE0 + ext)."""
        stored, ext = self.total_energy(), float(self.energy.at_step[lg.EXTERNAL])
        ref = max(abs(stored), self.ke0 + abs(ext), 1e-300)
        return (stored - self.ke0 - ext) / ref


def column(layers, dz_m=1e-3, width_m=1e-3, q1=1.5, q2=0.06, hg_coef=0.1):
    """A uniaxial-strain column on the axis: every node has v_r = 0 (roller sides).

    ``layers`` is a list of (thickness_m, material_row) from the surface down.
    """
    z_edges = [0.0]
    mats = []
    for k, (thick, _row) in enumerate(layers):
        n = int(round(thick / dz_m))
        z_edges.extend(z_edges[-1] + dz_m * np.arange(1, n + 1))
        mats.extend([k] * n)
    x0, conn = structured_mesh(np.array([0.0, width_m]), np.asarray(z_edges))
    table = material_table([row for _t, row in layers])
    run = TissueRun(x0, conn, np.asarray(mats, dtype=np.int64), table, q1=q1, q2=q2,
                    hg_coef=hg_coef)  # fmt: skip
    run.fixed[:, 0] = True
    return run


def push_surface(run, pressure_pa, r_max_m=np.inf):
    """Uniform pressure on the z = 0 surface over r <= r_max_m (pushing into the body)."""
    top = surface_nodes(run.x0)
    r = run.x0[top, 0]
    p = np.where(0.5 * (r[1:] + r[:-1]) < r_max_m, pressure_pa, 0.0)
    run.f_unit[:] = segment_pressure_loads(run.x0, top, p)


def crossing_time(t, s, level):
    """First time the series s reaches level (linear interpolation between samples)."""
    k = int(np.argmax(s >= level))
    if k == 0 or s[k] < level:
        raise AssertionError("level never reached")
    return t[k - 1] + (level - s[k - 1]) / (s[k] - s[k - 1]) * (t[k] - t[k - 1])


def centroid_z(run, e):
    return float(element_centroids(run.x0, run.conn)[e, 1])
