"""The package's one-way data flow, read from the imports of every module (no code is run).

Layers, in the order data flows: config -> em -> dynamics -> studies -> output -> cli. A module
may import its own layer and those before it; ``em`` never imports Drake.
"""

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "maglev_drake"
LAYERS = ["config", "em", "dynamics", "studies", "output", "cli"]


def _layer(module: str) -> str:
    """Layer of a dotted module name inside the package ('__init__' is the top: config's)."""
    parts = module.split(".")
    if parts[0] != "maglev_drake":
        raise ValueError(module)
    head = parts[1] if len(parts) > 1 else "config"
    return head if head in LAYERS else "config"


def _module_name(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path):
    """Absolute names of every module imported by ``path`` (relative imports resolved)."""
    mod = _module_name(path)
    package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    yield from _imports_in(path.read_text(), package)


def _imports_in(source: str, package: str):
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield node.lineno, a.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module
            yield node.lineno, name
            for a in node.names:  # `from pkg import submodule`
                yield node.lineno, f"{name}.{a.name}"


MODULES = sorted(PKG.rglob("*.py"))


def test_every_module_is_in_a_layer():
    assert len(MODULES) > 20
    for path in MODULES:
        assert _layer(_module_name(path)) in LAYERS


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PKG)))
def test_imports_flow_one_way(path):
    own = LAYERS.index(_layer(_module_name(path)))
    for line, name in _imports(path):
        if name.split(".")[0] != "maglev_drake" or name == "maglev_drake.__version__":
            continue
        other = _layer(name)
        assert LAYERS.index(other) <= own, (
            f"{path.relative_to(PKG)}:{line} imports {name} ({other} comes after "
            f"{_layer(_module_name(path))})")


@pytest.mark.parametrize("path", sorted((PKG / "em").rglob("*.py")),
                         ids=lambda p: str(p.relative_to(PKG)))
def test_em_never_imports_drake(path):
    for line, name in _imports(path):
        assert name.split(".")[0] != "pydrake", f"{path.relative_to(PKG)}:{line} imports {name}"


def test_a_violation_is_seen():
    """The checker itself: a study importing an output module, absolutely or relatively."""
    src = "from maglev_drake.output.plots_sweep import plot_sweep\nfrom ..output import report\n"
    names = [n for _, n in _imports_in(src, "maglev_drake.studies")]
    assert "maglev_drake.output.plots_sweep" in names
    assert "maglev_drake.output.report" in names
    assert all(LAYERS.index(_layer(n)) > LAYERS.index("studies") for n in names)


def _output_graph():
    """Sibling imports inside ``output/`` (module-level and deferred alike): name -> set of names."""
    graph = {}
    for path in sorted((PKG / "output").glob("*.py")):
        mod = _module_name(path)
        graph[mod] = {n for _, n in _imports(path)
                      if n.startswith("maglev_drake.output.") and n != mod}
    for mod in graph:   # `from maglev_drake.output.report import x` names x too: keep modules
        graph[mod] = {n if n in graph else n.rpartition(".")[0] for n in graph[mod]} & set(graph)
    return graph


def _cycle(graph):
    """One import cycle of ``graph`` as a list of names, or None (depth-first search)."""
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        state[node] = "done"
        stack.pop()
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_output_has_no_import_cycle():
    """The report and its sections share :mod:`maglev_drake.output.claims`; none imports back."""
    graph = _output_graph()
    assert "maglev_drake.output.claims" in graph["maglev_drake.output.report_coupled_sweep"]
    assert _cycle(graph) is None, " -> ".join(_cycle(graph))


def test_an_import_cycle_is_seen():
    """The cycle finder itself, on the circle the report and its sections had."""
    graph = {"r": {"s", "c"}, "s": {"r"}, "c": set()}
    assert _cycle(graph) == ["r", "s", "r"]
    assert _cycle({"r": {"s", "c"}, "s": {"c"}, "c": set()}) is None
