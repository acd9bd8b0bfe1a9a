"""service's import graph keeps its contracts (pyproject's [tool.importlinter]): HTTP resources
above the job engine above the database, the engine free of the web stack, and no cycle
between sibling modules or packages."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from svc_helpers import ROOT

CONTRACTS = ("service-layers", "service-engine-no-http", "service-acyclic")


def test_service_keeps_its_import_contracts() -> None:
    lint_imports = Path(sys.executable).with_name("lint-imports")
    argv = [str(lint_imports), "--no-cache"]
    for contract in CONTRACTS:
        argv += ["--contract", contract]
    out = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    assert f"Contracts: {len(CONTRACTS)} kept, 0 broken." in out.stdout
