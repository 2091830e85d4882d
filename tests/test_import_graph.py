"""The first-party packages import each other without cycles.

The graph is read from the source with :mod:`ast`, so it holds every import a module can run: those at the
top, those inside functions and those under ``if TYPE_CHECKING:``. A function-level import or a
``TYPE_CHECKING`` block that closes a cycle hides it from the interpreter, not from a reader: the modules of a
cycle can only be understood, tested and changed together.

An edge ``a -> b`` means that ``a``'s source names ``b`` in an import statement: relative imports are resolved
against ``a``'s package, and ``from pkg import name`` leads to the submodule ``pkg.name`` where there is one,
otherwise to ``pkg``. Parent packages that Python runs on the way to a submodule (``import a.b`` runs
``a/__init__.py``) are not edges: each package's ``__init__`` is a module of its own, with its own imports.
Imports that resolve to no module of the scanned packages (the standard library, third-party packages) are
left out, and so are imports by name at run time (``importlib.import_module``).

Run as a script to print the layers of ``panda_precision_bench`` (and ``baselines``), lowest first:
``python tests/test_import_graph.py``.
"""

from __future__ import annotations

import ast
import sys
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("panda_precision_bench", "baselines")


@dataclass(frozen=True)
class Edge:
    """One import: ``source`` imports ``target`` at ``line`` of ``source``'s file."""

    source: str
    target: str
    line: int


def module_files(root: Path, packages: Iterable[str]) -> dict[str, Path]:
    """Every module of ``packages`` (folders under ``root``) by dotted name; a package is its ``__init__.py``."""
    modules = {}
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            parts = path.relative_to(root).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            modules[".".join(parts)] = path
    return modules


def _known_prefix(name: str, modules: dict[str, Path]) -> str | None:
    """The longest dotted prefix of ``name`` that is a scanned module (``a.b.C`` -> ``a.b``), or ``None``."""
    parts = name.split(".")
    for end in range(len(parts), 0, -1):
        candidate = ".".join(parts[:end])
        if candidate in modules:
            return candidate
    return None


