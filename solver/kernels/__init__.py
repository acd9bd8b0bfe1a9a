"""numba kernels of the explicit solver: pure functions over preallocated arrays.

Material choice and effect wiring happen in Python before the time loop, through data
(parameter tables, flags, integer ids), so no combination of effects recompiles a kernel.
"""
