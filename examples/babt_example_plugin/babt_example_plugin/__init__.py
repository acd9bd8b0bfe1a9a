"""``dic_scale``: a scale (calibration) error of the DIC back-face deformation, BFD x s.

Mirror-image 3D-DIC measures the back face through a calibrated stereo rig; an error of the
calibration target's scale or of the mirror geometry scales every displacement [A: an example
of a measurement-chain effect; range +-15 %]. It acts on the recorded ``bfd`` only, after the
run, as every measurement-chain effect does.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from solver.effects import Effect, EffectParam

try:
    __version__ = version("babt-example-plugin")
except PackageNotFoundError:  # not installed (imported from a source tree)
    __version__ = "0.1.0"


def transform_dic_scale(hist, params: dict[str, float]) -> None:
    """``bfd <- s bfd`` (s = 1: off)."""
    s = params["scale"]
    if s != 1.0 and "bfd" in hist.channels:
        hist.channels["bfd"] = s * hist.channels["bfd"]


DIC_SCALE = Effect(
    name="dic_scale",
    summary="Scale (calibration) error of the DIC back-face deformation",
    mechanism="A mis-scaled stereo calibration scales every measured back-face displacement.",
    params=(EffectParam("scale", "1", 1.0, 0.85, 1.15, "[A] calibration scale error up to 15 %"),),
    channels=("bfd",),
    version=__version__,
    kind="measurement",
    source="example plugin (babt_example_plugin)",
    equations="bfd_recorded = s bfd",
    transform=transform_dic_scale,
)
