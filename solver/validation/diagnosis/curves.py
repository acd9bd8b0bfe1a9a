"""A diagnosis's curves: whitened residuals, a measurement-chain effect's curves and its fit.

- ``whitened_of``: the model curves minus the test on the comparison grid, each channel
  whitened by its error model (``likelihood``), concatenated in channel order;
- ``measurement_curves``: a measurement-chain effect's transform of the baseline's channels
  (no solve; a sequence's shot by shot);
- ``fit_measurement_effect``: bounded least squares of such an effect's parameters on the
  whitened residual (scipy ``least_squares``, trf);
- ``fine_key``: the key of a point's solve at half the element size.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.optimize import least_squares

from ...effects import Effect
from ...result import Histories
from ..channelset import ChannelSet
from ..compare import prepare_channel
from .fit import to_params, to_u
from .sequence import transformed
from .state import BASELINE, DiagnosisState


def fine_key(key: str) -> str:
    return f"{key}@mesh/2"


def whitened_of(state: DiagnosisState, curves: dict[str, np.ndarray]) -> np.ndarray:
    assert state._errors is not None and state._test is not None
    return np.concatenate(
        [state._errors[c].whiten(curves[c] - state._test[c]) for c in state.channels]
    )


def measurement_curves(
    state: DiagnosisState, effect: Effect, params: dict[str, float], measurement: ChannelSet
) -> tuple[dict[str, np.ndarray], Histories]:
    """A measurement-chain effect on the baseline's channels (no solve; a sequence's shot by
    shot)."""
    assert effect.transform is not None
    hist = transformed(state.full[BASELINE], effect.transform, params, state.shots)
    return {c: prepare_channel(hist, measurement[c]).model for c in state.channels}, hist


def fit_measurement_effect(state, effect, measurement) -> dict[str, Any]:
    """Bounded least squares of a measurement-chain effect on the baseline's channels."""

    def fun(u):
        curves, _ = measurement_curves(state, effect, to_params(effect, u), measurement)
        return whitened_of(state, curves)

    u0 = np.clip(to_u(effect, state.screen[effect.name]["start"]), 0.0, 1.0)
    sol = least_squares(fun, u0, bounds=(0.0, 1.0), method="trf", diff_step=1e-3, max_nfev=60)
    params = to_params(effect, sol.x)
    curves, hist = measurement_curves(state, effect, params, measurement)
    return {
        "params": params,
        "u": np.asarray(sol.x),
        "jac": np.asarray(sol.jac),
        "chi2": float(2.0 * sol.cost),
        "curves": curves,
        "hist": hist,
    }
