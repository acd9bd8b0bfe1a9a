"""Errors the solver raises: bad input, a run that must stop, a run that was cancelled."""

from __future__ import annotations


class SpecError(ValueError):
    """A job spec that breaks a rule of SPEC.md; ``field`` is the dotted path of the bad field."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


class SolverError(RuntimeError):
    """A deterministic failure of a run (NaN, inverted element, broken energy balance, ...).

    Retrying the same spec gives the same failure, so the service fails such a job at once.
    ``reason`` is a short machine-readable word, ``detail`` the sentence for people.
    """

    def __init__(self, reason: str, detail: str, *, t_us: float | None = None) -> None:
        where = f" at t = {t_us:.2f} us" if t_us is not None else ""
        super().__init__(f"{reason}: {detail}{where}")
        self.reason = reason
        self.detail = detail
        self.t_us = t_us


class SolverCancelled(RuntimeError):
    """The caller's ``cancelled()`` answered True between two chunks of the time loop."""
