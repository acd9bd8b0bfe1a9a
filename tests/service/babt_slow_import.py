"""A kind module that takes ``BABT_TEST_IMPORT_SLEEP_S`` seconds to import: a worker's warm-up."""

from __future__ import annotations

import os
import time

time.sleep(float(os.environ.get("BABT_TEST_IMPORT_SLEEP_S", "0")))
