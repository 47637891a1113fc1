"""The tree as docs/architecture.md draws it: the module map is complete and true, and the
packages' import rules hold (common/ imports neither simhost/, deploy/ nor the roles)."""

from __future__ import annotations

import ast
import re

from .conftest import ROOT

PACKAGES = ("common", "leader", "follower", "simhost", "deploy")


def _modules() -> set[str]:
    return {
        str(p.relative_to(ROOT))
        for package in PACKAGES
        for p in (ROOT / package).rglob("*.py")
        if p.name not in ("__init__.py", "__main__.py")
    }


def test_the_module_map_lists_every_module_and_only_those() -> None:
    text = (ROOT / "docs" / "architecture.md").read_text()
    mapped = set(re.findall(r"^\| `([\w/]+\.py)` \|", text, flags=re.MULTILINE))
    modules = _modules()
    assert sorted(modules - mapped) == [], "modules missing from docs/architecture.md"
    assert sorted(mapped - modules) == [], "docs/architecture.md lists modules that do not exist"


def _imports(path: str) -> set[str]:
    tree = ast.parse((ROOT / path).read_text())
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module.split(".")[0])
    return found


def test_common_imports_no_process_package() -> None:
    offenders = {
        path: sorted(_imports(path) & {"simhost", "deploy", "leader", "follower"})
        for path in _modules()
        if path.startswith("common/")
    }
    assert {p: i for p, i in offenders.items() if i} == {}


def test_the_roles_import_only_common() -> None:
    for path in _modules():
        if path.startswith(("leader/", "follower/")):
            other = "follower" if path.startswith("leader/") else "leader"
            assert not _imports(path) & {"simhost", "deploy", other}, path
