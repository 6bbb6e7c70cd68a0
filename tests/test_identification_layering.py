"""No import circles inside identification (issue 21, "no circles"): the
pipeline (workflow.py) imports the validation and the report, and they import
the log-description helpers (identification/trials/describe.py), never the
pipeline back.

The walk reads the source (ast), so it sees every import: at module level and
inside functions (a function-level import that dodges a circle at import time
is still a circle in the design). An edge A -> B means A's source imports B;
`from P import name` is an edge to P.name where that is a module, else to P.
Imports of a parent package's __init__ (which Python runs for any submodule)
are not edges. No JAX is started and nothing is compiled.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Circles that another part of issue 21 removes (losses.py is split by idea there, and with it
# losses.__getattr__'s lazy import of FilterError for the old name identification.losses.FilterError).
# An entry no longer found is harmless; a circle not listed here fails.
KNOWN = {frozenset({"identification.losses", "identification.filter_error"})}


def modules(package):
    out = {}
    for path in sorted((ROOT / package).rglob("*.py")):
        name = ".".join(path.relative_to(ROOT).with_suffix("").parts)
        out[name.removesuffix(".__init__")] = path
    return out


def import_edges(package):
    """{module: {imported module of the same package: (line, 'top' | 'lazy')}}."""
    mods = modules(package)
    edges = {m: {} for m in mods}
    for m, path in mods.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        top = {id(node) for node in tree.body}
        base = m.split(".") if path.name == "__init__.py" else m.split(".")[:-1]
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    parent = base[: len(base) - node.level + 1] + ([node.module] if node.module else [])
                    mod = ".".join(parent)
                else:
                    mod = node.module
                targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in mods else mod for a in node.names]
            else:
                continue
            for t in targets:
                while t and t not in mods:
                    t = t.rpartition(".")[0]
                if t and t != m and not m.startswith(t + "."):
                    edges[m].setdefault(t, (node.lineno, "top" if id(node) in top else "lazy"))
    return edges


def circles(edges):
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(frozenset(comp))

    for v in edges:
        if v not in index:
            visit(v)
    return found


def describe(edges, comp):
    return "; ".join(f"{a}:{line} ({kind}) -> {b}" for a in sorted(comp)
                     for b, (line, kind) in edges[a].items() if b in comp)


def test_the_walk_finds_a_circle_and_a_lazy_edge():
    """The checker itself: a circle through a function-level import is found."""
    edges = {"p.a": {"p.b": (3, "top")}, "p.b": {"p.c": (5, "top")}, "p.c": {"p.a": (9, "lazy")}, "p.d": {}}
    assert circles(edges) == [frozenset({"p.a", "p.b", "p.c"})]
    assert "p.c:9 (lazy) -> p.a" in describe(edges, circles(edges)[0])
    real = import_edges("identification")
    assert real["identification.workflow"]["identification.validation"][1] == "top"
    assert "identification.filter_error" in real["identification.workflow"]


def test_identification_has_no_import_circle():
    edges = import_edges("identification")
    new = [c for c in circles(edges) if c not in KNOWN]
    assert not new, "import circles: " + " | ".join(describe(edges, c) for c in new)


@pytest.mark.parametrize("low", ["identification.validation", "identification.report",
                                 "identification.trials.describe", "identification.trials.importer",
                                 "identification.filter_error", "identification.noise"])
def test_nothing_below_the_pipeline_imports_it(low):
    """The modules the pipeline uses import none of identification.workflow, at any depth."""
    edges = import_edges("identification")
    seen, todo = set(), [low]
    while todo:
        m = todo.pop()
        for t in edges[m]:
            if t not in seen:
                seen.add(t)
                todo.append(t)
    assert "identification.workflow" not in seen, low


if __name__ == "__main__":      # python -m tests.test_identification_layering [PACKAGE ...]: print the circles
    import sys

    for package in sys.argv[1:] or ["identification"]:
        edges = import_edges(package)
        found = circles(edges)
        print(f"{package}: {len(found)} import circle(s)")
        for comp in found:
            print("  " + ("(known) " if comp in KNOWN else "") + describe(edges, comp))
