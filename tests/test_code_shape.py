"""Facts about mwurl's code that anyone can check with Python's ast: imports flow one way (no cycle, counting
imports inside functions), no function outside the compiled kernels is longer than a screen, and no kernel takes
more than 10 parameters (a kernel takes the model and its log as a few typed containers, see kernels.py)."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "mwurl_cli"
MAX_LINES, MAX_KERNEL_PARAMETERS = 60, 10


def modules() -> dict[str, ast.Module]:
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        found[name] = ast.parse(path.read_text(encoding="utf-8"), str(path))
    return found


def imports(name: str, tree: ast.Module, known: set[str]) -> set[str]:
    """The package's modules that `name` imports anywhere in its file, in a function too."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                package = name.split(".")[: len(name.split(".")) - node.level + (name in PACKAGES)]
                base = ".".join([*package, base] if base else package)
            # `from package import module` imports that module; `from module import name` the module itself
            out |= {f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names}
    return {m for m in out if m in known and m != name}


PACKAGES = {"mwurl_cli", "mwurl_cli.methods"}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of the graph as a list of modules (first repeated at the end), or None."""
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt) :], nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def is_kernel(fn: ast.FunctionDef) -> bool:
    names = {ast.unparse(d.func if isinstance(d, ast.Call) else d) for d in fn.decorator_list}
    return bool(names & {"njit", "numba.njit", "jit"})


def functions():
    for name, tree in modules().items():
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                yield name, node


def test_the_cycle_finder_finds_a_cycle_and_passes_a_tree():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_no_import_cycle_in_the_package():
    trees = modules()
    graph = {name: imports(name, tree, set(trees)) for name, tree in trees.items()}
    assert graph["mwurl_cli.cli"], "the import graph was not read"
    assert find_cycle(graph) is None, " -> ".join(find_cycle(graph))


def test_no_function_outside_the_kernels_is_longer_than_a_screen():
    long = [
        f"{m}.{fn.name}: {fn.end_lineno - fn.lineno + 1} lines"
        for m, fn in functions()
        if not is_kernel(fn) and fn.end_lineno - fn.lineno + 1 > MAX_LINES
    ]
    assert not long, long


def test_no_kernel_takes_more_than_ten_parameters():
    kernels = [(m, fn) for m, fn in functions() if is_kernel(fn)]
    assert len(kernels) > 10, "the kernels were not found"
    wide = [f"{m}.{fn.name}: {len(fn.args.args)}" for m, fn in kernels if len(fn.args.args) > MAX_KERNEL_PARAMETERS]
    assert not wide, wide


#: The package's layers, top first: a module imports only from its own folder and from layers below its own (imports
#: run one way: the command line and the face, then the run, the analysis and the folder, the config, the methods,
#: the model, and the base). figures is fed plain data from above and imports only the model and the base.
LAYERS = (
    ("top", ("mwurl_cli.cli", "mwurl_cli.__main__", "mwurl_cli.gym")),
    ("face", ("mwurl_cli.face",)),
    ("run", ("mwurl_cli.run",)),
    ("analysis", ("mwurl_cli.analysis",)),
    ("folder", ("mwurl_cli.folder",)),
    ("config", ("mwurl_cli.config",)),
    ("methods", ("mwurl_cli.methods",)),
    ("figures", ("mwurl_cli.figures",)),
    ("model", ("mwurl_cli.model",)),
    (
        "base",
        (
            "mwurl_cli",
            "mwurl_cli.params",
            "mwurl_cli.errors",
            "mwurl_cli.signals",
            "mwurl_cli.files",
            "mwurl_cli.trace",
        ),
    ),
)
#: Layers that sit beside each other rather than above: neither imports the other.
BESIDE = {("methods", "figures")}


def layer_of(module: str) -> tuple[int, str]:
    for rank, (name, prefixes) in enumerate(LAYERS):
        if any(module == p or (module.startswith(p + ".") and p != "mwurl_cli") for p in prefixes):
            return rank, name
    raise AssertionError(f"{module} is in no layer of tests/test_code_shape.py")


def against_the_grain(graph: dict[str, set[str]]) -> list[str]:
    wrong = []
    for module, targets in graph.items():
        rank, name = layer_of(module)
        for target in targets:
            their_rank, theirs = layer_of(target)
            if theirs == name:
                continue
            if their_rank <= rank or (name, theirs) in BESIDE or (theirs == "figures" and rank > 1):
                wrong.append(f"{module} ({name}) -> {target} ({theirs})")
    return sorted(wrong)


def test_the_layer_rule_finds_an_arrow_against_the_grain():
    assert against_the_grain({"mwurl_cli.folder.rows": {"mwurl_cli.run.runner"}})
    assert against_the_grain({"mwurl_cli.analysis.compare": {"mwurl_cli.figures.learning"}})
    assert not against_the_grain({"mwurl_cli.run.runner": {"mwurl_cli.folder.results", "mwurl_cli.model.mdp"}})


def test_imports_run_one_way_through_the_layers():
    trees = modules()
    graph = {name: imports(name, tree, set(trees)) for name, tree in trees.items()}
    assert not against_the_grain(graph), "\n".join(against_the_grain(graph))
