"""babt solver: a reduced-order explicit model of behind-armour blunt trauma.

``simulate(spec)`` takes a job spec (``solver.spec.JobSpec``) and returns a ``Result``: the
summary of RESULT.md and the time histories. Pure library: no HTTP, no database.
"""

from __future__ import annotations

from . import _numba_cache

_numba_cache.configure()

from collections.abc import Callable  # noqa: E402

from . import presets  # noqa: E402, F401
from .errors import SolverCancelled, SolverError, SpecError  # noqa: E402
from .result import Histories, Result  # noqa: E402
from .spec import JobSpec, canonical_json, parse_spec, spec_sha256  # noqa: E402
from .version import __version__, solver_version  # noqa: E402

ProgressFn = Callable[[float, str], None]
CancelledFn = Callable[[], bool]


def simulate(
    spec: JobSpec,
    progress: ProgressFn | None = None,
    cancelled: CancelledFn | None = None,
) -> Result:
    """Run the spec. ``progress(fraction, stage)`` and ``cancelled()`` are called between chunks.

    Raises ``SolverError`` for a deterministic failure and ``SolverCancelled`` when
    ``cancelled()`` answered True. The same spec always gives identical numbers.
    """
    from .model import simulate as _simulate

    return _simulate(spec, progress=progress, cancelled=cancelled)


def warm_up() -> None:
    """Compile (or load from numba's cache) every kernel by running a tiny problem."""
    from .model import warm_up as _warm_up

    _warm_up()


__all__ = [
    "Histories",
    "JobSpec",
    "Result",
    "SolverCancelled",
    "SolverError",
    "SpecError",
    "__version__",
    "canonical_json",
    "parse_spec",
    "simulate",
    "solver_version",
    "spec_sha256",
    "warm_up",
]
