"""The package's import graph: acyclic, and layered runtime <- sim <- {ident, design, studies}.

Read from the sources (every ``import``, module-level or inside a function,
is an edge), so a function-local import cannot hide a cycle.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import hmgen

REPO = Path(__file__).resolve().parents[2]

# layer -> the layers it must never import
FORBIDDEN = {
    "runtime": {"sim", "ident", "design", "studies", "verify", "crosscheck", "bench", "fmi"},
    "verify": {"sim", "ident", "design", "studies"},
    "crosscheck": {"sim", "ident", "design", "studies"},
    "bench": {"sim", "ident", "design", "studies"},
    "sim": {"ident", "design", "studies"},
    "codegen": {"runtime", "sim", "ident", "design", "studies"},
    "derive": {"codegen", "runtime", "sim", "ident", "design", "studies"},
}


def _module_name(path: Path) -> str:
    rel = path.relative_to(REPO).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return "hmgen." + ".".join(parts)


def _imports(path: Path, name: str) -> set[str]:
    is_pkg = path.name == "__init__.py"
    package = name if is_pkg else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.add(mod)
            out |= {f"{mod}.{a.name}" for a in node.names}  # `from pkg import module`
    return {m for m in out if m.startswith("hmgen.")}


def graph() -> dict[str, set[str]]:
    files = [p for top in hmgen.SUBPACKAGES if (REPO / top).is_dir() for p in (REPO / top).rglob("*.py")
             if "__pycache__" not in p.parts]
    modules = {_module_name(p): p for p in files}
    g = {}
    for name, path in modules.items():
        # an import of pkg.mod names the module (or, failing that, the package that defines the name)
        edges = set()
        for m in _imports(path, name):
            while m and m not in modules:
                m = m.rpartition(".")[0]
            if m and m != name:
                edges.add(m)
        g[name] = edges
    return g


def _cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in g.get(v, ()):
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
                out.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


def _is_package_init_edge(a: str, b: str) -> bool:
    # a package's __init__ importing its own submodules (and those importing
    # the package's names) is how a package re-exports, not a layering cycle
    return a.startswith(b + ".") or b.startswith(a + ".")


def test_import_graph_has_no_cycles():
    g = {a: {b for b in bs if not _is_package_init_edge(a, b)} for a, bs in graph().items()}
    assert _cycles(g) == []


@pytest.mark.parametrize("layer", sorted(FORBIDDEN))
def test_layer_never_imports_the_layers_above_it(layer):
    bad = sorted((a, b) for a, bs in graph().items() if a.split(".")[1] == layer
                 for b in bs if b.split(".")[1] in FORBIDDEN[layer])
    assert bad == []


def test_cycle_finder_sees_a_cycle():
    # the check above can fail: a two-module loop is reported
    assert _cycles({"a": {"b"}, "b": {"a"}, "c": set()}) == [["a", "b"]]
