"""The diagnosis's error model: whitened residuals from noise plus the model's own mesh error.

A channel's residual ``r = model - test`` on the comparison grid (``compare.prepare_channel``)
is modelled as Gaussian with covariance [A, stated here]

    Sigma = sigma^2 R_cfc + C_mesh + floor I,

- ``sigma^2 R_cfc``: the test's noise, sigma as recorded in the file (or estimated, as
  ``compare`` does); when the channel declares a CFC class its noise passed through that filter,
  so its autocorrelation ``R_cfc`` is that of the forward-backward Butterworth's impulse response;
  white (R = I) otherwise;
- ``C_mesh``: the baseline's discretisation error as a random process [L: Kennedy & O'Hagan,
  J R Stat Soc B 63 (2001) 425, model discrepancy], estimated from the mesh difference
  ``delta`` (the baseline at half the element size minus the baseline, same filter) as a
  modulated stationary process ``delta(t) = a(t) z(t)``: the envelope ``a`` is the moving RMS
  of delta over ``ENVELOPE_FRACTION`` of the record, z = delta/a has the biased sample
  autocovariance ``c_z`` (Toeplitz, positive semi-definite [L: Brockwell & Davis, Time Series
  (1991) 7.2]), so ``C_mesh = MESH_INFLATION^2 diag(a) T(c_z) diag(a)`` is positive
  semi-definite and keeps the error where the mesh difference is (early ringing, late drift)
  [L: Priestley, J R Stat Soc B 27 (1965) 204, oscillatory (modulated) processes]. The
  likelihood takes the difference itself as the error (``MESH_INFLATION`` 1); the parameter
  intervals bound the bias by ``SHIFT_INFLATION`` = 2 times it, the error to the converged
  answer of a first-order method (Richardson: ``e_h = 2 (y_{h/2} - y_h)``) [A];
- ``floor = FLOOR_FRACTION sigma^2`` keeps Sigma well conditioned where the CFC filter leaves
  almost no noise.

The residual is taken every m-th grid sample, ``m = floor(1/(DECIMATION_NYQUIST_RATIO 2 f_3dB
dt))`` with f_3dB the CFC filter's -3 dB frequency (m = 1 without a filter): the decimated
Nyquist frequency is ``DECIMATION_NYQUIST_RATIO`` times the filter's corner, where the
forward-backward filter has taken the signal down by over 40 dB, so nothing the data resolve
is lost, and the samples counted are the ones the filtered record really holds (an effective
sample size [L: Bretherton et al., J Climate 12 (1999) 1990]) [A].

Whitening by the Cholesky factor L of Sigma (``w = L^-1 r``) gives residuals that are
uncorrelated with unit variance under the model, so ``chi2 = |w|^2`` over all channels is the
Gaussian log-likelihood up to constants and an information criterion on it counts evidence
correctly: filtered (correlated) noise is not counted as independent samples, and a candidate
that only fits noise or the mesh's own error earns nothing. The Bayesian information criterion
``BIC = chi2 + k ln N`` [L: Schwarz, Ann Stat 6 (1978) 461] with N the whitened samples;
Kass & Raftery (JASA 90 (1995) 773) read a BIC difference above 10 as very strong evidence and
below 6 as no strong preference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg, signal

from ...signal.filters import cfc_coefficients, minus_3db_frequency_hz

FLOOR_FRACTION = 1.0e-2
ENVELOPE_FRACTION = 1.0 / 16.0
DECIMATION_NYQUIST_RATIO = 4.0
MESH_INFLATION = 1.0
SHIFT_INFLATION = 2.0  # parameter shift bound: Richardson's first-order error, 2 delta [A]
BIC_SIGNIFICANT = 10.0  # Kass & Raftery: very strong evidence
BIC_TIE = 6.0  # within this of the best: no strong preference


def cfc_noise_autocorrelation(cfc: float, dt_s: float, n: int) -> np.ndarray:
    """Normalised autocorrelation (lag 0 = 1) of white noise after the CFC filter, n lags.

    The forward-backward filter has the impulse response h of one pass convolved with its time
    reverse; white noise through it has the autocorrelation of that response.
    """
    b, a = cfc_coefficients(cfc, dt_s)
    length = min(4 * n, 200_000)
    impulse = np.zeros(length)
    impulse[0] = 1.0
    h = signal.lfilter(b, a, impulse)
    # autocorrelation of the forward-backward response = autocorrelation of h convolved with
    # itself: |H|^4 in frequency
    spec = np.abs(np.fft.rfft(h, 2 * length)) ** 4
    acf = np.fft.irfft(spec)[:n]
    return acf / acf[0]


def biased_autocovariance(x: np.ndarray) -> np.ndarray:
    """``c_k = (1/n) sum_t x_t x_{t+k}``, k = 0..n-1 (positive semi-definite Toeplitz)."""
    n = x.size
    spec = np.abs(np.fft.rfft(x, 2 * n)) ** 2
    return np.fft.irfft(spec)[:n] / n


def moving_rms(x: np.ndarray, width: int) -> np.ndarray:
    """Centred moving RMS over ``width`` samples (edges use the samples available)."""
    c = np.concatenate([[0.0], np.cumsum(x * x)])
    n = x.size
    half = width // 2
    lo = np.clip(np.arange(n) - half, 0, n)
    hi = np.clip(np.arange(n) + half + 1, 0, n)
    return np.sqrt((c[hi] - c[lo]) / (hi - lo))


def mesh_covariance(delta: np.ndarray) -> np.ndarray:
    """``diag(a) T(c_z) diag(a)`` of the mesh difference (module docstring)."""
    n = delta.size
    env = moving_rms(delta, max(5, int(ENVELOPE_FRACTION * n)))
    env = np.maximum(env, 1e-6 * max(float(env.max()), 1e-300))
    z = delta / env
    return env[:, None] * linalg.toeplitz(biased_autocovariance(z)) * env[None, :]


@dataclass
class ChannelErrorModel:
    """Whitening of one channel's residual on its comparison grid."""

    name: str
    sigma: float
    mesh_rms: float
    chol: np.ndarray  # lower Cholesky factor of Sigma
    delta: np.ndarray | None = None  # the mesh difference (fine - baseline) on the grid
    step: int = 1  # the residual is taken every ``step`` grid samples

    @property
    def n(self) -> int:
        return int(self.chol.shape[0])

    def whiten(self, residual: np.ndarray) -> np.ndarray:
        r = np.asarray(residual, dtype=float)[:: self.step][: self.n]
        return linalg.solve_triangular(self.chol, r, lower=True, check_finite=False)


