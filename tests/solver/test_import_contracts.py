"""solver's import graph keeps its contracts (pyproject's [tool.importlinter]): no cycle between
sibling modules or packages, the layers from the commands down to the kernels, the kernels
importing only numpy, numba and the standard library, no import of service. Every module of a
layered container is named in one of its layers, so a new module cannot sit outside them."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CONFIG = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
SOLVER_CONTRACTS = [c for c in CONFIG["contracts"] if c["id"].startswith("solver")]


def _children(container: str) -> set[str]:
    """Modules and packages directly inside a package (by file), ``__init__`` left out."""
    folder = ROOT.joinpath(*container.split("."))
    names = {p.stem for p in folder.glob("*.py") if p.stem != "__init__"}
    names |= {p.name for p in folder.iterdir() if (p / "__init__.py").is_file()}
    return names


def _layer_names(layer: str) -> set[str]:
    return {part.strip() for sep in ("|", ":") for part in layer.split(sep) if sep in layer} or {
        layer.strip()
    }


def test_solver_keeps_its_import_contracts() -> None:
    lint_imports = Path(sys.executable).with_name("lint-imports")
    argv = [str(lint_imports), "--no-cache"]
    for contract in SOLVER_CONTRACTS:
        argv += ["--contract", contract["id"]]
    out = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    assert f"Contracts: {len(SOLVER_CONTRACTS)} kept, 0 broken." in out.stdout


def test_every_module_of_a_layered_container_is_in_a_layer() -> None:
    layered = [c for c in SOLVER_CONTRACTS if c["type"] == "layers"]
    assert {c["containers"][0] for c in layered} >= {"solver", "solver.validation"}
    for contract in layered:
        (container,) = contract["containers"]
        named = set().union(*(_layer_names(layer) for layer in contract["layers"]))
        assert _children(container) - named == set(), contract["id"]
        assert named - _children(container) == set(), contract["id"]


def test_layer_names_split_on_either_separator() -> None:
    assert _layer_names("a : b") == {"a", "b"}
    assert _layer_names("a | b") == {"a", "b"}
    assert _layer_names("a") == {"a"}
