"""Point numba's on-disk cache at a folder keyed by the kernels' source.

numba's ``cache=True`` checks only the timestamp of the file that defines a function, not of
the files whose kernels it calls, so an edited callee in another module would be served stale
from an old cache. Keying the cache folder by a digest of every kernel source file makes each
version of the kernels compile into its own folder. It runs before the kernel modules are
imported (``solver/__init__``); when numba was imported earlier (its configuration already
read from the environment), numba's ``config.CACHE_DIR`` is set too, which numba reads when
each cached kernel is defined. Honours ``NUMBA_CACHE_DIR`` as the parent folder (Docker
images set it to a writable path).
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path


def kernels_digest() -> str:
    h = hashlib.sha256()
    folder = Path(__file__).with_name("kernels")
    for path in sorted(folder.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def configure() -> str:
    """Set NUMBA_CACHE_DIR to <parent>/babt-<digest> unless already keyed; returns the folder."""
    current = os.environ.get("NUMBA_CACHE_DIR", "")
    digest = kernels_digest()
    if current.rstrip("/").endswith(f"babt-{digest}"):
        if "numba" in sys.modules:
            sys.modules["numba"].config.CACHE_DIR = current
        return current
    parent = (
        Path(current)
        if current
        else Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "babt-numba"
    )
    folder = parent / f"babt-{digest}"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        folder = Path("/tmp") / "babt-numba" / f"babt-{digest}"
        folder.mkdir(parents=True, exist_ok=True)
    os.environ["NUMBA_CACHE_DIR"] = str(folder)
    if "numba" in sys.modules:  # imported before us: its config has read the environment
        sys.modules["numba"].config.CACHE_DIR = str(folder)
    return str(folder)
