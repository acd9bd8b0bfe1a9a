"""Signal processing shared by the outputs and the validation: SAE J211 CFC filters, a common
uniform grid, trigger offset and noise estimates, lagged correlation.

Depends on numpy, scipy and numba only; nothing in the solver's model is imported here.
"""
