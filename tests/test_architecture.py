"""The house: packages by layer, no import cycle, small files (docs/ARCHITECTURE.md).

Read from the sources with ast, imports inside functions included, so that a cycle cannot hide
behind a lazy import.
"""
import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = SRC / "dftc"
# each layer may import the layers before it, never one after it; the leaf utilities of BASE
# (text rendering, the limits and field checks, whole-file writes, read-only tables) serve all
LAYERS = ("robot", "components", "io", "engine", "analysis", "figures", "studies", "api", "cli")
BASE = {"dftc.io.textio", "dftc.io.schema", "dftc.io.atomic", "dftc.io.frozen", "dftc.io.machine", "dftc._cache"}
MAX_LINES = 400


def _modules() -> dict:
    out = {}
    for p in PACKAGE.rglob("*.py"):
        parts = list(p.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def _imports(mods: dict) -> dict:
    graph = {}
    for name, path in mods.items():
        targets = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith("dftc"):
                for a in node.names:
                    full = f"{node.module}.{a.name}"
                    targets.add(full if full in mods else node.module)
            elif isinstance(node, ast.Import):
                targets |= {a.name for a in node.names if a.name.startswith("dftc")}
            elif isinstance(node, ast.ImportFrom) and node.level:
                base = name.split(".")
                base = base[:len(base) - node.level + (path.name == "__init__.py")]
                module = ".".join(base + ([node.module] if node.module else []))
                for a in node.names:
                    full = f"{module}.{a.name}"
                    targets.add(full if full in mods else module)
        graph[name] = {t for t in targets if t in mods and t != name}
    return graph


def _layer(module: str) -> str | None:
    parts = module.split(".")
    name = parts[1] if len(parts) > 1 else None
    return name if name in LAYERS else "cli" if name and name.startswith("cli") else None


def test_no_module_imports_one_that_imports_it_back():
    graph = _imports(_modules())
    index, low, stack, on, cycles, counter = {}, {}, [], set(), [], [0]

    def visit(v):                                    # Tarjan's strongly connected components
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    assert not cycles, cycles


def test_a_layer_imports_only_the_layers_below_it():
    mods = _modules()
    graph = _imports(mods)
    wrong = []
    for a, targets in graph.items():
        for b in targets:
            if b in BASE:
                assert all(t in BASE for t in graph[b]), f"{b} is a leaf utility: it imports only others of them"
                continue
            la, lb = _layer(a), _layer(b)
            if la and lb and LAYERS.index(lb) > LAYERS.index(la):
                wrong.append(f"{a} -> {b}")
    assert not wrong, wrong
    assert {_layer(m) for m in mods} - {None} == set(LAYERS)


def test_no_source_file_is_over_the_limit():
    long = {str(p.relative_to(SRC)): n for p in PACKAGE.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not long, long