def decimation_step(cfc: float | None, dt_s: float) -> int:
    """Every how many grid samples the residual is taken (module docstring)."""
    if cfc is None:
        return 1
    f3 = minus_3db_frequency_hz(cfc, dt_s)
    return max(1, int(1.0 / (DECIMATION_NYQUIST_RATIO * 2.0 * f3 * dt_s)))


def channel_error_model(
    name: str,
    n: int,
    dt_s: float,
    sigma: float,
    cfc: float | None,
    delta: np.ndarray | None,
    extra_delta: np.ndarray | None = None,
) -> ChannelErrorModel:
    """Build Sigma (module docstring) for one channel and factor it.

    ``extra_delta``: a second mesh difference (an effect's own at its fitted point) whose
    covariance is added to the first's.
    """
    sigma = float(sigma)
    step = decimation_step(cfc, dt_s)
    n_dec = (n + step - 1) // step
    if cfc is not None:
        acf = sigma**2 * cfc_noise_autocorrelation(cfc, dt_s, n)[::step][:n_dec]
    else:
        acf = np.zeros(n_dec)
        acf[0] = sigma**2
    mesh_rms = 0.0
    acf = acf.copy()
    floor = FLOOR_FRACTION * sigma**2
    cov = linalg.toeplitz(acf)
    if delta is not None:
        delta = np.asarray(delta, dtype=float)
        mesh_rms = float(np.sqrt(np.mean(np.square(delta))))
        cov += MESH_INFLATION**2 * mesh_covariance(delta[::step][:n_dec])
        if extra_delta is not None:
            extra = np.asarray(extra_delta, dtype=float)[::step][:n_dec]
            cov += MESH_INFLATION**2 * mesh_covariance(extra)
        if floor <= 0.0:
            floor = 1e-6 * mesh_rms**2
    if floor <= 0.0:
        floor = 1e-300
    cov[np.diag_indices_from(cov)] += floor
    chol = linalg.cholesky(cov, lower=True, check_finite=False)
    return ChannelErrorModel(name, sigma, mesh_rms, chol, delta, step)


def whitened(
    models: dict[str, ChannelErrorModel],
    curves: dict[str, np.ndarray],
    test: dict[str, np.ndarray],
) -> np.ndarray:
    """All channels' whitened residuals ``L^-1 (model - test)`` stacked in one vector."""
    return np.concatenate([models[c].whiten(curves[c] - test[c]) for c in models])


def chi2_by_channel(
    models: dict[str, ChannelErrorModel],
    curves: dict[str, np.ndarray],
    test: dict[str, np.ndarray],
) -> dict[str, float]:
    return {c: float(np.sum(models[c].whiten(curves[c] - test[c]) ** 2)) for c in models}


def bic(chi2: float, k: int, n_samples: int) -> float:
    """``chi2 + k ln N`` (Schwarz 1978), chi2 of whitened residuals."""
    return float(chi2 + k * np.log(max(n_samples, 2)))
