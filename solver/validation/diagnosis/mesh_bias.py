"""A diagnosis candidate's mesh bias: how far its fit would move on the mesh at half the element
size (``report`` books it in each candidate's evidence).

- ``own_mesh_delta``: the candidate's own mesh difference at its fitted point (a physical
  effect's solve at half the element size there; a measurement-chain effect's transform of the
  baseline's mesh pair);
- ``whitened_mesh_shift``: that difference (or the baseline's) whitened, times
  ``SHIFT_INFLATION``;
- ``fine_gauss_newton_shift``: the parameters' shift from the Gauss-Newton steps on both meshes,
  with each mesh's Jacobian brought to its secant by ``secant_jacobian`` (Broyden's update).
"""

from __future__ import annotations

import numpy as np

from ...effects import catalog
from ..compare import prepare_channel
from .curves import fine_key, whitened_of, whitened_scalars
from .fit import off_u
from .likelihood import SHIFT_INFLATION
from .sequence import transformed
from .state import BASELINE, BASELINE_FINE, SCALARS


def own_mesh_delta(state, name: str) -> dict[str, np.ndarray] | None:
    """The candidate's own mesh difference at its fitted point, when it was solved.

    A physical leader had one solve at half the element size there; a measurement-chain
    effect's is its transform of the baseline's mesh pair (no solve).
    """
    if name in state.fits:
        key = state.fits[name].center_key
        if fine_key(key) in state.curves:
            return {
                c: state.curves[fine_key(key)][c] - state.curves[key][c] for c in state.channels
            }
        return None
    if name in state.measurement_fits and BASELINE_FINE in state.full:
        m = state.measurement_fits[name]
        transform = catalog()[name].transform
        assert transform is not None
        hist = transformed(state.full[BASELINE_FINE], transform, m["params"], state.shots)
        curves = {c: prepare_channel(hist, state._measurement[c]).model for c in state.channels}
        return {c: curves[c] - m["curves"][c] for c in state.channels}
    return None


def secant_jacobian(jac: np.ndarray, du: np.ndarray, dw: np.ndarray) -> np.ndarray:
    """Broyden's least-change update of ``jac`` to the secant ``dw = J du`` [L: Broyden, Math
    Comp 19 (1965) 577; Dennis & Schnabel, Numerical Methods for Unconstrained Optimization
    (1983) 8.1]: ``J + (dw - J du) du^T / (du^T du)``; for one parameter it is the secant."""
    return jac + np.outer(dw - jac @ du, du) / float(du @ du)


def fine_gauss_newton_shift(state, name: str) -> np.ndarray | None:
    """``SHIFT_INFLATION (du_fine - du_coarse)``: the parameters' mesh bias estimated as the
    difference between the Gauss-Newton steps ``du = -J^+ w(u)`` from the fitted point u on
    the mesh at half the element size and on the fit's mesh [A: first-order estimate of where
    the fit would land on the finer mesh; Richardson's factor 2 for the converged answer, as
    ``SHIFT_INFLATION``]. Each mesh's J is the fit's Jacobian updated to that mesh's secant from
    off to u (``secant_jacobian``: the baseline and its finer run, the fitted point and its
    finer run, all solved already). The mesh difference projected on the fit's own Jacobian
    (``whitened_mesh_shift``) can understate this when the finer mesh's response at the fitted
    point has another shape than the coarse one's. None without those solves or at off."""
    fit = state.fits.get(name)
    if fit is None or fit.center is None or fit.center_key is None or fit.jac is None:
        return None
    keys = {"coarse": (fit.center_key, BASELINE), "fine": (fine_key(fit.center_key), BASELINE_FINE)}
    if any(k not in state.curves for pair in keys.values() for k in pair):
        return None
    du = fit.center - off_u(catalog()[name])
    if float(du @ du) <= 1e-12:
        return None
    steps = {}
    for mesh, (at, off) in keys.items():
        w = whitened_of(state, state.curves[at])
        jac = secant_jacobian(fit.jac, du, w - whitened_of(state, state.curves[off]))
        steps[mesh] = np.linalg.lstsq(jac, -w, rcond=1e-10)[0]
    return SHIFT_INFLATION * (steps["fine"] - steps["coarse"])


def _scalar_pair(state, name: str, own: bool) -> tuple[np.ndarray, np.ndarray] | None:
    """The scalars' model values on the fit's mesh and at half the element size: at the
    candidate's fitted point (``own``; a physical effect's solves only), else the baseline's."""
    if own:
        fit = state.fits.get(name)
        key = fit.center_key if fit is not None else None
        if key is None or fine_key(key) not in state.curves:
            return None
        return state.curves[key][SCALARS], state.curves[fine_key(key)][SCALARS]
    if BASELINE_FINE not in state.curves:
        return None
    return state.curves[BASELINE][SCALARS], state.curves[BASELINE_FINE][SCALARS]


def whitened_mesh_shift(state, name: str) -> tuple[np.ndarray | None, str]:
    """The mesh difference a candidate's fit is checked against, whitened and scaled by
    ``SHIFT_INFLATION``, and where it came from: the effect's own at its fitted point
    (``own_mesh_delta``), else the baseline's; None without a mesh check. A scalar's part is
    the difference of its whitened residuals on the two meshes."""
    own = own_mesh_delta(state, name)
    if own is not None:
        deltas, source = own, "the effect's own mesh difference at its fitted point"
    elif BASELINE_FINE in state.curves and all(
        state._errors[c].delta is not None for c in state.channels
    ):
        deltas = {c: state._errors[c].delta for c in state.channels}
        source = "the baseline's mesh difference"
    else:
        return None, "none (no mesh check)"
    parts = [SHIFT_INFLATION * state._errors[c].whiten(deltas[c]) for c in state.channels]
    if state.n_scalars:
        pair = _scalar_pair(state, name, own is not None and name in state.fits)
        if pair is None:
            pair = _scalar_pair(state, name, False)
        if pair is None:
            return None, "none (no mesh check)"
        coarse, fine = pair
        parts.append(
            SHIFT_INFLATION * (whitened_scalars(state, fine) - whitened_scalars(state, coarse))
        )
    return np.concatenate(parts), source
