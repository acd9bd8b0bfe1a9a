"""History channel names of RESULT.md and their SI units. These names stay stable."""

from __future__ import annotations

CHANNEL_UNITS: dict[str, str] = {
    "bfd": "m",
    "plate.back_velocity": "m/s",
    "projectile.velocity": "m/s",
    "projectile.length": "m",
    "muscle.outer.disp": "m",
    "muscle.inner.disp": "m",
    "vc_local": "m/s",
    "sternum.front.pressure": "Pa",
    "sternum.back.pressure": "Pa",
    "sternum.accel": "m/s^2",
    "sternum.stress": "Pa",
    "sternum.disp": "m",
    "costal_cartilage.front.pressure": "Pa",
    "costal_cartilage.back.pressure": "Pa",
    "costal_cartilage.disp": "m",
    "costal_cartilage.stress": "Pa",
    "rib.stress": "Pa",
    "sternum_soft.front.pressure": "Pa",
    "sternum_soft.back.pressure": "Pa",
    "costal_soft.front.pressure": "Pa",
    "costal_soft.back.pressure": "Pa",
    "right_lung.pressure": "Pa",
    "right_lung.disp": "m",
    "right_lung.stress": "Pa",
    "heart.pressure": "Pa",
    "heart.disp": "m",
    "heart.stress": "Pa",
    "left_lung.pressure": "Pa",
    "left_lung.disp": "m",
}

# Channels that exist only when there is a body behind the insert.
BODY_CHANNELS = frozenset(
    name
    for name in CHANNEL_UNITS
    if name.split(".")[0]
    in {
        "muscle",
        "vc_local",
        "sternum",
        "costal_cartilage",
        "rib",
        "sternum_soft",
        "costal_soft",
        "right_lung",
        "heart",
        "left_lung",
    }
)


def unit_of(channel: str) -> str:
    """SI unit of a channel; names outside RESULT.md's list take the unit of their last word."""
    if channel in CHANNEL_UNITS:
        return CHANNEL_UNITS[channel]
    last = channel.rsplit(".", 1)[-1]
    return {
        "pressure": "Pa",
        "stress": "Pa",
        "disp": "m",
        "accel": "m/s^2",
        "velocity": "m/s",
    }.get(last, "1")
