"""A tissue-only explicit driver: the central-difference loop of the model around tissue_forces.

For verification tests and benchmarks of the tissue mesh on its own (the product's loop, with
plate, projectile and contact, is ``solver/model.py``). Same time scheme: velocities at half
steps, ``v_{n+1/2} = v_{n-1/2} + dt_n f_n / m`` with ``dt_n = (dt_{n-1/2} + dt_{n+1/2}) / 2``,
``x_{n+1} = x_n + dt v_{n+1/2}``, then the kernel adds the forces at n+1. Loads are a fixed
nodal force pattern times an amplitude ``min(t / t_ramp, 1)`` (a step if t_ramp = 0).
Optional mass-proportional damping ``alpha`` (1/s) is for quasi-static runs only (its work is
not booked). The kinetic energy at whole steps is ``1/2 m v_{n-1/2} . v_{n+1/2}``: with the
internal work booked by the trapezoid rule this sum is exactly conserved by leapfrog for a
linear system, while ``1/2 m ((v_{n-1/2} + v_{n+1/2})/2)^2`` oscillates by O((omega dt)^2)
(several % near the stability limit). External work: trapezoid rule on each increment.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

from solver.kernels.bulk_viscosity import TSSFAC
from solver.kernels.ledger import EXTERNAL, HOURGLASS, INTERNAL, KINETIC, N_SLOTS, VISCOUS
from solver.kernels.tissue import tissue_forces
from solver.kernels.tissue_materials import element_density
from solver.tissue_mesh import lumped_masses, new_tissue_state


@numba.njit(cache=True, nogil=True)
def _advance(
    x, v, mass, fixed, v_presc, f, f_ext, f_unit, t_ramp, conn, mat, mat_table, stress, hist,
    hg, q1, q2, hg_coef, alpha, clock, n_steps, ledger, elem_pressure, elem_vm, status,
    stride, rec_elems, rec_nodes, rec_t, rec_szz, rec_p, rec_vm, rec_uz, rec_vz, x0, rec_count,
    energy,
):  # fmt: skip
    """Advance n_steps; clock = [t, dt_prev, dt_next]. Stops early on a bad status.

    ``energy`` gets [t_n, KE_n + internal + viscous + hourglass, external] at the last whole
    step n whose kinetic energy is known (the kernel call of a step books n -> n+1 while KE at
    n+1 needs v_{n+3/2}, so the ledger's terms are one step ahead of its KINETIC slot).
    """
    nn = x.shape[0]
    for step in range(n_steps):
        t = clock[0]
        dt_prev = clock[1]
        dt = clock[2]
        dt_avg = 0.5 * (dt_prev + dt)
        c1 = 1.0 - 0.5 * alpha * dt_avg
        c2 = 1.0 / (1.0 + 0.5 * alpha * dt_avg)
        ke = 0.0
        for i in range(nn):
            for d in range(2):
                if fixed[i, d]:
                    vn = v_presc[i, d]
                else:
                    vn = (c1 * v[i, d] + dt_avg * f[i, d] / mass[i]) * c2
                ke += 0.5 * mass[i] * v[i, d] * vn
                v[i, d] = vn
        ledger[KINETIC] = ke
        # balance at step n: KE_n with the other terms as booked up to n (before this call)
        energy[0] = t
        energy[1] = ke + ledger[INTERNAL] + ledger[VISCOUS] + ledger[HOURGLASS]
        energy[2] = ledger[EXTERNAL]
        t += dt
        amp = 1.0 if t_ramp <= 0.0 else min(t / t_ramp, 1.0)
        w_ext = 0.0
        for i in range(nn):
            for d in range(2):
                x[i, d] += dt * v[i, d]
                fe = amp * f_unit[i, d]
                w_ext += 0.5 * (f_ext[i, d] + fe) * dt * v[i, d]
                f_ext[i, d] = fe
                f[i, d] = fe
        ledger[EXTERNAL] += w_ext
        dt_stable = tissue_forces(
            x, v, conn, mat, mat_table, stress, hist, hg, q1, q2, hg_coef, dt, f, ledger,
            elem_pressure, elem_vm, status,
        )  # fmt: skip
        clock[0] = t
        clock[1] = dt
        clock[2] = min(TSSFAC * dt_stable, 1.1 * dt)
        if stride > 0 and (step + 1) % stride == 0 and rec_count[0] < rec_t.size:
            k = rec_count[0]
            rec_t[k] = t
            for j in range(rec_elems.size):
                e = rec_elems[j]
                rec_szz[k, j] = stress[e, 1]
                rec_p[k, j] = elem_pressure[e]
                rec_vm[k, j] = elem_vm[e]
            for j in range(rec_nodes.size):
                n = rec_nodes[j]
                rec_uz[k, j] = x[n, 1] - x0[n, 1]
                rec_vz[k, j] = v[n, 1]
            rec_count[0] = k + 1
        if status[0] != 0:
            return step + 1
    return n_steps


@dataclass
class TissueRun:
    """State of a tissue-only run (per radian). Build with ``TissueRun.build``."""

    x0: np.ndarray
    conn: np.ndarray
    mat: np.ndarray
    mat_table: np.ndarray
    q1: float = 1.5
    q2: float = 0.06
    hg_coef: float = 0.1
    alpha: float = 0.0
    t_ramp: float = 0.0
    x: np.ndarray = field(init=False)
    v: np.ndarray = field(init=False)
    mass: np.ndarray = field(init=False)
    fixed: np.ndarray = field(init=False)
    v_presc: np.ndarray = field(init=False)
    f_unit: np.ndarray = field(init=False)
    ledger: np.ndarray = field(init=False)
    clock: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.x = self.x0.copy()
        self.v = np.zeros_like(self.x0)
        self.mass = lumped_masses(self.x0, self.conn, element_density(self.mat, self.mat_table))
        self.fixed = np.zeros(self.x0.shape, dtype=np.bool_)
        self.v_presc = np.zeros_like(self.x0)
        self.f_unit = np.zeros_like(self.x0)
        self.ledger = np.zeros(N_SLOTS)
        self.clock = np.zeros(3)
        self.energy = np.zeros(3)
        self.state = new_tissue_state(self.x0, self.conn)
        self.f = np.zeros_like(self.x0)
        self.f_ext = np.zeros_like(self.x0)
        self.started = False

    def start(self) -> None:
        """Initial force evaluation (dt = 0) and first stable step; call after setting v, loads."""
        s = self.state
        self.fixed[self.x0[:, 0] <= 1e-12 * np.ptp(self.x0), 0] = True  # axis: v_r = 0
        self.v[self.fixed] = self.v_presc[self.fixed]
        amp = 1.0 if self.t_ramp <= 0.0 else 0.0
        self.f_ext[:] = amp * self.f_unit
        self.f[:] = self.f_ext
        dt = tissue_forces(
            self.x, self.v, self.conn, self.mat, self.mat_table, s["stress"], s["hist"], s["hg"],
            self.q1, self.q2, self.hg_coef, 0.0, self.f, self.ledger, s["elem_pressure"],
            s["elem_vm"], s["status"],
        )  # fmt: skip
        self.clock[:] = (0.0, 0.0, TSSFAC * dt)
        self.ledger[KINETIC] = 0.5 * np.sum(self.mass[:, None] * self.v**2)
        self.ke0 = float(self.ledger[KINETIC])
        self.energy[:] = (0.0, self.ke0, 0.0)
        self.started = True

    def advance(self, n_steps: int, rec_elems=(), rec_nodes=(), stride: int = 0) -> dict:
        """Run n_steps; record stress/pressure/vm of rec_elems and u_z, v_z of rec_nodes."""
        if not self.started:
            self.start()
        s = self.state
        re = np.asarray(rec_elems, dtype=np.int64)
        rn = np.asarray(rec_nodes, dtype=np.int64)
        nrec = n_steps // stride if stride > 0 else 0
        rec = {
            "t": np.zeros(nrec),
            "szz": np.zeros((nrec, re.size)),
            "p": np.zeros((nrec, re.size)),
            "vm": np.zeros((nrec, re.size)),
            "uz": np.zeros((nrec, rn.size)),
            "vz": np.zeros((nrec, rn.size)),
        }
        count = np.zeros(1, dtype=np.int64)
        done = _advance(
            self.x, self.v, self.mass, self.fixed, self.v_presc, self.f, self.f_ext, self.f_unit,
            self.t_ramp, self.conn, self.mat, self.mat_table, s["stress"], s["hist"], s["hg"],
            self.q1, self.q2, self.hg_coef, self.alpha, self.clock, n_steps, self.ledger,
            s["elem_pressure"], s["elem_vm"], s["status"], stride, re, rn, rec["t"], rec["szz"],
            rec["p"], rec["vm"], rec["uz"], rec["vz"], self.x0, count, self.energy,
        )  # fmt: skip
        k = int(count[0])
        out = {key: val[:k] for key, val in rec.items()}
        out["steps"] = done
        return out

    @property
    def t(self) -> float:
        return float(self.clock[0])

    def total_energy(self) -> float:
        """KE + internal + viscous + hourglass at the last whole step with known KE."""
        return float(self.energy[1])

    def balance_error(self) -> float:
        """(KE + internal + viscous + hourglass - KE0 - external) / max(stored, KE0 + ext)."""
        stored, ext = self.energy[1], self.energy[2]
        ref = max(abs(stored), self.ke0 + abs(ext), 1e-300)
        return float((stored - self.ke0 - ext) / ref)
