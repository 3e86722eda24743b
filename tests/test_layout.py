"""The package's one-way data flow and its function sizes, read from the source (no code is run).

Layers, in the order data flows: config -> em -> dynamics -> studies -> output -> cli. A module
may import its own layer and those before it; ``em`` never imports Drake. Two layers have a
finer order (:func:`_level`): in the config layer ``config`` (and the package ``__init__``)
comes before ``speed_profile`` and ``inputs``, which build on it; in dynamics the physics
modules (frames, vehicle, the levitation models, the plants) come before the LeafSystems of
``systems/``, which come before the diagram builders (``*builder*`` modules). Every import
counts, module-level and deferred (inside a function) alike, and the graph of all of them has
no cycle. No function or method is over :data:`MAX_LINES` lines (``def`` to its last line).
"""

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "maglev_drake"
LAYERS = ["config", "em", "dynamics", "studies", "output", "cli"]
MAX_LINES = 60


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


MODULE_NAMES = {_module_name(p) for p in MODULES}


def _resolve(name: str) -> str:
    """The package module an imported name lives in (``a.b.func`` -> ``a.b``)."""
    while name not in MODULE_NAMES and "." in name:
        name = name.rpartition(".")[0]
    return name


def _level(module: str) -> tuple[int, int]:
    """(layer, rank inside the layer) of a package module; imports may not go to a higher one."""
    layer, parts = _layer(module), module.split(".")
    rank = 0
    if layer == "config":
        rank = 0 if module in ("maglev_drake", "maglev_drake.config") else 1
    elif layer == "dynamics" and len(parts) > 2:
        rank = 1 if parts[2] == "systems" else 2 if "builder" in parts[-1] else 0
    return LAYERS.index(layer), rank


def _package_imports(path: Path):
    """(line, module) of every import of a package module by ``path``, itself left out."""
    own = _module_name(path)
    for line, name in _imports(path):
        if name.split(".")[0] == "maglev_drake" and (mod := _resolve(name)) != own:
            yield line, mod


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PKG)))
def test_imports_flow_one_way(path):
    own = _module_name(path)
    for line, mod in _package_imports(path):
        assert _level(mod) <= _level(own), (
            f"{path.relative_to(PKG)}:{line} imports {mod} (level {_level(mod)} comes after "
            f"{_level(own)} (layer, rank))")


def test_the_finer_order_is_seen():
    """The ranks inside a layer, and a deferred import up them (inside a function) is seen."""
    assert _level("maglev_drake") == _level("maglev_drake.config") \
        < _level("maglev_drake.speed_profile") == _level("maglev_drake.inputs")
    assert (_level("maglev_drake.dynamics.vehicle")
            < _level("maglev_drake.dynamics.systems.coil_current_system")
            < _level("maglev_drake.dynamics.builders")
            == _level("maglev_drake.dynamics.two_side_builder"))
    assert _level("maglev_drake.dynamics.builders") < _level("maglev_drake.studies.simulate")
    src = ("def build():\n    from maglev_drake.dynamics.builders import _vehicle_with_force\n"
           "    from ..speed_profile import SpeedProfile\n")
    mods = [_resolve(n) for _, n in _imports_in(src, "maglev_drake.dynamics")]
    assert mods[0] == "maglev_drake.dynamics.builders"
    assert _level(mods[0]) > _level("maglev_drake.dynamics.suspended_plant")
    assert "maglev_drake.speed_profile" in mods
    assert _level("maglev_drake.speed_profile") > _level("maglev_drake.config")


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


def test_an_import_cycle_is_seen():
    """The cycle finder itself, on the circle the report and its sections had."""
    graph = {"r": {"s", "c"}, "s": {"r"}, "c": set()}
    assert _cycle(graph) == ["r", "s", "r"]
    assert _cycle({"r": {"s", "c"}, "s": {"c"}, "c": set()}) is None


def _package_graph():
    """Every import inside the package (module-level and deferred): module -> set of modules."""
    return {_module_name(p): {mod for _, mod in _package_imports(p)} for p in MODULES}


def test_package_has_no_import_cycle():
    """No module imports, directly or through others, a module that imports it back."""
    graph = _package_graph()
    assert "maglev_drake.config" in graph["maglev_drake.speed_profile"]   # the graph is read
    assert "maglev_drake.output.claims" in graph["maglev_drake.output.report_coupled_sweep"]
    cycle = _cycle(graph)
    assert cycle is None, " -> ".join(cycle)


def _long_functions(source: str, limit: int = MAX_LINES):
    """(name, first line, lines) of every function or method of ``source`` over ``limit`` lines."""
    return [(node.name, node.lineno, node.end_lineno - node.lineno + 1)
            for node in ast.walk(ast.parse(source))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.lineno + 1 > limit]


def test_no_function_over_the_limit():
    long = [f"{p.relative_to(PKG)}:{line} {name} ({n} lines)" for p in MODULES
            for name, line, n in _long_functions(p.read_text())]
    assert not long, f"over {MAX_LINES} lines: " + "; ".join(long)


def test_a_long_function_is_seen():
    """The checker itself: a 61-line method (nested in a class) is seen, a 60-line one is not."""
    def source(n_body):
        return "class A:\n    def f(self):\n" + "        x = 1\n" * n_body + "\n"

    assert _long_functions(source(60)) == [("f", 2, 61)]
    assert _long_functions(source(59)) == []
