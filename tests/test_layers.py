"""The layers, read from the source: ``ga`` never imports ocp's upper layers or ``compare``,
``ocp`` never imports ``ga`` or ``compare``, and compare's rooms (its subpackages) import nothing
above them nor each other, except the store (see docs/architecture.md).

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

COMPARE_ROOMS = {"compare.store": (), "compare.library": ("compare.store",),
                 "compare.calibration": ("compare.store",),
                 "compare.figures": ("compare.store", "compare.library", "compare.calibration"),
                 "compare.cli": ("compare.store", "compare.library", "compare.calibration",
                                 "compare.figures")}
"""compare's subpackages, each with the rooms it stands on (the results file's mapping)."""

MAX_LINES = 600
"""The longest a module of ``ocp``, ``ga`` and ``compare`` is, except :data:`LONG_MODULES`."""

LONG_MODULES: dict[str, str] = {}
"""The modules over :data:`MAX_LINES` lines, and what they hold."""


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


def _modules(package: str) -> dict[str, Path]:
    """Every module of ``package`` (subpackages included) by its dotted name; a package is its
    ``__init__.py``."""
    found = {}
    for path in sorted((ROOT / package.replace(".", "/")).rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return found


def _package_of(module: str, path: Path) -> str:
    """The package in which ``module``'s relative imports are resolved."""
    return module if path.name == "__init__.py" else module.rpartition(".")[0]


def _violations(package: str, forbidden: tuple[str, ...]) -> list[str]:
    found = []
    for module, path in _modules(package).items():
        for line, imported in imports(path.read_text(encoding="utf-8"), _package_of(module, path)):
            if _is_under(imported, forbidden):
                found.append(f"{path.relative_to(ROOT)}:{line} imports {imported}")
    return found


def test_ga_imports_only_the_bottom_of_ocp():
    assert not _violations("ga", GA_FORBIDDEN)


def test_ocp_imports_neither_ga_nor_compare():
    assert not _violations("ocp", OCP_FORBIDDEN)


@pytest.mark.parametrize("room", sorted(COMPARE_ROOMS))
def test_compares_rooms_import_nothing_upward(room):
    """A room imports no other room but those it stands on (the command and the figures stand
    on the others, nothing on the command)."""
    others = tuple(other for other in COMPARE_ROOMS
                   if other != room and other not in COMPARE_ROOMS[room])
    assert not _violations(room, others)


def test_compares_lower_modules_import_no_room():
    """The modules below the rooms (atomic writes, workers, progress, the cross-validation and
    the reproduction, the figures' common parts) stand on ``ocp`` and ``ga`` only."""
    rooms = tuple(COMPARE_ROOMS)
    for module, path in _modules("compare").items():
        if module == "compare" or _is_under(module, rooms):
            continue
        assert not [imported for _, imported in imports(path.read_text(encoding="utf-8"),
                                                        "compare")
                    if _is_under(imported, rooms)], module


def test_no_module_is_longer_than_max_lines():
    """Every module of the packages is at most :data:`MAX_LINES` long, except
    :data:`LONG_MODULES` (which are: a module that got shorter leaves the list)."""
    long = {}
    for package in ("ocp", "ga", "compare"):
        for path in _modules(package).values():
            lines = len(path.read_text(encoding="utf-8").splitlines())
            if lines > MAX_LINES:
                long[str(path.relative_to(ROOT))] = lines
    assert sorted(long) == sorted(LONG_MODULES), long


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
        for path in sorted((ROOT / folder).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if not isinstance(node, ast.ImportFrom):
                    continue
                ours = node.level > 0 or (node.module or "").split(".")[0] in {"ocp", "ga",
                                                                                 "compare"}
                for alias in node.names:
                    if ours and alias.name.startswith("_") and not alias.name.startswith("__"):
                        found.append(f"{path.relative_to(ROOT)}:{node.lineno} {alias.name}")
    assert found == []


def _internal_imports(module: str, package: str, source: str, modules: set[str]) -> set[str]:
    """The ``modules`` (of one top package) that ``module`` imports, its ``source`` read with
    relative imports in ``package``, function-local imports included, ``if TYPE_CHECKING:``
    blocks (annotations only) left out.

    Importing ``a.b.c`` runs the package ``a.b`` too: it counts, unless it is a package of
    ``module`` itself (already being imported then). The top package is not counted.
    """
    tree = ast.parse(source)
    skipped: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and ast.unparse(node.test) in {"TYPE_CHECKING",
                                                                   "typing.TYPE_CHECKING"}:
            skipped.update(id(child) for child in ast.walk(node))
    named = set()
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            named.add(base)
            named.update(f"{base}.{alias.name}" for alias in node.names)
        elif isinstance(node, ast.Import):
            named.update(alias.name for alias in node.names)
    found = set()
    own = {module.rsplit(".", depth)[0] for depth in range(module.count(".") + 1)}
    for name in named & modules:
        parts = name.split(".")
        found.update(".".join(parts[:end]) for end in range(2, len(parts) + 1))
    return (found & modules) - own


@pytest.mark.parametrize("package", ["ocp", "ga", "compare"])
def test_no_import_circles_within_a_package(package):
    """The modules of a package (subpackages included) import each other without a circle,
    function-local imports included (a circle hidden inside a function is still one)."""
    paths = _modules(package)
    modules = set(paths) - {package}
    graph = {name: _internal_imports(name, _package_of(name, paths[name]),
                                     paths[name].read_text(encoding="utf-8"), modules)
             for name in modules}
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


def test_the_circle_check_sees_subpackages():
    modules = {"compare.library", "compare.library.points", "compare.library.solve",
               "compare.store", "compare.store.core", "compare.figures"}
    source = ("from .points import Library\nfrom . import solve as s\nfrom .. import store\n"
              "def f():\n    from ..figures import x\n"
              "if TYPE_CHECKING:\n    from ..store.core import Layout\n")
    assert _internal_imports("compare.library", "compare.library", source, modules) == {
        "compare.library.points", "compare.library.solve", "compare.store", "compare.figures"}
    # a module outside the room runs the room's __init__ too; one inside does not
    assert _internal_imports("compare.figures", "compare", "from .library.points import L",
                             modules) == {"compare.library", "compare.library.points"}
    assert _internal_imports("compare.library.solve", "compare.library",
                             "from compare.library.points import L\nimport compare.store.core",
                             modules) == {"compare.library.points", "compare.store",
                                          "compare.store.core"}


@pytest.mark.parametrize("package", ["ocp", "ga", "compare", "compare.calibration",
                                     "compare.library", "compare.store"])
def test_a_packages_public_names_hold_no_modules(package):
    """``__all__`` lists what a user calls or reads; submodules are reached by their names."""
    module = importlib.import_module(package)
    listed = [name for name in module.__all__
              if isinstance(getattr(module, name), types.ModuleType)]
    assert listed == []
