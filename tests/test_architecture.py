"""The import structure of wedge_env/, agents/ and training/, read from the source (AST):
no module imports a private (underscore) name from another, and the imports have no cycle.

The repo's agents/ and training/ install as ``wedge_env.agents`` and ``wedge_env.training``;
every import, also one inside a function (a lazy import is still a dependency), counts."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {
    "wedge_env": "wedge_env",
    "agents": "wedge_env.agents",
    "training": "wedge_env.training",
}


def module_files() -> dict[str, Path]:
    """Every module of the three packages by its import name."""
    modules = {}
    for folder, package in PACKAGES.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            parts = list(path.relative_to(ROOT / folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            modules[".".join([package, *parts])] = path
    return modules


MODULES = module_files()


def imports(name: str, path: Path) -> list[tuple[str, str | None, int]]:
    """(module, imported name or None, line) of every import in ``path``, relative ones
    resolved; ``from package import submodule`` names the submodule."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(alias.name, None, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                base = f"{anchor}.{base}".rstrip(".")
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                found.append((sub, None, node.lineno) if sub in MODULES else
                             (base, alias.name, node.lineno))  # fmt: skip
    return found


def private_imports() -> list[str]:
    bad = []
    for name, path in MODULES.items():
        for module, imported, line in imports(name, path):
            if module not in MODULES and not module.startswith(tuple(PACKAGES.values())):
                continue  # another project's module
            private = [p for p in [*module.split("."), imported or ""] if p.startswith("_")]
            if [p for p in private if not (p.startswith("__") and p.endswith("__"))]:
                what = f"{module}.{imported}" if imported else module
                bad.append(f"{path.relative_to(ROOT)}:{line} imports {what}")
    return bad


def cycles() -> list[list[str]]:
    """The import cycles (each once, from its smallest module name), by depth-first search."""
    graph = {
        name: sorted({m for m, _, _ in imports(name, path) if m in MODULES and m != name})
        for name, path in MODULES.items()
    }
    found: set[tuple[str, ...]] = set()

    def visit(node: str, stack: list[str]) -> None:
        for nxt in graph[node]:
            if nxt in stack:
                cycle = stack[stack.index(nxt) :]
                start = cycle.index(min(cycle))
                found.add(tuple(cycle[start:] + cycle[:start]))
            elif nxt not in done:
                visit(nxt, [*stack, nxt])
        done.add(node)

    done: set[str] = set()
    for name in graph:
        if name not in done:
            visit(name, [name])
    return [list(c) for c in sorted(found)]


def test_the_scan_sees_every_package_and_resolves_imports() -> None:
    assert {"wedge_env.env", "wedge_env.agents.run", "wedge_env.training.train"} <= set(MODULES)
    found = {
        (m, i)
        for m, i, _ in imports("wedge_env.training.train", MODULES["wedge_env.training.train"])
    }
    assert {("wedge_env.training.cli", "run_cli"), ("wedge_env.agents.run", "MODEL")} <= found
    found = {(m, i) for m, i, _ in imports("wedge_env.agents", MODULES["wedge_env.agents"])}
    assert ("wedge_env.agents.textbook", "TextbookPolicy") in found  # a module's own package


def test_no_module_imports_a_private_name_from_another() -> None:
    assert private_imports() == []


def test_the_imports_have_no_cycle() -> None:
    assert cycles() == []


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        ("from wedge_env.task import _hidden\n", "private"),
        ("from . import env\nfrom .env import _x\n", "private"),
    ],
)
def test_the_private_scan_catches_a_private_import(source, expected, tmp_path, monkeypatch) -> None:
    path = tmp_path / "mod.py"
    path.write_text(source)
    monkeypatch.setitem(MODULES, "wedge_env.mod", path)
    monkeypatch.setattr("test_architecture.ROOT", tmp_path)
    assert any("mod.py" in line for line in private_imports()) == (expected == "private")


def test_the_cycle_scan_catches_a_lazy_cycle(tmp_path, monkeypatch) -> None:
    (tmp_path / "a.py").write_text("from wedge_env import b\n")
    (tmp_path / "b.py").write_text("def f():\n    from wedge_env.a import g\n")
    modules = {"wedge_env.a": tmp_path / "a.py", "wedge_env.b": tmp_path / "b.py"}
    monkeypatch.setattr("test_architecture.MODULES", modules)
    assert cycles() == [["wedge_env.a", "wedge_env.b"]]
