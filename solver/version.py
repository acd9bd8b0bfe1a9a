"""The solver's version: the package version plus a digest of the preset data."""

from __future__ import annotations

from . import presets

__version__ = "0.1.0"


def solver_version() -> str:
    """Package version plus a digest of the preset data (recalibration changes the version)."""
    return f"{__version__}+presets.{presets.digest()[:12]}"
