"""The layout's rules, checked on the import graph of ``src/activecath`` (issue 18, STYLE.md).

Layers, lowest first; an import may only point down or sideways within its layer::

    design -> models -> kinematics -> studies -> cli, viewer

- no import cycles between modules (an import inside a function counts: it is a cycle all the
  same, only deferred; imports under ``if TYPE_CHECKING:`` do not, they never run);
- no module imports a private name (``_x``) or a private module of another package; a package's
  own subpackages may use its private modules (``models.cosserat`` uses ``models._strategy``);
- plotting (matplotlib) is loaded only by figure modules, and they are imported only where a
  figure is drawn (importing anything else never loads matplotlib);
- no module is much over 700 lines.

The graph is read from the sources with :mod:`ast`, not by importing them, so the test is fast
and sees imports that run only on some paths.
"""

from __future__ import annotations

import ast
import functools
from dataclasses import dataclass
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
ROOT = "activecath"

#: Top-level package of ``activecath`` -> its layer (0 lowest).
LAYER: dict[str, int] = {
    "design": 0,
    "models": 1,
    "kinematics": 2,
    "studies": 3,
    "cli": 4,
    "viewer": 4,
}

MAX_LINES = 720


@dataclass(frozen=True)
class Import:
    importer: str  # dotted module name
    target: str  # dotted module name imported (or whose name is imported)
    name: str | None  # the name taken from it (``from target import name``), else None
    line: int
    deferred: bool  # inside a function: runs only when called
    type_only: bool  # under ``if TYPE_CHECKING:``


def module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def is_package(name: str) -> bool:
    return (SRC / Path(*name.split(".")) / "__init__.py").exists()


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted((SRC / ROOT).rglob("*.py"))}


def _resolve(importer: str, level: int, module: str | None) -> str:
    if level == 0:
        return module or ""
    base = importer.split(".")
    if not is_package(importer):
        base = base[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([module] if module else []))


def imports_of(name: str, path: Path) -> list[Import]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found: list[Import] = []

    def visit(node: ast.AST, deferred: bool, type_only: bool) -> None:
        for child in ast.iter_child_nodes(node):
            child_deferred = deferred or isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda)
            child_type_only = type_only
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                for sub in child.body:
                    visit_one(sub, deferred, True)
                for sub in child.orelse:
                    visit_one(sub, deferred, type_only)
                continue
            visit_one(child, child_deferred, child_type_only)

    def visit_one(child: ast.AST, deferred: bool, type_only: bool) -> None:
        if isinstance(child, ast.Import):
            for alias in child.names:
                found.append(Import(name, alias.name, None, child.lineno, deferred, type_only))
        elif isinstance(child, ast.ImportFrom):
            target = _resolve(name, child.level, child.module)
            for alias in child.names:
                sub = f"{target}.{alias.name}"
                if sub in ALL_MODULES:  # ``from pkg import module``
                    found.append(Import(name, sub, None, child.lineno, deferred, type_only))
                else:
                    found.append(Import(name, target, alias.name, child.lineno, deferred, type_only))
        elif isinstance(child, ast.Call) and ast.unparse(child.func) in {"importlib.import_module", "import_module"}:
            pass  # dynamic imports (the public API's lazy table, the model registry) are data, not edges
        visit(child, deferred or isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda), type_only)

    visit(tree, False, False)
    return found


ALL_MODULES = modules()
IMPORTS = [imp for name, path in ALL_MODULES.items() for imp in imports_of(name, path)]
INTERNAL = [imp for imp in IMPORTS if imp.target == ROOT or imp.target.startswith(ROOT + ".")]


