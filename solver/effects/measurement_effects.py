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
from fnmatch import fnmatch

import numpy as np
from scipy import signal

from ..result import Histories
from . import Effect, EffectParam

PRESSURE_CHANNELS = ("*.pressure",)
ACCEL_CHANNELS = ("sternum.accel",)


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


SENSOR_INTERFACE = Effect(
    name="sensor_interface",
    summary="PVDF pressure gauges: gain error and first-order lag",
    mechanism=(
        "A PVDF film embedded in tissue reads the pressure through its acoustic coupling and a "
        "charge amplifier: its calibration is off by a gain and it responds with a lag."
    ),
    params=(
        EffectParam(
            "gain",
            "1",
            1.0,
            0.5,
            1.5,
            "[A] gauge gain against the true pressure; coupling and calibration errors of tens "
            "of percent",
        ),
        EffectParam(
            "lag_us",
            "us",
            0.0,
            0.0,
            50.0,
            "[A] first-order time constant of film and amplifier, up to 50 us",
        ),
    ),
    channels=PRESSURE_CHANNELS,
    kind="measurement",
    source="[A] gauge model; bilinear transform (Oppenheim & Schafer 2010)",
    equations="tau dy/dt + y = p; recorded G y",
    transform=transform_sensor_interface,
)

ACCELEROMETER_MOUNT = Effect(
    name="accelerometer_mount",
    summary="Mount resonance of the sternal accelerometer",
    mechanism=(
        "An accelerometer on a bracket or on soft tissue over the sternum sits on a compliant "
        "mount: content near the mount's natural frequency is amplified, above it attenuated."
    ),
    params=(
        EffectParam(
            "period_us",
            "us",
            0.0,
            0.0,
            500.0,
            "[A] mount natural period 1/f_n: 0 rigid; 20-500 us is f_n 2-50 kHz, the range of "
            "bonded to strapped mounts",
        ),
        EffectParam("damping_ratio", "1", 0.1, 0.02, 0.7, "[A] damping ratio of the mount"),
    ),
    channels=ACCEL_CHANNELS,
    kind="measurement",
    source="Harris' Shock and Vibration Handbook (2002) ch. 2 (transmissibility)",
    equations="a_m/a_b = (w^2 + 2 zeta w s)/(s^2 + 2 zeta w s + w^2), w = 2 pi / T",
    transform=transform_accelerometer_mount,
)

EFFECTS = (SENSOR_INTERFACE, ACCELEROMETER_MOUNT)
