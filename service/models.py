"""Imports every resource's tables so that ``Base.metadata`` is complete (for Alembic)."""

from __future__ import annotations


def load_all_models() -> None:
    """Import each resource's ``models`` module; a new resource adds its line here."""
    from .comparisons import models as _comparisons  # noqa: F401
    from .engine import models as _engine  # noqa: F401
    from .idempotency import IdempotencyKey as _keys  # noqa: F401
    from .measurements import models as _measurements  # noqa: F401
    from .studies import models as _studies  # noqa: F401
    from .sweeps import models as _sweeps  # noqa: F401
    from .tenants import models as _tenants  # noqa: F401
