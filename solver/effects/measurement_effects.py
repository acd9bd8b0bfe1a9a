"""Measurement-chain effects: what the sensors do to the recorded channels.

They act only through ``transform(histories, params)`` after the run (PHYSICS.md 2.4): the
physics is untouched, so BFD and every channel they do not claim stay exactly as computed.
Continuous transfer functions are mapped to the output grid by the bilinear (Tustin)
transform, which keeps every stable analogue filter stable at any step [L: Oppenheim &
Schafer, Discrete-Time Signal Processing (2010) 7.2]; signals start from rest at t = 0
(before first contact), so the filters start from zero state.
"""

from __future__ import annotations

import math
from dataclasses import replace
from fnmatch import fnmatch

import numpy as np
from scipy import signal

from ..effect_declarations import measurement as declared
from ..effect_declarations.measurement import ACCEL_CHANNELS, PRESSURE_CHANNELS
from ..result import Histories


def first_order_lag(x: np.ndarray, dt: float, tau: float) -> np.ndarray:
    """``tau dy/dt + y = x`` (PVDF film and charge amplifier) by the bilinear transform."""
    if tau <= 0.0:
        return np.asarray(x, dtype=float).copy()
    b, a = signal.bilinear([1.0], [tau, 1.0], fs=1.0 / dt)
    return signal.lfilter(b, a, x)


def mount_transmissibility(x: np.ndarray, dt: float, period: float, zeta: float) -> np.ndarray:
    """Acceleration through a compliant mount (base excitation of a spring-damper-mass).

    The sensor's mass on a mount of natural frequency ``w = 2 pi / T`` and damping ratio zeta
    records ``a_m/a_b = (w^2 + 2 zeta w s)/(s^2 + 2 zeta w s + w^2)`` [L: Harris' Shock and
    Vibration Handbook (2002) ch. 2, transmissibility]; T = 0 is a rigid mount.
    """
    if period <= 0.0:
        return np.asarray(x, dtype=float).copy()
    w = 2.0 * math.pi / period
    b, a = signal.bilinear([2.0 * zeta * w, w * w], [1.0, 2.0 * zeta * w, w * w], fs=1.0 / dt)
    return signal.lfilter(b, a, x)


def _matching(hist: Histories, patterns: tuple[str, ...]) -> list[str]:
    return [n for n in hist.channels if any(fnmatch(n, p) for p in patterns)]


def transform_sensor_interface(hist: Histories, params: dict[str, float]) -> None:
    """PVDF pressure gauges: gain G and first-order lag tau, ``y = G lag_tau(p)``."""
    gain, tau = params["gain"], params["lag_us"] * 1e-6
    if gain == 1.0 and tau <= 0.0:
        return
    for name in _matching(hist, PRESSURE_CHANNELS):
        hist.channels[name] = gain * first_order_lag(hist.channels[name], hist.dt_s, tau)


def transform_accelerometer_mount(hist: Histories, params: dict[str, float]) -> None:
    """Mount resonance of the sternal accelerometer (second-order transmissibility)."""
    period = params["period_us"] * 1e-6
    if period <= 0.0:
        return
    for name in _matching(hist, ACCEL_CHANNELS):
        hist.channels[name] = mount_transmissibility(
            hist.channels[name], hist.dt_s, period, params["damping_ratio"]
        )


SENSOR_INTERFACE = replace(declared.SENSOR_INTERFACE, transform=transform_sensor_interface)

ACCELEROMETER_MOUNT = replace(declared.ACCELEROMETER_MOUNT, transform=transform_accelerometer_mount)

EFFECTS = (SENSOR_INTERFACE, ACCELEROMETER_MOUNT)
