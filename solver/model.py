"""``simulate``: build one shot's arrays, run the chunked explicit loop, guard it, summarise.

The time loop itself is ``kernels.timeloop.advance``; this module owns what happens between
chunks (progress, cancellation, the energy-balance guard) and turns the probe table into the
channels of RESULT.md.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from . import presets
from .assembly import (
    HOURGLASS_COEFFICIENT,
    ShotModel,
    build_laminate,
    build_projectile,
    build_tissue,
    contact_arrays,
)
from .carrier import strap_rows
from .effects import Effect, catalog
from .errors import SolverCancelled, SolverError
from .kernels import ledger as lg
from .kernels import timeloop as tl
from .kernels.penetration import PS_FORCE, PS_PHASE, PS_WORK
from .kernels.plate import N_SEG_OUT
from .outputs.convergence import convergence_report
from .result import Histories, Result
from .sensors import block_probes, plate_probes, thorax_probes
from .spec import ExpandedShot, ExpandedSpec, JobSpec, SolverSettings, expand, spec_sha256
from .state import (
    ContactState,
    LaminateState,
    ProjectileState,
    body_state,
    empty_body,
    empty_contact,
    new_ledger,
    new_recorder,
    new_sources,
)
from .tissue_mesh import tangled_elements
from .vc_sampling import muscle_node_sets, vc_reading, vc_sampler

CHUNK_STEPS = 1000
ENERGY_GUARD_PCT = 5.0  # a run whose ledger is off by more than this stops [A]
STEP_BUDGET = 2_000_000  # steps per shot before the run is stopped as runaway
DT_COLLAPSE_FACTOR = 1.0e-3  # a step below this fraction of the first stops the run
STAGE_NAMES = ((8e-6, "stage I"), (31e-6, "stage II"), (72e-6, "stage III"), (math.inf, "stage IV"))
TWO_PI = 2.0 * math.pi

SETUP_OF_SITE = {
    "am50_right_anterior": "thorax",
    "free_standing_frame": "free_standing",
    "filling_block": "filling_block",
}


def _setup_of(site_preset: str, site: dict[str, Any]) -> str:
    if site.get("body") is None:
        return "free_standing"
    return SETUP_OF_SITE.get(
        site_preset, "thorax" if "muscle" in site.get("tissues", {}) else "filling_block"
    )


def build_shot(
    expanded: ExpandedSpec, shot: ExpandedShot, offset_xy_m: tuple[float, float] = (0.0, 0.0)
) -> ShotModel:
    """All arrays of one shot of an expanded spec, axisymmetric about its own impact point;
    ``offset_xy_m`` places the fixed sensors relative to it (shot sequences)."""
    solver = expanded.solver
    scale = solver.mesh_scale
    site_name = expanded.impact_site.preset
    site = presets.load("impact_sites", site_name)
    setup = _setup_of(site_name, site)
    proj, proj_params, m_p = build_projectile(expanded, shot.velocity_m_s, shot.obliquity_deg)
    plate, pfix, h = build_laminate(expanded, scale, clamped=site.get("edge") == "clamped")
    standoff = expanded.armor.standoff_mm * 1e-3
    px0 = plate.X0.copy()
    px0[:, 1] -= 0.5 * h + standoff  # back face at z = -standoff, body surface at z = 0
    probes = plate_probes()
    geom = None
    if site.get("body") is not None:
        geom, tx0, conn, names, table, mat, elem_tissue, tmass, tfix = build_tissue(
            site, expanded, scale
        )
        surf, kc, cc, gap0, dt_c = contact_arrays(
            tx0, conn, mat, table, tmass, 0.0, solver.contact_penalty_scale
        )
        probes += (
            thorax_probes(geom, tx0, conn, offset_xy_m) if setup == "thorax" else block_probes(tx0)
        )
        has_tissue = True
    else:
        tx0 = np.zeros((4, 2))
        tx0[1:3, 0] = 1.0
        tx0[2:, 1] = 1.0
        conn = np.array([[0, 1, 2, 3]], dtype=np.int64)
        names, table = ["none"], np.zeros((1, 28))
        mat = elem_tissue = np.zeros(1, dtype=np.int64)
        tmass = np.ones(4)
        tfix = np.ones((4, 2))
        surf = np.zeros(0, dtype=np.int64)
        kc = cc = gap0 = np.zeros(0)
        dt_c = 1e30
        has_tissue = False
    return ShotModel(
        setup=setup,
        proj=proj,
        proj_params=proj_params,
        projectile_mass_kg=m_p,
        plate=plate,
        px=px0.copy(),
        px0=px0,
        pfix=pfix,
        half_thickness=0.5 * h,
        has_tissue=has_tissue,
        tx0=tx0,
        tconn=conn,
        tmat=np.asarray(mat, dtype=np.int64),
        tmat_table=np.ascontiguousarray(table),
        tissue_mass=tmass,
        tfix=tfix,
        tissue_names=names,
        elem_tissue=elem_tissue,
        surf=surf,
        kc=kc,
        cc=cc,
        gap0=gap0,
        dt_contact=dt_c,
        probes=probes,
        source=(
            strap_rows(
                plate.n_nodes - 1,
                expanded.armor.carrier_preload_n,
                expanded.armor.carrier_stiffness_n_mm * 1e3,
            )
            if has_tissue and site.get("edge") != "clamped"
            else np.zeros((0, tl.N_SRC))
        ),
        geometry=geom,
        d0_mm=expanded.impact_site.muscle_d0_mm if setup == "thorax" else None,
        vc_filter_cfc=expanded.impact_site.vc_filter_cfc,
        vc_reading=vc_reading(expanded) if setup == "thorax" else None,
        vc_node_sets=(
            muscle_node_sets(geom, tx0, expanded.impact_site.vc_region_radius_mm * 1e-3)
            if setup == "thorax" and geom is not None
            else []
        ),
        info={
            "insert_curvature_radius_m": (
                expanded.armor.curvature_radius_mm * 1e-3
                if expanded.armor.curvature_radius_mm is not None
                else None
            ),
            "standoff_m": standoff,
        },
    )


def shot_states(model: ShotModel, solver: SolverSettings, n_out: int, out_dt: float):
    """The typed states (``solver.state``) of one shot, built from its assembled arrays."""
    plate = model.plate
    n_p = plate.n_nodes
    laminate = LaminateState(
        reference_radius=plate.r0, position=model.px, initial_position=model.px0,
        rotation=np.zeros(n_p), velocity=np.zeros((n_p, 2)), rotation_rate=np.zeros(n_p),
        mass=plate.mass, rotary_inertia=plate.mass_psi, fixed=model.pfix,
        prescribed_velocity=np.zeros((n_p, 3)), segment_state=plate.seg_state.copy(),
        params=plate.params, force=np.zeros((n_p, 2)), rod_force=np.zeros((n_p, 2)),
        held_force=np.zeros((n_p, 2)),
        moment=np.zeros(n_p), segment_output=np.zeros((n_p - 1, N_SEG_OUT)),
        half_thickness=float(model.half_thickness), damping_alpha=0.0, active=True,
    )  # fmt: skip
    if model.has_tissue:
        body = body_state(
            model.tx0, model.tconn, model.tmat, model.tmat_table, mass=model.tissue_mass,
            fixed=model.tfix, bulk_q1=solver.q1, bulk_q2=solver.q2,
            hourglass_coefficient=HOURGLASS_COEFFICIENT,
        )  # fmt: skip
        contact = ContactState(model.surf, model.kc, model.cc, model.gap0, np.zeros(1))
    else:
        body, contact = empty_body(), empty_contact()
    kinds = [p[1] for p in model.probes] + [tl.PR_LEDGER] * lg.N_SLOTS + [tl.PR_TIME_STEP]
    index = [p[2] for p in model.probes] + list(range(lg.N_SLOTS)) + [0]
    return (
        ProjectileState(model.proj, model.proj_params, True),
        laminate,
        contact,
        body,
        new_sources(model.source),
        new_ledger(),
        new_recorder(kinds, index, n_out, out_dt),
        vc_sampler(model, solver.t_end_us * 1e-6, out_dt),
    )


def run_shot(
    model: ShotModel,
    solver: SolverSettings,
    *,
    progress: Callable[[float, str], None] | None = None,
    cancelled: Callable[[], bool] | None = None,
    progress_span: tuple[float, float] = (0.0, 1.0),
    stage_prefix: str = "",
) -> dict[str, Any]:
    """Run one shot to ``t_end``; returns the raw probe table, ledger history and counters."""
    t_end = solver.t_end_us * 1e-6
    out_dt = solver.output_interval_us * 1e-6
    n_out = int(math.floor(t_end / out_dt + 1e-9)) + 1
    states = shot_states(model, solver, n_out, out_dt)
    projectile, laminate, contact, body, sources, energy, recorder, sampler = states
    clock = tl.new_clock(t_end, solver.tssfac, min(model.dt_contact, source_stable_dt(model)))
    # initial force evaluation (dt = 0: no state change) gives the first stable step
    clock[tl.CL_DT_RAW] = tl.evaluate_forces(0.0, 0.0, clock, *states[:6])
    dt_first = clock[tl.CL_DT_RAW] * solver.tssfac
    e0 = 0.5 * model.projectile_mass_kg * model.proj[0] ** 2 / TWO_PI
    energy.slots[lg.KINETIC] = e0
    energy.at_step[:] = energy.slots
    tl.start_recording(recorder, projectile, laminate, body, energy.at_step, clock)
    tl.start_recording(sampler, projectile, laminate, body, energy.at_step, clock)
    lo, hi = progress_span
    # mesh quality, checked after every chunk (CHUNK_STEPS steps) and so at the end: the most
    # tangled elements seen and the first check that saw any (tissue_mesh.tangled_elements)
    tangled_max, tangled_first_us = 0, None
    while True:
        if cancelled is not None and cancelled():
            raise SolverCancelled(f"cancelled at t = {clock[tl.CL_T] * 1e6:.1f} us")
        if model.step_terms:
            code = _advance_with_terms(model, clock, states)
        else:
            code = tl.advance(CHUNK_STEPS, clock, *states)
        t = clock[tl.CL_T]
        if model.has_tissue and code != tl.RUN_TISSUE_FAILED:
            n_tangled = tangled_elements(body.position, model.tconn)
            if n_tangled and tangled_first_us is None:
                tangled_first_us = t * 1e6
            tangled_max = max(tangled_max, n_tangled)
        if code == tl.RUN_TISSUE_FAILED:
            what = {1: "inverted_element", 2: "nonfinite"}.get(int(body.status[0]), "tissue_failed")
            e = int(body.status[1])
            tissue = (
                model.tissue_names[int(model.elem_tissue[e])]
                if 0 <= e < len(model.elem_tissue)
                else "?"
            )
            raise SolverError(what, f"tissue element {e} ({tissue}) failed", t_us=t * 1e6)
        if code == tl.RUN_NONFINITE:
            raise SolverError(
                "nonfinite", "NaN or Inf in the laminate or projectile state", t_us=t * 1e6
            )
        dt_stable = clock[tl.CL_DT_RAW] * solver.tssfac
        if dt_stable < DT_COLLAPSE_FACTOR * dt_first:
            raise SolverError(
                "time_step_collapse",
                f"stable step fell to {dt_stable:.3e} s from {dt_first:.3e} s",
                t_us=t * 1e6,
            )
        if clock[tl.CL_STEPS] > STEP_BUDGET:
            raise SolverError("step_budget", f"more than {STEP_BUDGET} steps", t_us=t * 1e6)
        err = balance_error_pct(energy.at_step, e0)
        if not math.isfinite(err) or err > ENERGY_GUARD_PCT:
            raise SolverError("energy_balance", f"energy ledger off by {err:.2f} %", t_us=t * 1e6)
        if progress is not None:
            progress(lo + (hi - lo) * min(1.0, t / t_end), stage_prefix + stage_name(t))
        if code == tl.RUN_FINISHED:
            break
    n_probes = len(model.probes)
    return {
        "out": recorder.rows,
        "names": [p[0] for p in model.probes],
        "ledger_cols": slice(n_probes, n_probes + lg.N_SLOTS),
        "dt_col": recorder.probe_kind.shape[0] - 1,
        "ledger": energy.at_step.copy(),
        "e0": e0,
        "steps": int(clock[tl.CL_STEPS]),
        "laminate_steps": int(clock[tl.CL_SUBSTEPS]),
        "dt_min_s": float(clock[tl.CL_DT_MIN]),
        "dt_first_s": float(dt_first),
        "plate_state": laminate.segment_state,
        "plate_x": model.px.copy(),
        "tangled_max": tangled_max,
        "chunk_steps": CHUNK_STEPS,
        "tangled_first_us": tangled_first_us,
        "projectile": model.proj.copy(),
        "phase": float(model.proj[PS_PHASE]),
        "work_on_target_j": float(model.proj[PS_WORK]),
        "last_force_n": float(model.proj[PS_FORCE]),
        "vc_samples": {
            "t_s": sampler.phase_s + sampler.interval_s * np.arange(int(sampler.next_row[0])),
            "outer_m": sampler.rows[: int(sampler.next_row[0]), 0].copy()
            if sampler.rows.shape[1]
            else np.zeros(0),
            "inner_m": sampler.rows[: int(sampler.next_row[0]), 1].copy()
            if sampler.rows.shape[1]
            else np.zeros(0),
        },
    }


def _advance_with_terms(model: ShotModel, clock: np.ndarray, states: tuple) -> int:
    """One chunk, one step per call, with the plugins' compiled source terms between steps.

    The built-in terms run inside the compiled loop; a plugin's term is its own ``njit``
    function (compiled and cached in its own module), so the core is never recompiled for it.
    The price is a Python call per step (tens of microseconds).
    """
    laminate, body, energy = states[1], states[3], states[5]
    code = tl.RUN_CHUNK_DONE
    for _ in range(CHUNK_STEPS):
        code = tl.advance(1, clock, *states)
        if code != tl.RUN_CHUNK_DONE:
            return code
        for term, params in model.step_terms:
            term(
                clock[tl.CL_T], clock[tl.CL_DT], params, laminate.position, laminate.velocity,
                laminate.force, body.position, body.velocity, body.force, energy.slots,
            )  # fmt: skip
    return code


def source_stable_dt(model: ShotModel) -> float:
    """Stable step of the springs in the source table, 2 sqrt(m/k) per sprung node."""
    dt = 1.0e30
    for row in model.source:
        kind = int(row[tl.SRC_KIND])
        k = row[tl.SRC_DAMP] if kind == 7 else row[tl.SRC_AMP]
        if kind in (3, 4, 7) and k > 0.0:
            m = (
                model.tissue_mass[int(row[tl.SRC_INDEX])]
                if kind == 4
                else model.plate.mass[int(row[tl.SRC_INDEX])]
            )
            dt = min(dt, 2.0 * math.sqrt(m / k))
    return dt


def balance_error_pct(ledger: np.ndarray, e0: float) -> float:
    """100 |E_total - E_0 - W_ext| / E_0, with E_total the sum of the ledger's slots."""
    total = (
        ledger[lg.KINETIC] + ledger[lg.INTERNAL] + ledger[lg.VISCOUS] + ledger[lg.HOURGLASS]
        + ledger[lg.CONTACT] + ledger[lg.ERODED] + ledger[lg.DRAWIN_FRICTION]
    )  # fmt: skip
    return 100.0 * abs(total - e0 - ledger[lg.EXTERNAL]) / max(e0, 1e-30)


