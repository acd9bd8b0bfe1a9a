"""The non-dominated set of a table of objectives (each minimised; ``max:`` ones negated).

Design i is dominated when some design j is no worse in every objective and better in one:
``all(F[j] <= F[i]) and any(F[j] < F[i])``. The front is the designs no other dominates; two
designs with equal objectives are both on it.
"""

from __future__ import annotations

import numpy as np


def non_dominated(values: np.ndarray) -> np.ndarray:
    """Indices of the rows of ``values`` (n designs x m objectives, all minimised) that no
    other row dominates, in row order."""
    f = np.asarray(values, dtype=float)
    if f.ndim != 2:
        raise ValueError("values must be a 2-D array (designs x objectives)")
    keep = []
    for i in range(f.shape[0]):
        no_worse = np.all(f <= f[i], axis=1)
        better = np.any(f < f[i], axis=1)
        if not np.any(no_worse & better):
            keep.append(i)
    return np.asarray(keep, dtype=int)


def parse_objectives(text: str) -> list[tuple[str, str]]:
    """``"/a,max:/b"`` as ``[("/a", "min"), ("/b", "max")]`` (names unchecked)."""
    out: list[tuple[str, str]] = []
    for raw in text.split(","):
        item = raw.strip()
        if not item:
            continue
        if item.startswith("max:"):
            out.append((item[4:].strip(), "max"))
        elif item.startswith("min:"):
            out.append((item[4:].strip(), "min"))
        else:
            out.append((item, "min"))
    return out
