"""``AsyncClient``: ``Client``'s calls over ``httpx.AsyncClient``, each a coroutine."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Awaitable, Callable, Mapping, Sequence
from typing import Any, Literal, TypeVar

import httpx

from . import calls
from .base import (
    DEFAULT_TIMEOUT_S,
    DEFAULT_URL,
    PollSchedule,
    Progress,
    client_headers,
    make_policy,
    request_kwargs,
)
from .calls import Call, FileLike, HistoriesAs, SpecLike, SweepTableAs
from .errors import WaitTimeout, connection_failed, error_for
from .models import (
    Comparison,
    Job,
    JobPage,
    Measurement,
    Pareto,
    ResultSummary,
    Revision,
    Sensitivity,
    Study,
    Sweep,
)
from .retry import RetryPolicy

T = TypeVar("T")


class AsyncClient:
    """The babt API from asyncio: the same methods as ``Client`` (docs there), awaited.

    ``async with AsyncClient(base_url, api_key) as babt: job = await babt.submit(spec)``.
    """

    def __init__(
        self,
        base_url: str = DEFAULT_URL,
        api_key: str | None = None,
        *,
        timeout_s: float = DEFAULT_TIMEOUT_S,
        retries: int | RetryPolicy | None = None,
        poll: PollSchedule | None = None,
        http: httpx.AsyncClient | None = None,
        sleep: Callable[[float], Awaitable[None]] = asyncio.sleep,
    ) -> None:
        self.policy = make_policy(retries)
        self.poll = poll or PollSchedule()
        self._sleep = sleep
        self._own_http = http is None
        self._http = http or httpx.AsyncClient(base_url=base_url, timeout=timeout_s)
        self._headers = client_headers(api_key)

    async def aclose(self) -> None:
        if self._own_http:
            await self._http.aclose()

    async def __aenter__(self) -> AsyncClient:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()

    # sending

    async def _send(self, call: Call[T]) -> T:
        response = await self._response(call)
        if not response.is_success:
            raise error_for(response)
        return call.parse(response)

    async def _response(self, call: Call[Any]) -> httpx.Response:
        kwargs = request_kwargs(call)
        kwargs["headers"] = {**self._headers, **call.headers}
        attempt = 0
        while True:
            try:
                response: httpx.Response | None = await self._http.request(
                    call.method, call.path, **kwargs
                )
            except httpx.TransportError as exc:
                if not self.policy.should_retry(attempt, None):
                    raise connection_failed(exc, call.method, call.path) from exc
                response = None
            if response is not None and not self.policy.should_retry(attempt, response):
                return response
            await self._sleep(self.policy.delay_s(attempt, response))
            attempt += 1

    async def _wait(
        self,
        fetch: Callable[[], Awaitable[T]],
        done: Callable[[T], bool],
        *,
        what: str,
        progress: Progress | None,
        timeout_s: float | None,
    ) -> T:
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        interval = self.poll.first_s
        while True:
            state = await fetch()
            if progress is not None:
                progress(state)
            if done(state):
                return state
            if deadline is not None and time.monotonic() + interval > deadline:
                raise WaitTimeout(what, float(timeout_s or 0.0), state)
            await self._sleep(interval)
            interval = self.poll.next(interval)

    # jobs

    async def submit(
        self, spec: SpecLike, *, name: str | None = None, idempotency_key: str | None = None
    ) -> Job:
        """Queue a simulation of ``spec`` (a mapping, ``JobSpec`` or JSON file path)."""
        return await self._send(calls.submit(spec, name=name, idempotency_key=idempotency_key))

    async def job(self, job: Any) -> Job:
        return await self._send(calls.job(job))

    async def jobs(
        self,
        *,
        status: str | None = None,
        name: str | None = None,
        limit: int | None = None,
        cursor: str | None = None,
    ) -> JobPage:
        return await self._send(calls.jobs(status=status, name=name, limit=limit, cursor=cursor))

    async def cancel(self, job: Any) -> Job:
        return await self._send(calls.cancel(job))

    async def wait(
        self, job: Any, *, progress: Progress | None = None, timeout: float | None = None
    ) -> Job:
        """Poll until the job has ended (succeeded, failed or cancelled) and return it;
        ``progress(job)`` sees every poll; ``WaitTimeout`` after ``timeout`` seconds."""
        return await self._wait(
            lambda: self.job(job),
            lambda j: j.done,
            what=f"job {calls.resource_id(job)}",
            progress=progress,
            timeout_s=timeout,
        )

    async def result(self, job: Any) -> ResultSummary:
        """The summary of RESULT.md; ``Conflict`` (409) while the job has not succeeded."""
        return await self._send(calls.result(job))

    async def result_csv(self, job: Any) -> str:
        return await self._send(calls.result_csv(job))

    async def histories(
        self,
        job: Any,
        channels: Sequence[str] | str | None = None,
        *,
        as_: HistoriesAs = "pandas",
        shot: int = 1,
    ) -> Any:
        """Time histories of ``shot`` (SI): a pandas DataFrame indexed by ``time_s``, or with
        ``as_="numpy"`` a dict of arrays (``time_s`` and each channel)."""
        return await self._send(calls.histories(job, channels=channels, shot=shot, as_=as_))

    async def effects(self) -> list[dict[str, Any]]:
        return await self._send(calls.effects())

    # measurements

    async def upload_measurement(
        self,
        file: FileLike,
        *,
        filename: str | None = None,
        mapping: Mapping[str, str] | None = None,
        name: str | None = None,
        format: str | None = None,
        idempotency_key: str | None = None,
    ) -> Measurement:
        """Upload a measurement file (CSV, ISO-MME zip, LS-DYNA nodout/elout/binout)."""
        return await self._send(
            calls.upload_measurement(
                file,
                filename=filename,
                mapping=mapping,
                name=name,
                format=format,
                idempotency_key=idempotency_key,
            )
        )

    async def measurement_from_channels(
        self,
        channels: Sequence[Mapping[str, Any]],
        *,
        name: str | None = None,
        idempotency_key: str | None = None,
    ) -> Measurement:
        return await self._send(
            calls.measurement_from_channels(channels, name=name, idempotency_key=idempotency_key)
        )

    async def measurement(self, measurement: Any) -> Measurement:
        return await self._send(calls.measurement(measurement))

    async def delete_measurement(self, measurement: Any) -> None:
        await self._send(calls.delete("measurements", measurement))

    # comparisons

    async def create_comparison(
        self,
        measurement: Any,
        *,
        spec: SpecLike | None = None,
        job: Any = None,
        channels: Sequence[str] | None = None,
        windows: Any = None,
        shot: int | None = None,
        diagnose: bool | None = None,
        candidates: Sequence[str] | None = None,
        idempotency_key: str | None = None,
    ) -> Comparison:
        """Queue a comparison of a model (``spec`` or a succeeded ``job``) with a measurement."""
        return await self._send(
            calls.create_comparison(
                measurement,
                spec=spec,
                job=job,
                channels=channels,
                windows=windows,
                shot=shot,
                diagnose=diagnose,
                candidates=candidates,
                idempotency_key=idempotency_key,
            )
        )

    async def comparison(self, comparison: Any) -> Comparison:
        return await self._send(calls.comparison(comparison))

    async def wait_comparison(
        self, comparison: Any, *, progress: Progress | None = None, timeout: float | None = None
    ) -> Comparison:
        return await self._wait(
            lambda: self.comparison(comparison),
            lambda c: c.done,
            what=f"comparison {calls.resource_id(comparison)}",
            progress=progress,
            timeout_s=timeout,
        )

    async def comparison_plot(self, comparison: Any, *, channel: str | None = None) -> bytes:
        return await self._send(calls.comparison_plot(comparison, channel=channel))

    async def delete_comparison(self, comparison: Any) -> None:
        await self._send(calls.delete("comparisons", comparison))

    # studies

    async def create_study(
        self,
        measurement: Any,
        spec: SpecLike,
        *,
        name: str | None = None,
        channels: Sequence[str] | None = None,
        windows: Any = None,
        shot: int | None = None,
        idempotency_key: str | None = None,
    ) -> Study:
        """A study of a measurement; revision 0 (``spec``) is queued to run and be scored."""
        return await self._send(
            calls.create_study(
                measurement,
                spec,
                name=name,
                channels=channels,
                windows=windows,
                shot=shot,
                idempotency_key=idempotency_key,
            )
        )

    async def study(self, study: Any) -> Study:
        return await self._send(calls.study(study))

    async def add_revision(
        self,
        study: Any,
        *,
        effects: Sequence[Mapping[str, Any]] = (),
        spec_patch: Mapping[str, Any] | None = None,
        note: str | None = None,
        idempotency_key: str | None = None,
    ) -> Revision:
        return await self._send(
            calls.add_revision(
                study,
                effects=effects,
                spec_patch=spec_patch,
                note=note,
                idempotency_key=idempotency_key,
            )
        )

    async def revision(self, study: Any, n: int) -> Revision:
        return await self._send(calls.revision(study, n))

    async def wait_study(
        self, study: Any, *, progress: Progress | None = None, timeout: float | None = None
    ) -> Study:
        """Poll until every revision of the study has ended."""
        return await self._wait(
            lambda: self.study(study),
            lambda s: s.done,
            what=f"study {calls.resource_id(study)}",
            progress=progress,
            timeout_s=timeout,
        )

    async def error_history_png(self, study: Any) -> bytes:
        return await self._send(calls.error_history_png(study))

    async def delete_study(self, study: Any) -> None:
        await self._send(calls.delete("studies", study))

    # sweeps

    async def create_sweep(
        self,
        spec: SpecLike,
        *,
        axes: Sequence[Mapping[str, Any]],
        design: Mapping[str, Any],
        name: str | None = None,
        effects: Sequence[Mapping[str, Any]] | None = None,
        outputs: Sequence[str] | None = None,
        idempotency_key: str | None = None,
    ) -> Sweep:
        """Queue a sweep: ``spec`` varied along ``axes`` by ``design`` (API.md "Sweeps"),
        e.g. ``axes=[{"path": "projectile.velocity_m_s", "range": {"min": 800, "max": 900}}]``,
        ``design={"kind": "latin_hypercube", "n": 64, "seed": 1}``."""
        return await self._send(
            calls.create_sweep(
                spec,
                axes=axes,
                design=design,
                name=name,
                effects=effects,
                outputs=outputs,
                idempotency_key=idempotency_key,
            )
        )

    async def sweep(self, sweep: Any) -> Sweep:
        return await self._send(calls.sweep(sweep))

    async def wait_sweep(
        self, sweep: Any, *, progress: Progress | None = None, timeout: float | None = None
    ) -> Sweep:
        """Poll until the sweep's job has ended; ``progress(sweep)`` sees designs_done."""
        return await self._wait(
            lambda: self.sweep(sweep),
            lambda s: s.done,
            what=f"sweep {calls.resource_id(sweep)}",
            progress=progress,
            timeout_s=timeout,
        )

    async def sweep_table(self, sweep: Any, *, as_: SweepTableAs = "pandas") -> Any:
        """The table, one row per design: a pandas DataFrame, the CSV text or the JSON rows."""
        return await self._send(calls.sweep_table(sweep, as_=as_))

    async def pareto(self, sweep: Any, objectives: Sequence[str] | str | None = None) -> Pareto:
        """The non-dominated designs; each objective minimised, ``max:<pointer>`` maximised."""
        return await self._send(calls.pareto(sweep, objectives=objectives))

    async def sensitivity(self, sweep: Any, output: str | None = None) -> Sensitivity:
        """Sobol' first-order and total indices of ``output`` (a ``sobol`` design)."""
        return await self._send(calls.sensitivity(sweep, output=output))

    async def sweep_plot(
        self,
        sweep: Any,
        kind: Literal["scatter", "pareto"],
        pointers: Sequence[str] | str | None = None,
    ) -> bytes:
        """PNG bytes of the scatter matrix (``pointers``: outputs) or the Pareto front
        (``pointers``: objectives)."""
        return await self._send(calls.sweep_plot(sweep, kind, pointers=pointers))

    async def sweeps(self, *, limit: int | None = None, cursor: str | None = None) -> list[Sweep]:
        """One page of the tenant's sweeps, newest first (without their tables)."""
        return await self._send(calls.sweeps(limit=limit, cursor=cursor))

    async def cancel_sweep(self, sweep: Any) -> Sweep:
        return await self._send(calls.cancel_sweep(sweep))

    async def delete_sweep(self, sweep: Any) -> None:
        await self._send(calls.delete("sweeps", sweep))