def stage_name(t: float) -> str:
    for end, name in STAGE_NAMES:
        if t < end:
            return name
    return STAGE_NAMES[-1][1]


def simulate(
    spec: JobSpec,
    *,
    progress: Callable[[float, str], None] | None = None,
    cancelled: Callable[[], bool] | None = None,
) -> Result:
    """Run every shot of the spec; see ``solver.simulate``."""
    from .report import element_cycles, group_table, shot_histories, shot_summary
    from .sequence import finish_shot, new_memory, prepare_shot
    from .version import solver_version

    wall0 = time.perf_counter()
    expanded = expand(spec)
    sequence = expanded.shots
    shots = expanded.shot_list()
    effects = [(catalog()[e.name], e.params) for e in expanded.effects]
    out_dt = expanded.solver.output_interval_us * 1e-6
    memory = new_memory(expanded)
    summaries, histories = [], []
    cycles = steps = laminate_steps = 0
    dt_min = math.inf
    n = len(shots)
    for k, shot in enumerate(shots):
        centre = (shot.offset_x_mm * 1e-3, shot.offset_y_mm * 1e-3)
        model = build_shot(expanded, shot, centre)
        carry = prepare_shot(model, memory, centre, expanded)
        apply_physical_effects(model, effects)
        try:
            raw = run_shot(
                model,
                expanded.solver,
                progress=progress,
                cancelled=cancelled,
                progress_span=(k / n, (k + 1) / n),
                stage_prefix=f"shot {k + 1}/{n}: " if sequence else "",
            )
        except SolverError as err:
            if not sequence:
                raise
            # a sequence's failure names the shot it happened in
            raise SolverError(err.reason, f"shot {k + 1}/{n}: {err.detail}", t_us=err.t_us) from err
        hist = shot_histories(model, raw, out_dt)
        apply_measurement_effects(hist, effects)
        for channel, values in hist.channels.items():
            if not np.all(np.isfinite(values)):
                raise SolverError("nonfinite", f"channel {channel} holds NaN or Inf")
        summary = shot_summary(
            model,
            raw,
            hist,
            expanded.impact_site.preset,
            armor_layers=[layer.model_dump() for layer in expanded.armor.layers],
            velocity_m_s=shot.velocity_m_s,
        )
        if sequence:
            summary["shot"] = {"index": k + 1, "velocity_m_s": shot.velocity_m_s, **carry}
        finish_shot(model, raw, memory, centre)
        summaries.append(summary)
        histories.append(hist)
        cycles += element_cycles(model, raw["steps"], raw["laminate_steps"])
        steps += raw["steps"]
        laminate_steps += raw["laminate_steps"]
        dt_min = min(dt_min, raw["dt_min_s"])
    top = dict(summaries[0])
    if sequence:
        top["shots"] = summaries
        top["group"] = group_table(summaries)
    top["provenance"] = {
        "solver_version": solver_version(),
        "spec_sha256": spec_sha256(spec),
        "effects": [{"name": e.name, "params": p, "version": e.version} for e, p in effects],
        "element_cycles": cycles,
        "steps": steps,
        "laminate_steps": laminate_steps,
        "dt_min_us": dt_min * 1e6,
        "tissue_elements": model.n_elements,
        "laminate_segments": model.plate.n_nodes - 1,
        "fidelity": "2d_axisymmetric" if model.has_tissue else "laminate_only",
        "shots": n,
        "wall_s": time.perf_counter() - wall0,
    }
    if expanded.solver.convergence_check:
        fine = _half_mesh(spec, progress, cancelled)
        top["convergence"] = convergence_report(top, fine, expanded.solver.mesh_scale)
        top["provenance"]["wall_s"] = time.perf_counter() - wall0
    return Result(summary=top, histories=histories)


