"""Channel frequency class (CFC) filters after SAE J211-1 (2014) / ISO 6487.

J211-1 Annex A: a 2-pole Butterworth low-pass run forward and then backward (zero phase), with
design frequency ``wd = 2 pi CFC 2.0775`` rad/s and the bilinear transform prewarped at wd
(``wa = tan(wd T / 2)``). One pass is -3 dB at 2.0775 CFC; the forward-backward pair is -6 dB
there and -3 dB at 2.0775 (sqrt(2) - 1)^(1/4) CFC = 1.6667 CFC (for fs >> CFC).
scipy.signal.butter(2, 2.0775 CFC, fs=1/T) prewarps the same way, so it gives J211's
coefficients exactly (``j211_coefficients`` states them for the check). The common mistake of
``butter(2, CFC)`` puts the corner at CFC instead of 2.0775 CFC and is avoided here.
Ends are padded by odd reflection about the end samples (J211 asks for pre- and post-data;
odd reflection keeps level and slope, so a ramp passes unchanged) and the filter starts in
its steady state for the first padded sample.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

J211_DESIGN_RATIO = 2.0775


def design_frequency_hz(cfc: float) -> float:
    """J211 design frequency 2.0775 CFC [Hz] (one pass -3 dB)."""
    return J211_DESIGN_RATIO * cfc


def minus_3db_frequency_hz(cfc: float, dt_s: float | None = None) -> float:
    """The -3 dB frequency of the forward-backward CFC filter [Hz].

    ``|H|^2 = 1 / (1 + (W/Wa)^4)`` per pass in the prewarped variable ``W = tan(pi f T)``, so the
    pair is -3 dB where ``(W/Wa)^4 = sqrt(2) - 1``. ``dt_s`` None: the continuous-time limit.
    """
    ratio = (math.sqrt(2.0) - 1.0) ** 0.25
    fd = design_frequency_hz(cfc)
    if dt_s is None:
        return ratio * fd
    wa = math.tan(math.pi * fd * dt_s)
    return math.atan(ratio * wa) / (math.pi * dt_s)


def j211_coefficients(cfc: float, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """``(b, a)`` of J211-1 Annex A written out (a0 = wa^2 / (1 + sqrt2 wa + wa^2), ...)."""
    wd = 2.0 * math.pi * cfc * J211_DESIGN_RATIO
    wa = math.tan(wd * dt_s / 2.0)
    den = 1.0 + math.sqrt(2.0) * wa + wa * wa
    a0 = wa * wa / den
    b1 = -2.0 * (wa * wa - 1.0) / den
    b2 = (-1.0 + math.sqrt(2.0) * wa - wa * wa) / den
    # J211 writes y = a0 x + a1 x' + a2 x'' + b1 y' + b2 y''; scipy's a has the opposite signs
    return np.array([a0, 2.0 * a0, a0]), np.array([1.0, -b1, -b2])


def cfc_coefficients(cfc: float, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """``(b, a)`` of one pass, designed by scipy.signal.butter at 2.0775 CFC (prewarped)."""
    check_cfc(cfc, dt_s)
    b, a = signal.butter(2, design_frequency_hz(cfc), btype="low", fs=1.0 / dt_s)
    return np.asarray(b), np.asarray(a)


def check_cfc(cfc: float, dt_s: float) -> None:
    """A CFC class must be positive and its design frequency below Nyquist."""
    if not (cfc > 0 and math.isfinite(cfc)):
        raise ValueError(f"CFC class must be a positive number, got {cfc!r}")
    if not dt_s > 0:
        raise ValueError(f"sampling interval must be positive, got {dt_s!r}")
    nyquist = 0.5 / dt_s
    if design_frequency_hz(cfc) >= nyquist:
        raise ValueError(
            f"CFC {cfc:g} needs sampling above {2 * design_frequency_hz(cfc):.6g} Hz "
            f"(design frequency 2.0775 CFC); this channel samples at {1 / dt_s:.6g} Hz"
        )


def pad_length(cfc: float, dt_s: float, n: int) -> int:
    """Samples of padding at each end: 25 time constants of the filter (start-up transients of
    a ramp decay as exp(-0.71 t / tau) to below 1e-7 of the ramp's lag), at most n - 1."""
    tau_samples = 1.0 / (2.0 * math.pi * design_frequency_hz(cfc) * dt_s)
    return int(min(n - 1, max(16, math.ceil(25.0 * tau_samples))))


def cfc_filter(values: np.ndarray, dt_s: float, cfc: float) -> np.ndarray:
    """Zero-phase CFC filter of a uniformly sampled signal (J211-1 Annex A; see module doc).

    Missing samples (NaN) are bridged by linear interpolation before filtering and put back
    as NaN afterwards; fewer than 3 valid samples are returned unchanged.
    """
    x = np.asarray(values, dtype=float)
    valid = np.isfinite(x)
    if valid.sum() < 3:
        return x.copy()
    b, a = cfc_coefficients(cfc, dt_s)
    if not valid.all():
        idx = np.arange(x.size)
        x = np.interp(idx, idx[valid], x[valid])
    y = signal.filtfilt(b, a, x, padtype="odd", padlen=pad_length(cfc, dt_s, x.size))
    y[~valid] = np.nan
    return y