def _base_of(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    """The absolute module a ``from ... import`` reads from, relative levels resolved against ``module``."""
    if node.level == 0:
        return node.module or ""
    package = module.split(".") if is_package else module.split(".")[:-1]
    anchor = package[: len(package) - (node.level - 1)]
    return ".".join([*anchor, *([node.module] if node.module else [])])


def import_edges(modules: dict[str, Path]) -> list[Edge]:
    """Every import of one scanned module by another, wherever in the module it stands (see the module's
    docstring for how a name is resolved)."""
    edges = []
    for module, path in modules.items():
        is_package = path.name == "__init__.py"
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
            targets: list[str | None] = []
            if isinstance(node, ast.Import):
                targets = [_known_prefix(alias.name, modules) for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _base_of(node, module, is_package)
                for alias in node.names:
                    submodule = f"{base}.{alias.name}"
                    targets.append(submodule if submodule in modules else _known_prefix(base, modules))
            edges.extend(
                Edge(module, target, node.lineno) for target in targets if target is not None and target != module
            )
    return edges


def graph_of(edges: Iterable[Edge], modules: Iterable[str]) -> dict[str, set[str]]:
    """The modules each module imports, for every module (those that import none map to an empty set)."""
    graph: dict[str, set[str]] = {module: set() for module in modules}
    for edge in edges:
        graph[edge.source].add(edge.target)
    return graph


def strongly_connected_components(graph: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's strongly connected components of ``graph``, each sorted, dependencies before dependents.
    Iterative, so that a long import chain cannot exceed Python's recursion limit."""
    index: dict[str, int] = {}
    lowlink: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    components: list[list[str]] = []
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = lowlink[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, successors = work[-1]
            for successor in successors:
                if successor not in index:
                    index[successor] = lowlink[successor] = len(index)
                    stack.append(successor)
                    on_stack.add(successor)
                    work.append((successor, iter(sorted(graph[successor]))))
                    break
                if successor in on_stack:
                    lowlink[node] = min(lowlink[node], index[successor])
            else:
                work.pop()
                if work:
                    parent = work[-1][0]
                    lowlink[parent] = min(lowlink[parent], lowlink[node])
                if lowlink[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    components.append(sorted(component))
    return components


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The modules of each import cycle: every strongly connected component of more than one module."""
    return [component for component in strongly_connected_components(graph) if len(component) > 1]


def one_cycle(graph: dict[str, set[str]], component: list[str]) -> list[str]:
    """A shortest closed import path through the first module of ``component`` (a cycle from
    :func:`cycles`): ``[a, b, ..., a]``."""
    start, members = component[0], set(component)
    paths = {start: [start]}
    frontier = [start]
    while frontier:
        following = []
        for node in frontier:
            for successor in sorted(graph[node] & members):
                if successor == start:
                    return [*paths[node], start]
                if successor not in paths:
                    paths[successor] = [*paths[node], successor]
                    following.append(successor)
        frontier = following
    raise ValueError(f"{component} is not a cycle of the graph")


def describe_cycles(root: Path, packages: Iterable[str]) -> list[str]:
    """One message per import cycle among ``packages`` (folders under ``root``): its modules, one closed path
    through them and the line of each import on that path. Empty when there is none."""
    modules = module_files(root, packages)
    edges = import_edges(modules)
    graph = graph_of(edges, modules)
    lines: dict[tuple[str, str], int] = {}
    for edge in edges:  # the first line that imports each pair
        lines[edge.source, edge.target] = min(edge.line, lines.get((edge.source, edge.target), edge.line))
    messages = []
    for component in cycles(graph):
        path = one_cycle(graph, component)
        pairs = zip(path, path[1:], strict=False)
        steps = ", ".join(f"{a} -> {b} ({modules[a].relative_to(root)}:{lines[a, b]})" for a, b in pairs)
        messages.append(f"import cycle of {len(component)} modules: {', '.join(component)}; for example {steps}")
    return messages


def layers(graph: dict[str, set[str]]) -> list[list[str]]:
    """The modules of an acyclic ``graph`` by floor: floor 0 imports no scanned module, floor ``n`` imports
    only modules of lower floors and at least one of floor ``n - 1``."""
    floor: dict[str, int] = {}
    for (module,) in strongly_connected_components(graph):  # dependencies come first: their floors are known
        floor[module] = 1 + max((floor[target] for target in graph[module]), default=-1)
    top = max(floor.values(), default=-1)
    return [sorted(module for module, level in floor.items() if level == n) for n in range(top + 1)]


def test_the_first_party_packages_have_no_import_cycle():
    problems = describe_cycles(ROOT, PACKAGES)
    assert not problems, "\n".join(problems)


def test_the_checker_finds_a_cycle_hidden_in_a_function_and_under_type_checking(tmp_path: Path):
    # two modules that import each other, as a package that runs would: one import inside a function, the
    # other under TYPE_CHECKING and relative, resolved to the submodule it names
    package = tmp_path / "pkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "a.py").write_text("def f():\n    from pkg.b import g\n    return g\n")
    (package / "b.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from . import a\ndef g(): ...\n"
    )
    (package / "c.py").write_text("import pkg.a\nfrom pkg import b\n")  # imports both, in no cycle
    (problem,) = describe_cycles(tmp_path, ["pkg"])
    assert problem.startswith("import cycle of 2 modules: pkg.a, pkg.b;")
    assert "pkg.a -> pkg.b (pkg/a.py:2), pkg.b -> pkg.a (pkg/b.py:3)" in problem
    (package / "b.py").write_text("def g(): ...\n")
    assert describe_cycles(tmp_path, ["pkg"]) == []
    graph = graph_of(import_edges(module_files(tmp_path, ["pkg"])), module_files(tmp_path, ["pkg"]))
    assert layers(graph) == [["pkg", "pkg.b"], ["pkg.a"], ["pkg.c"]]


#: The layers of ``baselines``, lowest first: a module's layer is its folder (``baselines/agent/`` ...;
#: :mod:`baselines`' docstring says what each holds). A module imports from its own layer, the layers below it
#: and the shared modules only: the agent knows nothing of run directories, specs or the leaderboard, and the
#: library nothing of the command line.
BASELINES_LAYERS = ("agent", "experiments", "commands")
#: What every layer may import: the package itself (its dependency check, the table of moved modules) and errors.
SHARED = {"baselines", "baselines.errors"}
#: Every other module outside the layer folders is an alias of a moved module at its old path: above every layer,
#: since no module of a layer may import one.
ALIAS = "alias"


def layer_of(module: str) -> str:
    """``module``'s layer: its folder under ``baselines/``, ``"shared"``, or :data:`ALIAS`."""
    if module in SHARED:
        return "shared"
    folder = module.split(".")[1]
    return folder if folder in BASELINES_LAYERS else ALIAS


def test_the_baselines_layers_point_one_way():
    modules = module_files(ROOT, ["baselines"])
    rank = {layer: n for n, layer in enumerate(["shared", *BASELINES_LAYERS, ALIAS])}
    upward = [
        f"{edge.source} ({layer_of(edge.source)}) imports {edge.target} ({layer_of(edge.target)}) at {edge.line}"
        for edge in import_edges(modules)
        if rank[layer_of(edge.target)] > rank[layer_of(edge.source)]
    ]
    assert not upward, "\n".join(upward)


def test_a_module_outside_the_layer_folders_is_shared_or_a_thin_alias():
    # an alias holds no code of its own: a docstring, imports, and what makes it the moved module (or runs it)
    aliases = [module for module in module_files(ROOT, ["baselines"]) if layer_of(module) == ALIAS]
    assert aliases, "the old paths of moved modules are aliases"
    for module in aliases:
        path = module_files(ROOT, ["baselines"])[module]
        body = ast.parse(path.read_text(encoding="utf-8")).body
        assert ast.get_docstring(ast.Module(body, [])), f"{path}: say in a docstring why the alias exists"
        kinds = {type(node).__name__ for node in body[1:]}
        assert kinds <= {"Import", "ImportFrom", "Assign", "If", "Expr"}, f"{path} holds code: move it to a layer"
        assert len(body) <= 6, f"{path} is more than an alias"


#: The most lines a module of ``baselines`` may have: a longer one holds more than one idea; split it.
MAX_MODULE_LINES = 400


def test_no_module_of_the_baselines_is_over_the_line_limit():
    lengths = {
        path: len(path.read_text(encoding="utf-8").splitlines()) for path in (ROOT / "baselines").rglob("*.py")
    }
    long = [f"{path.relative_to(ROOT)}: {n} lines" for path, n in sorted(lengths.items()) if n > MAX_MODULE_LINES]
    assert not long, f"over {MAX_MODULE_LINES} lines: {', '.join(long)}"


if __name__ == "__main__":
    for package in PACKAGES:
        found = module_files(ROOT, [package])
        package_graph = graph_of(import_edges(found), found)
        if problems := describe_cycles(ROOT, [package]):
            sys.exit("\n".join(problems))
        print(f"{package}, lowest floor first:")
        for level, members in enumerate(layers(package_graph)):
            print(f"  {level}: {', '.join(members)}")
    by_layer: dict[str, list[str]] = {}
    for module in module_files(ROOT, ["baselines"]):
        by_layer.setdefault(layer_of(module), []).append(module.removeprefix("baselines."))
    for layer in ["shared", *BASELINES_LAYERS, ALIAS]:
        print(f"baselines {layer}: {', '.join(sorted(by_layer.get(layer, [])))}")
