"""Report the hidden-effect protocol's figures at the end of the session.

They are printed (``pytest -s`` shows them) and, when ``BABT_DIAGNOSIS_FIGURES`` names a file,
written there as JSON.
"""

from __future__ import annotations

import json
import os


def pytest_sessionfinish(session, exitstatus):
    try:
        from test_diagnosis_hidden import FIGURES
    except ImportError:
        return
    if not FIGURES:
        return
    text = json.dumps(FIGURES, indent=1, default=str)
    print("\nhidden-effect figures:\n" + text)
    path = os.environ.get("BABT_DIAGNOSIS_FIGURES")
    if path:
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(text)
