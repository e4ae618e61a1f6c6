"""The dependency direction of the tree (STYLE.md): derivation → settether; reference is
independent of both the derivation and the natural-coordinate model."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: subtree → modules it must never import. The command line and the API (settether/cli.py,
#: settether/api.py) may dispatch to either model; the models never see each other.
FORBIDDEN = {
    "derivation": ("settether", "reference"),
    "reference": ("derivation", "settether.model", "settether.integrator", "settether.api"),
    "settether/model": ("reference",),
    "settether/integrator": ("reference", "derivation", "settether.model"),
}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def _violations(subtree: str) -> list[str]:
    found = []
    for path in sorted((ROOT / subtree).rglob("*.py")):
        for name in _imports(path):
            for banned in FORBIDDEN[subtree]:
                if name == banned or name.startswith(banned + "."):
                    found.append(f"{path.relative_to(ROOT)} imports {name}")
    return found


@pytest.mark.parametrize("subtree", sorted(FORBIDDEN))
def test_dependency_direction(subtree):
    assert (ROOT / subtree).is_dir()
    assert _violations(subtree) == []


def test_the_scan_sees_imports(tmp_path):
    """The scanner itself: a planted import is found (so the test above can fail)."""
    planted = tmp_path / "m.py"
    planted.write_text("import settether.model\nfrom derivation.kernels import load_kernels\n")
    assert {"settether.model", "derivation.kernels", "derivation.kernels.load_kernels"} <= _imports(
        planted
    )
