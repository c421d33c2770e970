"""The layers, read from the source: ``ga`` never imports ocp's upper layers or ``compare``, and
``ocp`` never imports ``ga`` or ``compare``.

``import ocp`` loads every submodule (plain imports, no lazy loading), so the rule cannot be seen
in ``sys.modules``; it is a rule about what each file imports, and is checked on the files' ASTs.
"""

from __future__ import annotations

import ast
import importlib
import types
from collections.abc import Iterator
from pathlib import Path

import pytest

import ocp

ROOT = Path(__file__).resolve().parent.parent

GA_FORBIDDEN = ("ocp.collocation", "ocp.solver", "ocp.accuracy", "ocp.simulation", "compare")
"""What ``ga`` builds without: it needs ocp's parameters, model, solution and Ipopt call only."""

OCP_FORBIDDEN = ("ga", "compare")
"""``ocp`` is the bottom layer."""


def _origin(module: str, name: str) -> str:
    """The module that defines ``module.name``: a submodule, or the home of a re-exported name."""
    try:
        value = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError):
        return f"{module}.{name}"
    if isinstance(value, types.ModuleType):
        return value.__name__
    home = getattr(value, "__module__", None)
    return home if isinstance(home, str) else f"{module}.{name}"


def imports(source: str, package: str) -> Iterator[tuple[int, str]]:
    """``(line, module)`` for every module a file of ``package`` imports or reaches by name.

    ``import a.b`` gives ``a.b``; ``from a import b`` gives ``a`` and the home of ``a.b`` (a
    submodule, or the module that defines a re-exported function); ``import ocp`` followed by
    ``ocp.solve`` gives the home of ``ocp.solve``. Relative imports are resolved in ``package``.
    """
    tree = ast.parse(source)
    aliases: dict[str, str] = {}   # local name -> module, from plain ``import``
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
                if alias.asname:
                    aliases[alias.asname] = alias.name
                else:
                    aliases.setdefault(alias.name.split(".")[0], alias.name.split(".")[0])
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            if base:
                yield node.lineno, base
            for alias in node.names:
                if alias.name != "*":
                    yield node.lineno, (_origin(base, alias.name) if base else alias.name)
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                and node.value.id in aliases):
            yield node.lineno, _origin(aliases[node.value.id], node.attr)


def _is_under(module: str, forbidden: tuple[str, ...]) -> bool:
    return any(module == name or module.startswith(name + ".") for name in forbidden)


def _violations(package: str, forbidden: tuple[str, ...]) -> list[str]:
    found = []
    for path in sorted((ROOT / package).glob("*.py")):
        for line, module in imports(path.read_text(encoding="utf-8"), package):
            if _is_under(module, forbidden):
                found.append(f"{path.relative_to(ROOT)}:{line} imports {module}")
    return found


def test_ga_imports_only_the_bottom_of_ocp():
    assert not _violations("ga", GA_FORBIDDEN)


def test_ocp_imports_neither_ga_nor_compare():
    assert not _violations("ocp", OCP_FORBIDDEN)


@pytest.mark.parametrize("source", [
    "import ocp.solver",
    "from ocp import collocation",
    "from ocp.accuracy import refine_mesh",
    "from ocp import solve",                           # a re-exported function of ocp.solver
    "import ocp\ndef f():\n    return ocp.simulate",   # reached through the package
    "import ocp as o\no.collocation.transcription",
    "from .. import compare",
    "def f():\n    import compare.cli",
])
def test_the_reader_sees_every_way_of_importing(source):
    assert any(_is_under(module, GA_FORBIDDEN) for _, module in imports(source, "ga"))


@pytest.mark.parametrize("source", [
    "from ocp.model import model", "from ocp import ipopt", "from ocp.parameters import Robot",
    "from .genes import polynomials", "import ocp\nocp.Robot", "import numpy as np",
])
def test_the_reader_passes_the_bottom_layer(source):
    assert not [m for _, m in imports(source, "ga") if _is_under(m, GA_FORBIDDEN)]


def test_ocp_exports_are_plain_attributes():
    # no PEP 562 __getattr__: what ``ocp`` offers, IDEs and type checkers see
    assert "__getattr__" not in vars(ocp)
    for name in ocp.__all__:
        assert name in vars(ocp), name
    assert ocp.solve is ocp.solver.solve and ocp.simulate is ocp.simulation.simulate
    assert ocp.accuracy.MeshRefinement is ocp.accuracy.MeshRefinement


def test_no_private_name_is_imported_across_modules():
    """A name with a leading underscore is its module's own: no other module of the packages or
    the benchmarks imports it (``from x import _name``), function-local imports included."""
    found = []
    for folder in ("ocp", "ga", "compare", "benchmarks"):
        for path in sorted((ROOT / folder).glob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if not isinstance(node, ast.ImportFrom):
                    continue
                ours = node.level > 0 or (node.module or "").split(".")[0] in {"ocp", "ga",
                                                                                 "compare"}
                for alias in node.names:
                    if ours and alias.name.startswith("_") and not alias.name.startswith("__"):
                        found.append(f"{path.relative_to(ROOT)}:{node.lineno} {alias.name}")
    assert found == []


def _local_imports(path: Path, package: str) -> set[str]:
    """The modules of ``package`` that the file at ``path`` imports, function-local imports
    included, ``if TYPE_CHECKING:`` blocks (annotations only) left out."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skipped: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and ast.unparse(node.test) in {"TYPE_CHECKING",
                                                                   "typing.TYPE_CHECKING"}:
            skipped.update(id(child) for child in ast.walk(node))
    found = set()
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            if node.module:
                found.add(node.module.split(".")[0])
            else:
                found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and \
                node.module.startswith(package + "."):
            found.add(node.module.split(".")[1])
        elif isinstance(node, ast.Import):
            found.update(alias.name.split(".")[1] for alias in node.names
                         if alias.name.startswith(package + "."))
    return found - {path.stem}


@pytest.mark.parametrize("package", ["ocp", "ga", "compare"])
def test_no_import_circles_within_a_package(package):
    """The modules of a package import each other without a circle, function-local imports
    included (a circle hidden inside a function is still one)."""
    folder = ROOT / package
    modules = {path.stem for path in folder.glob("*.py")} - {"__init__"}
    graph = {name: _local_imports(folder / f"{name}.py", package) & modules for name in modules}
    state: dict[str, int] = {}
    circles = []

    def visit(name: str, trail: list[str]) -> None:
        state[name] = 1
        for other in sorted(graph[name]):
            if state.get(other) == 1:
                circles.append(trail[trail.index(other):] + [other])
            elif other not in state:
                visit(other, trail + [other])
        state[name] = 2

    for name in sorted(graph):
        if name not in state:
            visit(name, [name])
    assert circles == []


@pytest.mark.parametrize("package", ["ocp", "ga", "compare"])
def test_a_packages_public_names_hold_no_modules(package):
    """``__all__`` lists what a user calls or reads; submodules are reached by their names."""
    module = importlib.import_module(package)
    listed = [name for name in module.__all__
              if isinstance(getattr(module, name), types.ModuleType)]
    assert listed == []
