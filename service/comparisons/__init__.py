"""Comparisons: a model run against a measurement, as a queued ``comparison`` job."""