def top_package(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def package_of(module: str) -> str:
    return module if is_package(module) else module.rpartition(".")[0]


def test_every_module_belongs_to_a_layer():
    stray = [
        m
        for m in ALL_MODULES
        if m != ROOT and top_package(m) not in LAYER and m not in {f"{ROOT}.__main__"}
    ]
    assert not stray, f"modules outside the layers {sorted(LAYER)}: {stray}"


def test_every_internal_import_exists():
    """An import of a module that is not there (a stale path after a move) fails here, not only
    when the line that holds it runs."""
    missing = [
        f"{imp.importer}:{imp.line} imports {imp.target}"
        for imp in INTERNAL
        if imp.target not in ALL_MODULES
    ]
    assert not missing, "imports of modules that do not exist:\n" + "\n".join(missing)


@functools.cache
def _top_level_names(module: str) -> set[str] | None:
    """Names a module defines at its top level; None when it has a module ``__getattr__``
    (its names are computed) or star-imports."""
    tree = ast.parse(ALL_MODULES[module].read_text(encoding="utf-8"))
    names: set[str] = set()

    def collect(body):
        for node in body:
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                names.add(node.name)
            elif isinstance(node, ast.Assign):
                for t in node.targets:
                    for n in ast.walk(t):
                        if isinstance(n, ast.Name):
                            names.add(n.id)
            elif isinstance(node, ast.AnnAssign | ast.AugAssign) and isinstance(node.target, ast.Name):
                names.add(node.target.id)
            elif isinstance(node, ast.Import | ast.ImportFrom):
                for alias in node.names:
                    if alias.name == "*":
                        names.add("*")
                    names.add(alias.asname or alias.name.partition(".")[0])
            elif isinstance(node, ast.If | ast.Try | ast.With):
                for part in ("body", "orelse", "finalbody", "handlers"):
                    collect(getattr(node, part, []) or [])
            elif isinstance(node, ast.ExceptHandler):
                collect(node.body)

    collect(tree.body)
    if "__getattr__" in names or "*" in names:
        return None
    return names


def test_every_imported_name_exists():
    """``from module import name``: the module defines ``name`` (a renamed helper left behind
    fails here, not when the function that imports it first runs)."""
    missing = []
    for imp in INTERNAL:
        if imp.name is None or imp.target not in ALL_MODULES:
            continue
        names = _top_level_names(imp.target)
        if names is not None and imp.name not in names:
            missing.append(f"{imp.importer}:{imp.line} imports {imp.name} from {imp.target}")
    assert not missing, "names imported that their module does not define:\n" + "\n".join(missing)


def test_imports_point_down():
    upward = []
    for imp in INTERNAL:
        if imp.type_only or imp.importer in {ROOT, f"{ROOT}.__main__"}:
            continue
        src, dst = top_package(imp.importer), top_package(imp.target)
        if dst is None or src not in LAYER or dst not in LAYER:
            continue
        if LAYER[dst] > LAYER[src] or (LAYER[dst] == LAYER[src] and src != dst and LAYER[src] < 4):
            upward.append(f"{imp.importer}:{imp.line} imports {imp.target} ({src} -> {dst})")
    assert not upward, "imports that point up (or across a layer):\n" + "\n".join(upward)


def _edges() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {m: set() for m in ALL_MODULES}
    for imp in INTERNAL:
        if imp.type_only or imp.importer == ROOT or imp.target not in ALL_MODULES:
            continue
        if imp.target != imp.importer:
            graph[imp.importer].add(imp.target)
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    # Tarjan's strongly connected components, iteratively.
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = 0
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            node, it = work[-1]
            for nxt in it:
                if nxt not in index:
                    index[nxt] = low[nxt] = counter
                    counter += 1
                    stack.append(nxt)
                    on.add(nxt)
                    work.append((nxt, iter(sorted(graph[nxt]))))
                    break
                if nxt in on:
                    low[node] = min(low[node], index[nxt])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == node:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
    return out


def test_no_import_cycles():
    cycles = _cycles(_edges())
    assert not cycles, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in cycles)


def _owner(target: str, name: str | None) -> tuple[str, bool]:
    """The package that owns what is imported, and whether it is private."""
    if name is not None and name.startswith("_") and not name.startswith("__"):
        return package_of(target) if not is_package(target) else target, True
    parts = target.split(".")
    for i, part in enumerate(parts):
        if part.startswith("_") and not part.startswith("__"):
            return ".".join(parts[:i]), True
    return target, False


def test_no_private_imports_across_packages():
    bad = []
    for imp in INTERNAL:
        owner, private = _owner(imp.target, imp.name)
        if not private:
            continue
        home = package_of(imp.importer)
        if home == owner or home.startswith(owner + "."):
            continue
        what = f"{imp.target}.{imp.name}" if imp.name else imp.target
        bad.append(f"{imp.importer}:{imp.line} imports {what} (private to {owner})")
    assert not bad, "private names imported from another package:\n" + "\n".join(bad)


