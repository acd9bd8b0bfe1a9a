"""The explicit time loop: projectile, conoid, laminate, contact and tissue in one step.

Central difference (leapfrog) for every subsystem with one global step (PHYSICS.md 3):
``v_{n+1/2} = v_{n-1/2} + dt f_n/m``, ``x_{n+1} = x_n + dt v_{n+1/2}``, then each
subsystem updates its state to n+1 and adds its forces at n+1. The step is
``TSSFAC * min(dt_tissue, dt_plate, dt_contact)`` from the previous force evaluation
(LS-DYNA Theory Manual, time step control). The loop runs ``n_steps`` at most per call
(a chunk), so the caller checks progress, cancellation and leases between chunks.

Kinetic energy is booked at whole steps as ``1/2 m v_{n-1/2} . v_{n+1/2}`` (the leapfrog's
conserved kinetic energy for linear systems), so the ledger of an elastic run is flat to
second order in dt. ``ledger_n`` is the ledger at step n (kinetic energy at n with every work
slot booked up to n), the one the probes and the guard read.

Effect slot: ``source`` rows ``(kind, index, component, amplitude, t_on, t_off, damping)``
add built-in per-step source terms between t_on and t_off: kind 0 = none, 1 = a constant
nodal force on the tissue, 2 = a constant nodal force on the laminate, 3 = a linear spring
(stiffness ``amplitude``, dashpot ``damping``) holding a laminate degree of freedom to its
initial position (an elastic edge restraint), 4 = the same on a tissue node. Their work is
booked as EXTERNAL. They are data, so a new combination needs no recompilation.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .contact import contact_forces
from .ledger import CONTACT, ERODED, EXTERNAL, KINETIC
from .penetration import (
    PH_RIDING,
    PS_PHASE,
    PS_V,
    PS_WORK,
    TWO_PI,
    conoid_load,
    conoid_mean_velocity,
    conoid_radius,
    penetration_step,
    projectile_kinetic_energy,
    target_mass_within,
)
from .plate import plate_forces
from .tissue import tissue_forces

# clock (float64 array)
CL_T = 0  # current time (s)
CL_DT_RAW = 1  # stable step from the last force evaluation, before TSSFAC (s)
CL_DT = 2  # the last step taken (s)
CL_STEPS = 3  # steps taken
CL_T_END = 4  # end time (s)
CL_TSSFAC = 5
CL_DT_MIN = 6  # smallest step taken (s)
N_CLOCK = 7

# return codes
RUN_CHUNK_DONE = 0
RUN_FINISHED = 1
RUN_TISSUE_FAILED = 2
RUN_NONFINITE = 3

# probe kinds: what one history column reads
PR_TISSUE_DISP_Z = 0
PR_TISSUE_VEL_Z = 1
PR_TISSUE_PRESSURE = 2
PR_TISSUE_VM = 3
PR_PLATE_DISP_W = 4
PR_PLATE_VEL_W = 5
PR_PROJECTILE = 6
PR_LEDGER = 7
PR_TIME_STEP = 8

# source rows
SRC_KIND = 0
SRC_INDEX = 1
SRC_COMP = 2
SRC_AMP = 3
SRC_T_ON = 4
SRC_T_OFF = 5
SRC_DAMP = 6
N_SRC = 7


@numba.njit(cache=True, nogil=True)
def _probe(kind, index, px, px0, pv, tx, tx0, tv, tp, tvm, proj, ledger, clock):
    if kind == PR_TISSUE_DISP_Z:
        return tx[index, 1] - tx0[index, 1]
    if kind == PR_TISSUE_VEL_Z:
        return tv[index, 1]
    if kind == PR_TISSUE_PRESSURE:
        return tp[index]
    if kind == PR_TISSUE_VM:
        return tvm[index]
    if kind == PR_PLATE_DISP_W:
        return px[index, 1] - px0[index, 1]
    if kind == PR_PLATE_VEL_W:
        return pv[index, 1]
    if kind == PR_PROJECTILE:
        return proj[index]
    if kind == PR_LEDGER:
        return ledger[index]
    if kind == PR_TIME_STEP:
        return clock[CL_DT]
    return 0.0


@numba.njit(cache=True, nogil=True)
def _apply_sources(source, t, pf, tf, has_tissue, ledger, px, px0, pv, tx, tx0, tv, dt):
    for k in range(source.shape[0]):
        kind = int(source[k, SRC_KIND])
        if kind == 0 or t < source[k, SRC_T_ON] or t >= source[k, SRC_T_OFF]:
            continue
        i = int(source[k, SRC_INDEX])
        c = int(source[k, SRC_COMP])
        amp = source[k, SRC_AMP]
        damp = source[k, SRC_DAMP]
        if kind == 1 and has_tissue:
            tf[i, c] += amp
            ledger[EXTERNAL] += amp * tv[i, c] * dt
        elif kind == 2:
            pf[i, c] += amp
            ledger[EXTERNAL] += amp * pv[i, c] * dt
        elif kind == 3:
            force = -amp * (px[i, c] - px0[i, c]) - damp * pv[i, c]
            pf[i, c] += force
            ledger[EXTERNAL] += force * pv[i, c] * dt
        elif kind == 4 and has_tissue:
            force = -amp * (tx[i, c] - tx0[i, c]) - damp * tv[i, c]
            tf[i, c] += force
            ledger[EXTERNAL] += force * tv[i, c] * dt


@numba.njit(cache=True, nogil=True)
def evaluate_forces(
    dt,
    proj,
    proj_params,
    pr0,
    px,
    px0,
    ppsi,
    pv,
    pvpsi,
    pm,
    pseg,
    pparams,
    pf,
    pfc,
    pm_psi,
    pseg_out,
    half_thickness,
    has_tissue,
    tx,
    tx0,
    tv,
    tconn,
    tmat,
    tmat_table,
    tstress,
    thist,
    thg,
    tf,
    tp,
    tvm,
    tstatus,
    surf,
    kc,
    cc,
    gap0,
    contact_potential,
    q1,
    q2,
    hg_coef,
    ledger,
    source,
    t,
    dt_contact,
):
    """Forces at the current configuration (state updated to it); returns the raw stable step.

    ``dt_contact`` bounds the step from outside the kernels (contact penalty, source springs).

    ``pfc`` (n, 2) receives the conoid load alone (its W column), so the driver can book the
    work the rod actually does on the laminate.
    """
    pf[:, :] = 0.0
    pm_psi[:] = 0.0
    dt_raw = plate_forces(pr0, px, ppsi, pv, pvpsi, pseg, pparams, dt, pf, pm_psi, ledger, pseg_out)
    a = conoid_radius(proj_params, t)
    m_t = target_mass_within(px[:, 0], pm, a)
    if dt > 0.0:
        # the riding rod's collision partner is the conoid's mass, so it meets the conoid's
        # velocity, not the light centre node's (penetration.py); eroding, the centre's
        v_t = pv[0, 1]
        if proj[PS_PHASE] == PH_RIDING:
            v_t = conoid_mean_velocity(px[:, 0], pv[:, 1], a)
        force = penetration_step(proj, proj_params, v_t, m_t, dt, ledger)
    else:
        force = 0.0
    pfc[:, 1] = 0.0
    conoid_load(px[:, 0], force, a, pfc)
    pf[:, 1] += pfc[:, 1]
    if has_tissue:
        tf[:, :] = 0.0
        dt_t = tissue_forces(
            tx, tv, tconn, tmat, tmat_table, tstress, thist, thg, q1, q2, hg_coef, dt, tf,
            ledger, tp, tvm, tstatus,
        )  # fmt: skip
        dt_raw = min(dt_raw, dt_t)
        contact_forces(
            px, pv, pf, half_thickness, tx, tv, tf, surf, kc, cc, gap0, dt, ledger, CONTACT,
            contact_potential,
        )  # fmt: skip
    _apply_sources(source, t, pf, tf, has_tissue, ledger, px, px0, pv, tx, tx0, tv, dt)
    return min(dt_raw, dt_contact)


@numba.njit(cache=True, nogil=True)
def advance(
    n_steps,
    clock,
    proj,
    proj_params,
    pr0,
    px,
    px0,
    ppsi,
    pv,
    pvpsi,
    pm,
    pm_rot,
    pfix,
    pseg,
    pparams,
    pf,
    pfc,
    pm_psi,
    pseg_out,
    half_thickness,
    has_tissue,
    tx,
    tx0,
    tv,
    tm,
    tfix,
    tconn,
    tmat,
    tmat_table,
    tstress,
    thist,
    thg,
    tf,
    tp,
    tvm,
    tstatus,
    surf,
    kc,
    cc,
    gap0,
    contact_potential,
    q1,
    q2,
    hg_coef,
    ledger,
    ledger_n,
    source,
    probe_kind,
    probe_index,
    ch_prev,
    ch_now,
    out,
    out_dt,
    out_next,
    dt_contact,
):
    """Take up to ``n_steps`` steps; returns a RUN_* code.

    Fixed degrees of freedom: ``pfix`` (n, 3) and ``tfix`` (nn, 2) are 1.0 where the velocity
    is held at zero (axis, frame, support). ``out`` (n_out, n_probes) receives the probes
    interpolated linearly to ``k * out_dt``; ``out_next`` (1,) int64 is the next row to write.
    """
    tssfac = clock[CL_TSSFAC]
    n_out = out.shape[0]
    n_pr = probe_kind.shape[0]
    for _ in range(n_steps):
        t = clock[CL_T]
        if t >= clock[CL_T_END] - 1e-15:
            return RUN_FINISHED
        dt = tssfac * clock[CL_DT_RAW]
        if dt < clock[CL_DT_MIN]:
            clock[CL_DT_MIN] = dt  # the stable step, before the last step is clipped to t_end
        if t + dt > clock[CL_T_END]:
            dt = clock[CL_T_END] - t
        # central difference with a varying step:
        # v_{n+1/2} = v_{n-1/2} + a_n (dt_{n-1/2} + dt_{n+1/2})/2
        # (LS-DYNA Theory Manual, time integration); the first step starts from rest at half a step
        dtv = 0.5 * (clock[CL_DT] + dt)
        ke = 0.0
        w_rod = 0.0  # work of the conoid load on the laminate over this update (J/rad)
        # velocities to n+1/2 and positions to n+1 (laminate)
        for i in range(px.shape[0]):
            for c in range(2):
                v_old = pv[i, c]
                v_new = (v_old + dtv * pf[i, c] / pm[i]) * (1.0 - pfix[i, c])
                ke += 0.5 * pm[i] * v_old * v_new
                w_rod += pfc[i, c] * 0.5 * (v_old + v_new) * dtv
                pv[i, c] = v_new
                px[i, c] += dt * v_new
            w_old = pvpsi[i]
            w_new = (w_old + dtv * pm_psi[i] / pm_rot[i]) * (1.0 - pfix[i, 2])
            ke += 0.5 * pm_rot[i] * w_old * w_new
            pvpsi[i] = w_new
            ppsi[i] += dt * w_new
        if has_tissue:
            for i in range(tx.shape[0]):
                for c in range(2):
                    v_old = tv[i, c]
                    v_new = (v_old + dtv * tf[i, c] / tm[i]) * (1.0 - tfix[i, c])
                    ke += 0.5 * tm[i] * v_old * v_new
                    tv[i, c] = v_new
                    tx[i, c] += dt * v_new
        # ERODED is the rod's kinetic energy lost minus the work it actually did on the
        # laminate, as the laminate received it (the kernel's own trapezoid estimate is
        # replaced: its work is added back below)
        ledger[ERODED] -= w_rod
        # the balance is taken here, at step n: kinetic energy at n with every other slot as
        # booked up to n (the force call below books the work of n -> n+1)
        ledger[KINETIC] = ke + projectile_kinetic_energy(proj)
        for k in range(ledger.shape[0]):
            ledger_n[k] = ledger[k]
        t_new = t + dt
        work_est = proj[PS_WORK]
        dt_raw = evaluate_forces(
            dt, proj, proj_params, pr0, px, px0, ppsi, pv, pvpsi, pm, pseg, pparams, pf, pfc,
            pm_psi, pseg_out, half_thickness, has_tissue, tx, tx0, tv, tconn, tmat, tmat_table,
            tstress,
            thist, thg, tf, tp, tvm, tstatus, surf, kc, cc, gap0, contact_potential, q1, q2,
            hg_coef, ledger,
            source, t_new, dt_contact,
        )  # fmt: skip
        ledger[ERODED] += (proj[PS_WORK] - work_est) / TWO_PI
        clock[CL_T] = t_new
        clock[CL_DT] = dt
        clock[CL_DT_RAW] = dt_raw
        clock[CL_STEPS] += 1.0
        if tstatus[0] != 0:
            return RUN_TISSUE_FAILED
        if not (math.isfinite(dt_raw) and math.isfinite(px[0, 1]) and math.isfinite(proj[PS_V])):
            return RUN_NONFINITE
        # probes, interpolated onto the output grid
        for k in range(n_pr):
            ch_prev[k] = ch_now[k]
            ch_now[k] = _probe(
                probe_kind[k], probe_index[k], px, px0, pv, tx, tx0, tv, tp, tvm, proj, ledger_n,
                clock,
            )  # fmt: skip
        while out_next[0] < n_out and out_next[0] * out_dt <= t_new + 1e-15:
            row = out_next[0]
            w = (row * out_dt - t) / dt if dt > 0.0 else 1.0
            for k in range(n_pr):
                out[row, k] = ch_prev[k] + w * (ch_now[k] - ch_prev[k])
            out_next[0] += 1
    return RUN_CHUNK_DONE


def new_clock(t_end: float, tssfac: float) -> np.ndarray:
    clock = np.zeros(N_CLOCK)
    clock[CL_T_END] = t_end
    clock[CL_TSSFAC] = tssfac
    clock[CL_DT_MIN] = 1e30
    return clock
