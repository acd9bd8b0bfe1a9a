"""Solver-side validation: read measurements, compare a model run with them, see where it fails.

Readers (``read_measurement`` detects the format): the measurement CSV of FORMATS.md, ISO-MME
folders and zips, LS-DYNA nodout/elout/binout. Signals: SAE J211 CFC filters, a common grid,
trigger-offset and noise estimates. Metrics: RMSE, NRMSE, peak errors, ISO/TS 18571, Sprague &
Geers. ``compare`` builds the comparison report of API.md; ``plots`` draws it.
No HTTP or database code lives here.
"""

from .channelset import MAX_CHANNELS, MAX_UPLOAD_BYTES, Channel, ChannelSet, make_channel
from .compare import STAGE_WINDOWS_US, compare, prepare_channel
from .errors import ComparisonError, MeasurementError
from .filters import cfc_filter, minus_3db_frequency_hz
from .io_csv import histories_csv_text, read_measurement_csv, write_histories_csv
from .io_isomme import read_isomme
from .io_lsdyna import UNIT_SYSTEMS, read_binout, read_elout, read_nodout
from .iso18571 import iso18571
from .localize import localize
from .metrics import curve_metrics, nrmse_pct, rmse, sprague_geers
from .readers import detect_format, read_measurement

__all__ = [
    "MAX_CHANNELS",
    "MAX_UPLOAD_BYTES",
    "STAGE_WINDOWS_US",
    "UNIT_SYSTEMS",
    "Channel",
    "ChannelSet",
    "ComparisonError",
    "MeasurementError",
    "cfc_filter",
    "compare",
    "curve_metrics",
    "detect_format",
    "histories_csv_text",
    "iso18571",
    "localize",
    "make_channel",
    "minus_3db_frequency_hz",
    "nrmse_pct",
    "prepare_channel",
    "read_binout",
    "read_elout",
    "read_isomme",
    "read_measurement",
    "read_measurement_csv",
    "read_nodout",
    "rmse",
    "sprague_geers",
    "write_histories_csv",
]
