"""The package layering and the import graph, read from every module's source (AST).

Layers, bottom up: ``plugins`` (models and registries) < ``core`` (what both sides share:
MAVLink vocabulary, camera model, erasure code, settings schema, flight-log contract) <
``gcs`` | ``sitl`` | ``simgap`` (the live ground station, the simulator and the offline
sim-to-real gap diagnoser, never each other) < ``lab`` (tools that put them together on
purpose). Every import counts, also those inside functions or under
``TYPE_CHECKING``, and ``importlib.import_module("...")`` with a literal name.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("plugins", "core", "gcs", "sitl", "simgap", "lab")
ALLOWED: dict[str, frozenset[str]] = {
    "plugins": frozenset({"plugins"}),
    "core": frozenset({"plugins", "core"}),
    "gcs": frozenset({"plugins", "core", "gcs"}),
    "sitl": frozenset({"plugins", "core", "sitl"}),
    "simgap": frozenset({"plugins", "core", "simgap"}),
    "lab": frozenset({"plugins", "core", "gcs", "sitl", "simgap", "lab"}),
}
"""Which first-party packages a package may import (its own and those below it)."""
FIRST_PARTY = frozenset((*PACKAGES, "tests", "benchmarks", "fuzz"))


@dataclass(frozen=True, slots=True)
class Import:
    """One import in ``module`` (dotted name) at ``line``: the imported dotted name."""

    module: str
    line: int
    target: str


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict[str, Path]:
    """Every module of the layered packages by dotted name."""
    return {
        module_name(p): p
        for pkg in PACKAGES
        if (ROOT / pkg).is_dir()
        for p in sorted((ROOT / pkg).rglob("*.py"))
    }


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = module.split(".")
    if not is_package:
        base.pop()
    base = base[: len(base) - (node.level - 1)]
    return ".".join([*base, *([node.module] if node.module else [])])


def imports_of(module: str, path: Path, known: set[str]) -> Iterator[Import]:
    """The first-party names ``module`` imports; ``from a import b`` names ``a.b`` when that is
    a module, else ``a``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    is_package = path.name == "__init__.py"
    for node in ast.walk(tree):
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(module, is_package, node)
            subs = [f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in known]
            targets = subs if len(subs) == len(node.names) else [base, *subs]
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute | ast.Name)
            and (node.func.attr if isinstance(node.func, ast.Attribute) else node.func.id)
            in ("import_module", "__import__")
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            targets = [node.args[0].value]
        for target in targets:
            if target.split(".")[0] in FIRST_PARTY:
                yield Import(module, node.lineno, target)


def all_imports() -> list[Import]:
    found = modules()
    known = set(found)
    return [imp for name, path in found.items() for imp in imports_of(name, path, known)]


def forbidden(imports: list[Import]) -> list[str]:
    """'module:line imports target' for each import its package may not make."""
    return [
        f"{imp.module}:{imp.line} imports {imp.target}"
        for imp in imports
        if imp.target.split(".")[0] not in ALLOWED[imp.module.split(".")[0]]
    ]


def cycles(imports: list[Import]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    graph: dict[str, set[str]] = {}
    for imp in imports:
        graph.setdefault(imp.module, set())
        if imp.target != imp.module:
            graph[imp.module].add(imp.target)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph.get(start, ()))))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph.get(child, ())))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return found


def test_every_package_imports_only_its_own_layer_and_below() -> None:
    bad = forbidden(all_imports())
    assert not bad, "forbidden imports:\n" + "\n".join(bad)


def test_the_import_graph_has_no_cycles() -> None:
    found = cycles(all_imports())
    assert not found, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in found)


def test_the_checks_see_function_level_imports_and_cycles(tmp_path: Path) -> None:
    source = "def f():\n    from sitl.vehicle import SimVehicle\n    return SimVehicle\n"
    path = tmp_path / "probe.py"
    path.write_text(source, encoding="utf-8")
    found = list(imports_of("gcs.probe", path, {"sitl.vehicle"}))
    assert forbidden(found) == ["gcs.probe:2 imports sitl.vehicle"]
    loop = [Import("gcs.a", 1, "gcs.b"), Import("gcs.b", 1, "gcs.c"), Import("gcs.c", 3, "gcs.a")]
    assert cycles(loop) == [["gcs.a", "gcs.b", "gcs.c"]]
    assert cycles(loop[:2]) == []
