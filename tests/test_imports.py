"""The import graph of the derive package has no cycles.

The graph is read from the source with ``ast`` (every ``import`` and
``from … import`` anywhere in a module, function-level ones included: a lazy
import is still a dependency), so a cycle fails here even where Python would
tolerate it at run time.
"""
from __future__ import annotations

import ast
from pathlib import Path

import reference as ref

PKG = ref.REPO / "derive"


def modules() -> dict:
    """{dotted module name: path} of every .py file in derive/."""
    out = {}
    for p in PKG.rglob("*.py"):
        parts = list(p.relative_to(PKG.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def _resolve(name: str, mods: dict):
    """The module ``name`` names, or its longest prefix that is a module."""
    while name and name not in mods:
        name = name.rpartition(".")[0]
    return name or None


def imports_of(mod: str, path: Path, mods: dict) -> set:
    """The derive modules ``mod`` imports (``from pkg import name`` counts as
    pkg.name when that is a module, else as pkg)."""
    is_pkg = path.name == "__init__.py"
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name == "derive" or a.name.startswith("derive."):
                    out.add(_resolve(a.name, mods))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = mod.split(".") if is_pkg else mod.split(".")[:-1]
                base = base[:len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
                if not (target == "derive" or target.startswith("derive.")):
                    continue
            for a in node.names:
                sub = f"{target}.{a.name}"
                out.add(sub if sub in mods else _resolve(target, mods))
    out.discard(None)
    out.discard(mod)
    return out


def graph() -> dict:
    mods = modules()
    return {m: imports_of(m, p, mods) for m, p in mods.items()}


def find_cycle(g: dict):
    """One cycle as a list of modules (first == last), or None."""
    state = {}
    stack = []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for n in sorted(g.get(m, ())):
            if state.get(n) == 1:
                return stack[stack.index(n):] + [n]
            if n not in state:
                c = visit(n)
                if c:
                    return c
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(g):
        if m not in state:
            c = visit(m)
            if c:
                return c
    return None


def test_the_walker_sees_imports():
    """The graph is not empty by mistake: known edges are there."""
    g = graph()
    assert "derive.printers.base" in g["derive.printers.c"]
    assert "derive.loaders" in g["derive.pipeline"]          # `from . import loaders`
    assert "derive.ik.plan" in g["derive.pipeline"]          # a function-level import
    assert "derive.pipeline" in g["derive"]


def test_find_cycle_finds_a_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_no_import_cycles():
    cycle = find_cycle(graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_commands_are_not_imported_by_the_stages():
    """Data flows one way: nothing outside derive.commands imports a command
    (but ``python -m derive``, derive/__main__.py, which runs the command line)."""
    g = graph()
    bad = {m: sorted(n for n in deps if n.startswith("derive.commands"))
           for m, deps in g.items() if not m.startswith("derive.commands") and m != "derive.__main__"}
    bad = {m: d for m, d in bad.items() if d}
    assert not bad, bad
