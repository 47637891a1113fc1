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


def _prefixes(module: str) -> list[str]:
    parts = module.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts) + 1)]


def _run_time_imports(body: list[ast.stmt], module: str, known: set[str]) -> set[str]:
    """The project modules a module's top level imports when it runs (TYPE_CHECKING blocks
    and imports inside functions left out), each with the packages it runs first."""
    found: set[str] = set()
    for node in body:
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            found |= _run_time_imports(node.orelse, module, known)
        elif isinstance(node, (ast.If, ast.Try)):
            nested = [*node.body, *node.orelse]
            if isinstance(node, ast.Try):
                nested += [s for h in node.handlers for s in h.body] + node.finalbody
            found |= _run_time_imports(nested, module, known)
        elif isinstance(node, ast.Import):
            found |= {p for alias in node.names for p in _prefixes(alias.name)}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found |= set(_prefixes(node.module))
            found |= {f"{node.module}.{a.name}" for a in node.names}
    return {m for m in found if m in known and m not in _prefixes(module)}


def test_no_module_level_import_cycle() -> None:
    """Which module a process imports first must not matter: the top-level import graph has no
    cycle (one would fail as "partially initialized module" from some entry point)."""
    paths = {
        str(p.relative_to(ROOT).with_suffix("")).replace("/", ".").removesuffix(".__init__"): p
        for package in PACKAGES
        for p in (ROOT / package).rglob("*.py")
    }
    known = set(paths)
    graph = {
        m: _run_time_imports(ast.parse(p.read_text()).body, m, known) for m, p in paths.items()
    }
    cycles = []
    for start in sorted(graph):  # a path from start back to itself
        seen, frontier = set(), [(start, [start])]
        while frontier:
            module, path = frontier.pop()
            for nxt in sorted(graph[module]):
                if nxt == start:
                    cycles.append(" → ".join([*path, start]))
                elif nxt not in seen:
                    seen.add(nxt)
                    frontier.append((nxt, [*path, nxt]))
    assert cycles == []
