"""The reference shares only parameters and the results format with settether (issue 5):
no import of its model, integrator or the derivation kernels."""

from __future__ import annotations

import ast
from pathlib import Path

import reference.model

#: parameters, the results formats (of a run, and of a linearisation: the plain record
#: settether.stability.spectrum.Linearisation), the closed forms, and the linear algebra of
#: modes on given matrices (settether.modal: no model code, it sees only M, C, K and a
#: null-space basis)
ALLOWED = {
    "settether.scenario", "settether.results", "settether.analytic", "settether.modal",
    "settether.stability.spectrum",
}  # fmt: skip


def _imports(path: Path) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            if node.module == "settether":
                names |= {f"settether.{alias.name}" for alias in node.names}
            else:
                names.add(node.module)
    return names


def test_reference_imports_only_the_shared_parts_of_settether():
    # (reference.model's folder: under pytest, ``reference`` itself can resolve to a
    # namespace package spanning tests/reference too)
    files = sorted(Path(reference.model.__file__).parent.glob("*.py"))
    assert len(files) > 5
    for path in files:
        for name in _imports(path):
            top = name.split(".")[0]
            assert top != "derivation", (path.name, name)
            if top == "settether":
                assert name in ALLOWED, (path.name, name)
