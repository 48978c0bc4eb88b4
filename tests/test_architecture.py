"""The layers of the package: every module imports only from its own layer or the ones below,
and no import circle exists inside analog/ (module-level and in-function imports alike)."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "analog"
#: lowest first; a module may import from its own layer and any layer before it
LAYERS = ("model", "circuit", "backends", "results", "analysis", "scenes", "studies", "cli")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in PACKAGE.rglob("*.py")}


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The analog modules a module imports by name (absolute or relative, anywhere in it)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.split(".")[0] == "analog"}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1] + ([base] if base else []))
            if base.split(".")[0] != "analog":
                continue
            for a in node.names:
                sub = f"{base}.{a.name}"
                out.add(sub if sub in known else base)
    return {m for m in out if m in known and m != name}


def _layer(module: str) -> int:
    parts = module.split(".")
    if len(parts) < 2:
        return -1  # analog/__init__: the version only
    return LAYERS.index(parts[1])


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    return {name: _imports(name, path, set(mods)) for name, path in mods.items()}


def test_every_module_sits_in_a_layer():
    stray = [m for m in _modules() if m != "analog" and m.split(".")[1] not in LAYERS]
    assert stray == [], f"modules outside the layer folders: {stray}"


def test_no_module_imports_from_a_layer_above_it():
    bad = [
        f"{m} ({LAYERS[_layer(m)]}) imports {d} ({LAYERS[_layer(d)]})"
        for m, deps in _graph().items()
        for d in deps
        if _layer(m) >= 0 and _layer(d) > _layer(m)
    ]
    assert bad == [], "\n".join(bad)


def test_no_import_circles():
    graph = _graph()
    index, low, stack, on_stack, cycles = {}, {}, [], set(), []

    def visit(v):  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert cycles == [], f"import circles: {cycles}"


def test_the_graph_check_can_fail():
    # the checker sees a real edge: the writer imports the circuit layer
    assert "analog.circuit.circuit" in _graph()["analog.backends.spice.netlist"]


#: how earlier versions cited notes that live outside the repository
OUTSIDE = ("MODEL" + "-NOTES", "../" + "shared/")


@pytest.mark.parametrize("folder", ["analog", "tests", "compare", "docs", "scripts"])
def test_nothing_cites_files_outside_the_repository(folder):
    bad = []
    for p in (ROOT / folder).rglob("*"):
        if p.is_file() and p.suffix in (".py", ".md", ".toml", ".sh", ".txt"):
            text = p.read_text(errors="replace")
            if p.name != "test_architecture.py" and any(ref in text for ref in OUTSIDE):
                bad.append(str(p.relative_to(ROOT)))
    assert bad == [], f"these cite files outside the repository: {bad}"


def test_no_module_imports_another_modules_private_names():
    found = []
    for name, path in _modules().items():
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("analog"):
                found += [
                    f"{name}: {node.module}.{a.name}"
                    for a in node.names
                    if a.name.startswith("_") and not a.name.startswith("__")
                ]
    assert not found, "\n".join(found)
