"""The structure stays simple by measure: no file in orchestrator/ over 350 lines, no function over 80 lines
(apart from the compiled loop kernel drivers._loop), no import cycle among the orchestrator/ and fmus/ modules.
Read with ast, nothing is imported."""

import ast

import pytest

from conftest import REPO

MAX_FILE_LINES = 350
MAX_FUNCTION_LINES = 80
EXEMPT_FUNCTIONS = {("orchestrator.drivers", "_loop")}  # the compiled loop kernel: one numba function
PACKAGES = ("orchestrator", "fmus")


def modules(root=REPO):
    """dotted module name -> path of every module in the packages."""
    found = {}
    for package in PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            parts = path.relative_to(root).with_suffix("").parts
            found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return found


def imported_modules(name, path, known):
    """The package modules `name` imports (absolute and relative, at any depth of the file)."""
    is_package = path.name == "__init__.py"
    package = name if is_package else name.rpartition(".")[0]
    targets = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            targets.add(base)
            targets.update(f"{base}.{alias.name}" for alias in node.names)  # `from pkg import module`
    return {t for t in targets if t in known and t != name}


def import_graph(root=REPO):
    """module -> the package modules it imports."""
    known = modules(root)
    return {name: imported_modules(name, path, known) for name, path in known.items()}


def package_graph(root=REPO):
    """top-level package -> the other top-level packages its modules import."""
    graph = {}
    for name, targets in import_graph(root).items():
        top = name.split(".")[0]
        graph.setdefault(top, set()).update(t.split(".")[0] for t in targets if t.split(".")[0] != top)
    return graph


def import_cycles(root=REPO, graph=None):
    """Every strongly connected group of more than one module in the import graph (Tarjan)."""
    graph = import_graph(root) if graph is None else graph
    index, low, stack, on_stack, cycles = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v), on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                cycles.append(sorted(group))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return cycles


def long_files():
    return {str(p.relative_to(REPO)): n for p in (REPO / "orchestrator").rglob("*.py")
            if (n := len(p.read_text().splitlines())) > MAX_FILE_LINES}


def long_functions():
    found = {}
    for name, path in modules().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and (name, node.name) not in EXEMPT_FUNCTIONS:
                first = min([node.lineno] + [d.lineno for d in node.decorator_list])
                if (n := node.end_lineno - first + 1) > MAX_FUNCTION_LINES:
                    found[f"{name}.{node.name}"] = n
    return found


def test_the_checks_see_the_whole_tree():
    """The walkers find the modules and edges they must: a check that finds nothing proves nothing."""
    known = modules()
    assert {"orchestrator.cli", "orchestrator.drivers", "orchestrator.benchmark.criteria", "fmus.build"} <= set(known)
    assert "orchestrator.master" in imported_modules("orchestrator.runner", known["orchestrator.runner"], known)
    assert any(n > MAX_FUNCTION_LINES for n in _lengths_of("orchestrator.drivers", "_loop"))  # the exempt kernel


def _lengths_of(module, function):
    tree = ast.parse(modules()[module].read_text())
    return [n.end_lineno - n.lineno + 1 for n in ast.walk(tree) if isinstance(n, ast.FunctionDef) and n.name == function]


def test_the_cycle_finder_finds_a_cycle(tmp_path):
    """An oracle for the finder itself: two modules importing each other form one cycle."""
    package = tmp_path / "orchestrator"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "a.py").write_text("from . import b\n")
    (package / "b.py").write_text("from orchestrator.a import thing\n")
    (package / "c.py").write_text("import fmus\n")
    (tmp_path / "fmus").mkdir()
    assert import_cycles(tmp_path) == [["orchestrator.a", "orchestrator.b"]]
    (tmp_path / "fmus" / "__init__.py").write_text("from orchestrator import c\n")
    assert import_cycles(graph=package_graph(tmp_path)) == [["fmus", "orchestrator"]]


def test_no_file_in_orchestrator_is_over_350_lines():
    assert long_files() == {}


def test_no_function_is_over_80_lines():
    assert long_functions() == {}


def test_no_import_cycle():
    assert import_cycles() == []


def test_fmus_and_orchestrator_do_not_import_each_other():
    assert import_cycles(graph=package_graph()) == []