def _half_mesh(spec: JobSpec, progress, cancelled) -> dict[str, Any]:
    """The first shot's summary of the same spec at half the element size."""
    solver = spec.solver.model_copy(
        update={"mesh_scale": 0.5 * spec.solver.mesh_scale, "convergence_check": False}
    )
    finer = spec.model_copy(update={"solver": solver})
    return simulate(finer, progress=progress, cancelled=cancelled).summary


def apply_physical_effects(
    model: ShotModel, effects: list[tuple[Effect, dict[str, float]]]
) -> None:
    """Let each physical effect edit the shot's arrays (data only) before the time loop."""
    for effect, params in effects:
        if effect.apply is not None:
            effect.apply(model, params)


def apply_measurement_effects(
    hist: Histories, effects: list[tuple[Effect, dict[str, float]]]
) -> None:
    """Let each measurement-chain effect transform the recorded channels after the run."""
    for effect, params in effects:
        if effect.transform is not None:
            effect.transform(hist, params)


def _digest_into(h: Any, value: Any) -> None:
    """Feed a model field into a hash: arrays by dtype, shape and bytes; containers in order."""
    if isinstance(value, np.ndarray):
        h.update(f"{value.dtype}{value.shape}".encode())
        h.update(np.ascontiguousarray(value).tobytes())
    elif isinstance(value, dict):
        for k in sorted(value, key=str):
            h.update(str(k).encode())
            _digest_into(h, value[k])
    elif isinstance(value, list | tuple):
        h.update(f"{type(value).__name__}{len(value)}".encode())
        for v in value:
            _digest_into(h, v)
    elif hasattr(value, "__dict__") and not callable(value):
        _digest_into(h, vars(value))
    else:
        h.update(repr(value).encode())


