"""The ``simulation`` job kind: one spec through ``solver.simulate``, with result reuse.

The solver is imported here, in the worker, never in the API process. A cached result is
reused only when the spec hash, the solver version and the version of every effect plugin the
spec uses all match (SPEC.md), and only within the tenant that made it: another tenant's
stored result would tell that someone ran this configuration (an answer in milliseconds).
"""

from __future__ import annotations

import hashlib
import time

from . import kinds, results

KIND = "simulation"


def plugin_versions(spec: object) -> dict[str, str]:
    """Versions of the effect plugins a spec uses, by effect name."""
    from solver.effects import catalog

    effects = catalog()
    return {e.name: effects[e.name].version for e in spec.effects}  # type: ignore[attr-defined]


def tenant_cache_key(tenant_id: int, key: str) -> str:
    """``key`` (spec, solver and plugin versions) within one tenant."""
    return hashlib.sha256(f"{tenant_id}\n{key}".encode()).hexdigest()


def run(ctx: kinds.JobContext) -> kinds.Outcome:
    """Solve the job's spec; a SolverError propagates (the worker fails the job at once)."""
    import solver
    from solver.errors import SpecError
    from solver.spec import parse_spec, spec_sha256

    try:
        spec = parse_spec(ctx.payload["spec"])
    except SpecError as exc:  # stored valid, refused by this solver version: no retry helps
        raise kinds.PermanentFailure("invalid_spec", str(exc)) from None
    digest = spec_sha256(spec)
    version = solver.solver_version()
    plugins = plugin_versions(spec)
    key = tenant_cache_key(ctx.tenant_id, results.cache_key(digest, version, plugins))
    if ctx.settings.reuse_results:
        existing = results.find_result(ctx.db, key)
        if existing is not None:
            return kinds.Reused(existing)

    t0 = time.perf_counter()
    try:
        result = solver.simulate(spec, progress=ctx.progress, cancelled=ctx.cancelled)
    except solver.SolverCancelled:
        raise kinds.JobCancelled from None
    return kinds.Succeeded(
        summary=result.summary,
        histories=result.histories,
        cache_key=key,
        spec_sha256=digest,
        solver_version=version,
        plugin_versions=plugins,
        wall_s=time.perf_counter() - t0,
    )


kinds.register(KIND, run)
