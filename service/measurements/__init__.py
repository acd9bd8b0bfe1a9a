"""Measurements: uploaded test data (CSV, ISO-MME, LS-DYNA) stored channel by channel."""
