"""Declarations of the measurement-chain effects: pressure gauge response, accelerometer mount.

Implemented in ``solver.effects.measurement_effects`` (transforms of recorded channels).
"""

from __future__ import annotations

from .base import Effect, EffectParam

PRESSURE_CHANNELS = ("*.pressure",)
ACCEL_CHANNELS = ("sternum.accel",)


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
)

EFFECTS = (SENSOR_INTERFACE, ACCELEROMETER_MOUNT)
