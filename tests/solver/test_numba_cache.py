"""The kernels' numba cache folder is keyed by their source, even when numba came first."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_numba_imported_before_the_solver_still_caches_in_the_keyed_folder(tmp_path):
    code = (
        "import numba\n"
        "import solver\n"
        "from solver._numba_cache import kernels_digest\n"
        "assert numba.config.CACHE_DIR.endswith('babt-' + kernels_digest())\n"
        "from solver.kernels import timeloop\n"
        "print(timeloop.advance._cache._cache_path)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True,
                         text=True, check=True)  # fmt: skip
    assert out.stdout.strip().startswith(str(tmp_path / "babt-numba"))
