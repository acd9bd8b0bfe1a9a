"""Measurement readers: the measurement CSV of FORMATS.md, ISO-MME folders and zips, LS-DYNA
nodout/elout (``io_lsdyna``) and binout (``io_binout``); ``readers.read_measurement`` detects
the format. Each returns a ``ChannelSet`` in SI units (``units``) or raises
``MeasurementError`` naming file, line and field (``inputs``: limits and mapping files).
"""