def model_fingerprint(spec: JobSpec) -> str | None:
    """SHA-256 of what the time loop of a single-shot spec reads, effects applied.

    Two specs with the same fingerprint give the same histories (the loop is deterministic):
    an effect that changes nothing in a set-up (a tissue effect on the insert alone) leaves
    that set-up's fingerprint unchanged. The solver settings and the measurement-chain
    effects are part of it. None for a shot sequence (a shot's model depends on the earlier
    shots' results).
    """
    import hashlib

    from .sequence import new_memory, prepare_shot

    expanded = expand(spec)
    if expanded.shots:
        return None
    shot = expanded.shot_list()[0]
    effects = [(catalog()[e.name], e.params) for e in expanded.effects]
    centre = (shot.offset_x_mm * 1e-3, shot.offset_y_mm * 1e-3)
    model = build_shot(expanded, shot, centre)
    prepare_shot(model, new_memory(expanded), centre, expanded)
    apply_physical_effects(model, effects)
    h = hashlib.sha256()
    _digest_into(h, {k: v for k, v in vars(model).items() if k != "step_terms"})
    h.update(expanded.solver.model_dump_json().encode())
    _digest_into(h, [(e.name, p) for e, p in effects if e.transform is not None])
    _digest_into(h, [(id(term), params) for term, params in model.step_terms])
    return h.hexdigest()


def warm_up() -> None:
    """Compile or load every kernel: a short thorax run on a coarse mesh."""
    from .spec import parse_spec

    spec = parse_spec(
        {
            "projectile": {"velocity_m_s": 400.0},
            "impact_site": {"preset": "am50_right_anterior"},
            "solver": {"t_end_us": 100.0, "output_interval_us": 10.0, "mesh_scale": 4.0},
        }
    )
    expanded = expand(spec)
    run_shot(build_shot(expanded, expanded.shot_list()[0]), expanded.solver)