def _is_figure_module(name: str) -> bool:
    leaf = name.rpartition(".")[2]
    return "figure" in leaf or "plot" in leaf


def test_plotting_is_imported_only_where_a_figure_is_drawn():
    """A module that loads matplotlib when it is imported is a figure module (its name says so),
    and every module that imports one at its top is a figure module too: importing anything
    else never loads matplotlib."""
    eager_edges: dict[str, set[str]] = {m: set() for m in ALL_MODULES}
    loads = set()
    for imp in IMPORTS:
        if imp.deferred or imp.type_only:
            continue
        if imp.target.split(".")[0] in {"matplotlib", "mpl_toolkits"}:
            loads.add(imp.importer)
        elif imp.target in ALL_MODULES and imp.target != imp.importer:
            eager_edges[imp.importer].add(imp.target)
    changed = True
    while changed:  # everything that loads matplotlib at import time, directly or through others
        changed = False
        for module, targets in eager_edges.items():
            if module not in loads and targets & loads:
                loads.add(module)
                changed = True
    wrong = sorted(m for m in loads if not _is_figure_module(m))
    assert not wrong, "modules that load matplotlib when imported but draw no figure: " + ", ".join(wrong)


@pytest.mark.parametrize("name", sorted(ALL_MODULES))
def test_module_size(name):
    lines = ALL_MODULES[name].read_text(encoding="utf-8").count("\n")
    assert lines <= MAX_LINES, f"{name} has {lines} lines (about 700 is the limit: split it by idea)"


MAX_KERNEL_ARGUMENTS = 20


def _jitted_functions():
    for name, path in ALL_MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef) and any("jit" in ast.unparse(d) for d in node.decorator_list):
                yield name, node


def test_kernels_take_layout_structs_not_long_argument_lists():
    long = [
        f"{name}.{node.name}: {len(node.args.args) + len(node.args.kwonlyargs)} arguments"
        for name, node in _jitted_functions()
        if len(node.args.args) + len(node.args.kwonlyargs) > MAX_KERNEL_ARGUMENTS
    ]
    assert not long, "jitted functions with more than about 20 arguments (pass a layout struct):\n" + "\n".join(long)


def test_public_names_resolve_to_what_they_name():
    """``activecath.<name>`` for every name of ``__all__``: the modules are modules, the rest
    are the classes and functions of their modules (a lazy table that hands out a module for
    a function of the same name fails here)."""
    import importlib
    import types

    import activecath

    modules = {"ik", "workspace"}
    for name in activecath.__all__:
        value = getattr(activecath, name)
        if name in modules:
            assert isinstance(value, types.ModuleType), name
        else:
            assert not isinstance(value, types.ModuleType), f"activecath.{name} is a module"
            home = importlib.import_module(f"activecath.{activecath._EXPORTS[name]}")
            assert getattr(home, name) is value, name


def test_the_kernel_cache_follows_every_kernel_source():
    """numba checks a stored kernel against its own file only; activecath chooses the cache
    folder by a hash of the modules listed in ``design.cache_dirs.KERNEL_MODULES``. Those must
    be every module that defines a kernel and every module of ours they import at their top
    (constants and structs frozen into a kernel), and nothing else (a stale name)."""
    import re

    from activecath.design import cache_dirs

    kernel = {m for m, path in ALL_MODULES.items() if re.search(r"@(numba\.)?n?jit\b|\bnjit\(", path.read_text())}
    closure, todo = set(kernel), list(kernel)
    while todo:
        m = todo.pop()
        for imp in INTERNAL:
            if (imp.importer == m and not imp.deferred and not imp.type_only and imp.target in ALL_MODULES
                    and not is_package(imp.target) and imp.target not in closure):
                closure.add(imp.target)
                todo.append(imp.target)
    listed = {f"{ROOT}." + name.removesuffix(".py").replace("/", ".") for name in cache_dirs.KERNEL_MODULES}
    assert closure - listed == set(), "kernel sources missing from KERNEL_MODULES"
    assert listed - closure == set(), "KERNEL_MODULES names modules that are not kernel sources"
