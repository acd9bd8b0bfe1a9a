"""The hidden-effect protocol's cases (VALIDATION.md 6): specs, hidden strengths, cached solves.

The diagnosis runs on the paper's thorax case at mesh_scale 1; the synthetic tests are the
same case plus a hidden effect at mesh_scale 0.5, with noise and sensor bandwidth
(``solver.validation.diagnosis.synthetic``). Every solve is cached for the test session by the
spec's hash, so the fine truths (the expensive part) and the diagnosis's shared screening
solves run once.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from solver import simulate
from solver.spec import parse_spec, spec_sha256, with_effects
from solver.validation.compare import prepare_channel
from solver.validation.metrics import nrmse_pct

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
DIAGNOSIS_MESH = 1.0
TRUTH_MESH = 0.5

# hidden strengths: inside each declared range, not told to the diagnosis
HIDDEN: dict[str, dict[str, float]] = {
    "armor_body_gap": {"gap_mm": 6.0},
    "laminate_delamination": {"loss": 0.6, "radius_mm": 60.0},
    "cavity_gaps": {"gas_fraction": 0.3},
    "tissue_viscoelasticity": {"g1_mpa": 4.0, "tau1_us": 200.0},
    "strain_rate_hardening": {"increase_at_1000_per_s": 0.8, "exponent_p": 4.0},
    "curvature_mismatch": {"chest_radius_mm": 350.0},
    "edge_support": {"stiffness_mn_m2": 400.0, "damping_ratio": 0.2},
    "trauma_pad": {"thickness_mm": 4.0, "modulus_mpa": 1.5},
    "sensor_interface": {"gain": 0.8, "lag_us": 15.0},
    "accelerometer_mount": {"period_us": 100.0, "damping_ratio": 0.1},
}
NOISE_SEED = {name: 100 + k for k, name in enumerate(sorted(HIDDEN))}

_SOLVES: dict[str, object] = {}


def paper_spec(mesh_scale: float = DIAGNOSIS_MESH, effects=None):
    data = json.loads((EXAMPLES / "paper_b1.json").read_text())
    data["solver"]["mesh_scale"] = mesh_scale
    spec = parse_spec(data)
    return with_effects(spec, effects) if effects else spec


def solve(spec):
    """``simulate(spec).histories[0]``, cached for the session by the spec's hash."""
    key = spec_sha256(spec)
    if key not in _SOLVES:
        _SOLVES[key] = simulate(spec).histories[0]
    return _SOLVES[key]


def mesh_difference_pct(effects, measurement) -> dict[str, float]:
    """NRMSE (%) of the run at mesh_scale 1 against the same run at 0.5, each filtered like
    the measurement's channel, normalised by the fine run's range."""
    coarse = solve(paper_spec(DIAGNOSIS_MESH, effects))
    fine = solve(paper_spec(TRUTH_MESH, effects))
    return channel_difference_pct(coarse, fine, measurement)


def channel_difference_pct(coarse, fine, measurement) -> dict[str, float]:
    """Per measured channel: NRMSE (%) of ``coarse`` against ``fine`` histories, each filtered
    like the measurement's channel, normalised by the fine run's range."""
    out = {}
    for c in measurement.names:
        a = prepare_channel(coarse, measurement[c]).model
        b = prepare_channel(fine, measurement[c]).model
        out[c] = nrmse_pct(a, b)
    return out


def ringing(t_s: np.ndarray, amplitude: float, f_hz: float, t0_s: float, tau_s: float):
    """A decaying ringing from t0: no effect in the catalog makes one on BFD."""
    dt = np.clip(t_s - t0_s, 0.0, None)
    return np.where(
        t_s >= t0_s, amplitude * np.exp(-dt / tau_s) * np.sin(2 * np.pi * f_hz * dt), 0.0
    )
