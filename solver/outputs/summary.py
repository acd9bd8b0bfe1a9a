"""All derived outputs of one run from its histories (RESULT.md summary, less energy/provenance)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..result import Histories
from . import risk as _risk
from . import stages as _stages
from .armor import armor_outputs
from .attenuation import attenuation_summary
from .bfd import bfd_summary
from .fits import fit_channels
from .json_safe import json_clean
from .peaks import all_peaks
from .risk import DEFAULT_RISK_CURVE
from .vc_local import CompressionSamples, vc_local_summary


def summarize(
    histories: Histories,
    *,
    site_preset: str,
    d0_mm: float | None,
    vc_filter_cfc: float | None = None,
    stage_windows_us: dict[str, tuple[float, float]] | None = None,
    risk_curve: str = DEFAULT_RISK_CURVE,
    vc_samples: CompressionSamples | None = None,
    armor_layers: Sequence[Mapping[str, Any]] | None = None,
    velocity_m_s: float | None = None,
) -> dict[str, Any]:
    """The JSON-ready ``bfd``, ``attenuation``, ``vc_local``, ``peaks``, ``stages`` and ``fits``
    parts of RESULT.md, computed from ``histories`` (SI, our clock: t = 0 at first contact).

    ``site_preset`` is the impact-site preset (``filling_block`` adds ``/bfd/indentation_mm``);
    ``d0_mm`` the muscle layer's initial thickness for VClocal, ``vc_filter_cfc`` the CFC class
    its compression is filtered with first (None: unfiltered); ``stage_windows_us`` replaces
    default stage windows by name; ``vc_samples`` the solver's D_local samples (the VClocal
    reading, ``vc_local.CompressionSamples``); ``armor_layers`` (each ``material`` and
    ``thickness_mm``, strike face first) with the shot's ``velocity_m_s`` add ``armor`` (areal
    density) and ``envelope`` (``armor.armor_outputs``). ``attenuation`` and ``vc_local`` are None
    without a body. Every number is finite or None. Raises ValueError for an unknown risk
    curve or an invalid stage window.
    """
    _risk.risk_curve(risk_curve)  # ValueError naming the known curves
    n = histories.n
    t_us = _stages.sample_times_us(histories.t0_s, histories.dt_s, n)
    t_end_us = float(t_us[-1]) if n else 0.0
    channels = {name: np.asarray(v, dtype=float) for name, v in histories.channels.items()}
    windows = _stages.stage_windows_us(t_end_us, stage_windows_us)
    summary = {
        "bfd": bfd_summary(t_us, channels, site_preset=site_preset),
        "attenuation": attenuation_summary(channels),
        "vc_local": vc_local_summary(histories, d0_mm, risk_curve, vc_filter_cfc, vc_samples),
        "peaks": all_peaks(t_us, channels, histories.units),
        "stages": _stages.stages_summary(windows),
        "fits": fit_channels(t_us, channels, windows),
    }
    if armor_layers is not None and velocity_m_s is not None:
        summary.update(armor_outputs(velocity_m_s, armor_layers))
    return json_clean(summary)
