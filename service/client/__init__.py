"""A Python client of the babt API: ``Client`` (sync) and ``AsyncClient`` on httpx.

```python
from service.client import Client

with Client("http://127.0.0.1:8000", api_key) as babt:
    job = babt.submit("examples/paper_b1.json", name="B1")
    babt.wait(job, progress=lambda j: print(f"{j.progress:.0%} {j.stage}"))
    summary = babt.result(job)            # ResultSummary: summary.bfd.peak_mm, ...
    frame = babt.histories(job, ["bfd", "right_lung.pressure"])   # pandas, SI units
```

Sweeps: ``babt.create_sweep(spec, axes=[...], design={"kind": "latin_hypercube", "n": 64})``,
then ``wait_sweep``, ``sweep_table`` (pandas), ``pareto``, ``sensitivity`` and ``sweep_plot``.

Answers are pydantic models (``service.client.models``); errors are ``BabtError`` subclasses
with the problem+json's ``type``, ``title``, ``status``, ``detail`` and ``errors``.
"""

from .aio import AsyncClient
from .base import DEFAULT_URL, PollSchedule
from .errors import (
    BabtError,
    BadRequest,
    Conflict,
    ConnectionFailed,
    NotFound,
    RateLimited,
    ServerError,
    ServiceUnavailable,
    Unauthorized,
    ValidationFailed,
    WaitTimeout,
)
from .models import (
    Comparison,
    Job,
    Measurement,
    Pareto,
    ResultSummary,
    Revision,
    Sensitivity,
    Study,
    Sweep,
)
from .retry import RetryPolicy
from .sync import Client

__all__ = [
    "DEFAULT_URL",
    "AsyncClient",
    "BabtError",
    "BadRequest",
    "Client",
    "Comparison",
    "Conflict",
    "ConnectionFailed",
    "Job",
    "Measurement",
    "NotFound",
    "Pareto",
    "PollSchedule",
    "RateLimited",
    "ResultSummary",
    "RetryPolicy",
    "Revision",
    "Sensitivity",
    "ServerError",
    "ServiceUnavailable",
    "Study",
    "Sweep",
    "Unauthorized",
    "ValidationFailed",
    "WaitTimeout",
]
