"""The effect catalog: named physical, measurement-chain or reference-model mechanisms, off in
the baseline.

An effect (PHYSICS.md 2.4, VALIDATION.md 5) has a few bounded parameters and an off state.
Its declaration (name, parameters, ranges, claimed channels) is data in
``solver.effect_declarations``; the implementations here act only through data
(ARCHITECTURE.md "Effects and plugins"):

- a physical effect's ``apply(model, params)`` edits the arrays of a built ``ShotModel``
  before the time loop: material-table columns reserved for it (Prony terms, Cowper-Symonds,
  compaction), contact gaps and stiffnesses, the laminate's per-segment bending multiplier,
  rows of the built-in source table (``kernels.timeloop``: constant forces, linear springs and
  dashpots on laminate or tissue nodes). No kernel is recompiled for any combination.
- a measurement-chain effect's ``transform(histories, params)`` changes recorded channels
  (sensor gain and lag, mount resonance) after the run. Physical effects never do that.
- a reference-model effect (kind ``reference_model``) reproduces another model's numerics
  when the data come from that model; it edits the built model as a physical effect does.

The built-in catalog has fifteen mechanisms, each off in the baseline:

- interface (``contact_effects``): armor_body_gap, curvature_mismatch, trauma_pad; they set
  the contact gap0, kc and cc and may move the laminate;
- laminate (``laminate_effects``): laminate_delamination (S_BEND per segment), edge_support
  (source springs of kind 3);
- tissue (``tissue_effects``): cavity_gaps, tissue_viscoelasticity, strain_rate_hardening,
  compaction; material-table columns (and lumped masses);
- measurement (``measurement_effects``): sensor_interface, accelerometer_mount; recorded
  channels only;
- reference model (``reference_model_effects``): volumetric_locking, fluid_viscosity,
  reference_lung, foam_heart; material-table columns of muscle, filling, lung and heart.

Every effect's defaults are its off state, and with them ``apply``/``transform`` change nothing
(tests/effects check the run is bit-identical to the baseline). ``channels`` are fnmatch
patterns over RESULT.md channel names.

Effects from other packages register through the ``babt.effects`` entry point group
(``solver.effect_declarations.plugins``) and come after the built-in ones.
"""

from __future__ import annotations

from ..effect_declarations import ENTRY_POINT_GROUP, Effect, EffectParam, by_name, plugins
from .contact_effects import EFFECTS as _CONTACT
from .laminate_effects import EFFECTS as _LAMINATE
from .measurement_effects import EFFECTS as _MEASUREMENT
from .reference_model_effects import EFFECTS as _REFERENCE_MODEL
from .tissue_effects import EFFECTS as _TISSUE

BUILTIN_EFFECTS: tuple[Effect, ...] = (
    _CONTACT + _LAMINATE + _TISSUE + _MEASUREMENT + _REFERENCE_MODEL
)


def catalog() -> dict[str, Effect]:
    """Every effect known to this installation (built-in first, then plugins), by name."""
    return by_name(BUILTIN_EFFECTS + plugins())


__all__ = ["BUILTIN_EFFECTS", "ENTRY_POINT_GROUP", "Effect", "EffectParam", "catalog"]
