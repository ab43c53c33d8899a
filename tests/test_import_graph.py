"""hmmgait's modules import each other without a cycle and only downwards.

Every import counts, at module level or inside a function: a function-level
import is still a dependency (it runs on the first call) and a cycle through
one is still a cycle.  The layers are the README layout's:

    errors, util  <  graph  <  classify, decode, synth, vision  <  path  <  report
      <  run  <  evaluation  <  sweep, bench  <  commands  <  cli

A module may import its own package and packages of a lower layer, never one of
the same layer (classify and decode are peers; vision and report do not import
synth) or above.  Nothing under hmmgait/ imports ``paper_repro``,
``experiments`` or ``benchmarks`` (they stand above the package), and no module
imports a private name (``_x``) of a command module.

Check: ``python3 -m pytest -q tests/test_import_graph.py``.
"""
from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

import hmmgait

ROOT = Path(hmmgait.__file__).resolve().parent

#: layer of each top-level subpackage / module of hmmgait (README layout)
LAYERS = {
    "errors": 0, "util": 0,
    "graph": 1,
    "classify": 2, "decode": 2, "synth": 2, "vision": 2,
    "path": 3,
    "report": 4,
    "run": 5,
    "evaluation": 6,
    "sweep": 7, "bench": 7,
    "commands": 8,
    "cli": 9, "__main__": 10,
}
#: lower packages a package must still not import (the front end and the reports
#: work on any footage, not only on the synthetic benchmark)
FORBIDDEN = {("vision", "synth"), ("report", "synth")}
#: packages outside hmmgait that stand above it and must never be imported by it
ABOVE = ("paper_repro", "experiments", "benchmarks")


def _modules(root: Path = ROOT) -> dict[str, Path]:
    """``{dotted name: file}`` of every module of the package at ``root``."""
    out = {}
    for f in root.rglob("*.py"):
        parts = list(f.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


@functools.lru_cache(maxsize=None)
def _parse(text: str) -> ast.AST:
    """The syntax tree of a source text (parsed once per text: the checks below
    walk the same files several times)."""
    return ast.parse(text)


def _import_nodes(name: str, path: Path, modules):
    """``(imported module, imported names)`` for every import statement anywhere in
    the file (module level, functions, classes, ``if`` blocks)."""
    tree = _parse(path.read_text(encoding="utf-8"))
    is_pkg = path.name == "__init__.py"
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, ()
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                pkg = name.split(".")
                pkg = pkg if is_pkg else pkg[:-1]
                pkg = pkg[:len(pkg) - node.level + 1]
                base = ".".join(pkg + ([base] if base else []))
            for a in node.names:
                full = f"{base}.{a.name}"
                yield (full, ()) if full in modules else (base, (a.name,))
        elif (isinstance(node, ast.Call) and node.args
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)
              and ((isinstance(node.func, ast.Attribute) and node.func.attr == "import_module")
                   or (isinstance(node.func, ast.Name) and node.func.id in ("import_module",
                                                                             "__import__")))):
            yield node.args[0].value, ()


def _imports(name: str, path: Path, modules) -> set[str]:
    """Modules of this package that ``name`` imports anywhere in its file."""
    found = {m for m, _ in _import_nodes(name, path, modules)}
    return {m for m in found if m in modules and m != name}


def _graph(root: Path = ROOT):
    modules = _modules(root)
    return {m: _imports(m, p, modules) for m, p in modules.items()}


def _cycle(graph):
    """One import cycle as a list of modules, or None (iterative DFS)."""
    state: dict[str, int] = {}
    for start in sorted(graph):
        if state.get(start):
            continue
        stack = [(start, iter(sorted(graph[start])))]
        path = [start]
        state[start] = 1
        while stack:
            node, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                state[node] = 2
                stack.pop()
                path.pop()
            elif state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            elif not state.get(nxt):
                state[nxt] = 1
                stack.append((nxt, iter(sorted(graph[nxt]))))
                path.append(nxt)
    return None


def _layer(module: str):
    """``(package, layer)`` of a hmmgait module; None for the package itself."""
    parts = module.split(".")
    if len(parts) == 1:
        return None
    return parts[1], LAYERS[parts[1]]


def _upward(graph):
    """``(importer, imported)`` pairs that do not point to a lower layer."""
    bad = []
    for mod, deps in graph.items():
        me = _layer(mod)
        for d in deps:
            them = _layer(d)
            if me is None or them is None or me[0] == them[0]:
                continue
            if them[1] >= me[1] or (me[0], them[0]) in FORBIDDEN:
                bad.append((mod, d))
    return sorted(bad)


def test_cycle_finder_finds_a_planted_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_function_level_imports_count(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("def f():\n    from hmmgait.graph import states\n"
                 "    import importlib\n    importlib.import_module('hmmgait.run')\n")
    got = _imports("hmmgait.x.m", f, {"hmmgait.graph.states": 0, "hmmgait.run": 0})
    assert got == {"hmmgait.graph.states", "hmmgait.run"}


def test_upward_finder_finds_a_planted_upward_import():
    assert _upward({"hmmgait.run.a": {"hmmgait.evaluation.b", "hmmgait.graph.c"},
                    "hmmgait.vision.a": {"hmmgait.synth.b"},
                    "hmmgait.report.a": {"hmmgait.synth.b", "hmmgait.path.c"},
                    "hmmgait.run.c": {"hmmgait.run.a"}}) == [
        ("hmmgait.report.a", "hmmgait.synth.b"), ("hmmgait.run.a", "hmmgait.evaluation.b"),
        ("hmmgait.vision.a", "hmmgait.synth.b")]


def _fake_package(base: Path, files: dict) -> Path:
    """A package ``hmmgait`` under ``base`` with the given ``{relative path: source}``."""
    root = base / "hmmgait"
    for rel, text in {"__init__.py": "", **files}.items():
        f = root / rel
        f.parent.mkdir(parents=True, exist_ok=True)
        if not (f.parent / "__init__.py").exists() and f.parent != root:
            (f.parent / "__init__.py").write_text("")
        f.write_text(text)
    return root


def test_the_checker_fails_on_a_fake_package_with_a_function_level_cycle(tmp_path):
    # run/a imports graph/b at module level (down: allowed); graph/b imports
    # run/a back inside a function, by a relative import: a cycle and an upward
    # import that a module-level-only walk would not see
    root = _fake_package(tmp_path, {
        "run/a.py": "from hmmgait.graph import b\n",
        "graph/b.py": "def f():\n    from ..run.a import x\n    return x\n",
        "vision/c.py": "import hmmgait.synth.d\n",
        "synth/d.py": "X = 1\n",
        "path/e.py": "from hmmgait.graph import b as _b\n",
    })
    graph = _graph(root)
    assert set(graph) >= {"hmmgait.run.a", "hmmgait.graph.b", "hmmgait.vision.c"}
    assert _cycle(graph) == ["hmmgait.graph.b", "hmmgait.run.a", "hmmgait.graph.b"]
    assert _upward(graph) == [("hmmgait.graph.b", "hmmgait.run.a"),
                              ("hmmgait.vision.c", "hmmgait.synth.d")]
    # the same package without the function-level import is clean
    (root / "graph" / "b.py").write_text("def f():\n    return 1\n")
    (root / "vision" / "c.py").write_text("")
    graph = _graph(root)
    assert _cycle(graph) is None and _upward(graph) == []


def test_every_package_has_a_layer():
    missing = {_layer(m) for m in _modules() if m.count(".") and m.split(".")[1] not in LAYERS}
    assert not missing


def test_no_import_cycle():
    graph = _graph()
    assert len(graph) > 40                         # the walk really saw the package
    cycle = _cycle(graph)
    assert cycle is None, " → ".join(cycle)


def test_layers_only_point_down():
    bad = _upward(_graph())
    assert not bad, "\n".join(f"{a} imports {b}" for a, b in bad)


def test_nothing_in_hmmgait_imports_the_scripts_above_it():
    modules = _modules()
    bad = [(m, d) for m, p in modules.items() for d, _ in _import_nodes(m, p, modules)
           if d.split(".")[0] in ABOVE]
    assert not bad, bad


@pytest.mark.parametrize("where", ["hmmgait", "paper_repro", "experiments", "tests"])
def test_no_module_imports_a_commands_private_name(where):
    base = ROOT.parent / where
    if not base.exists():
        pytest.skip(f"{base} is absent")
    modules = _modules()
    bad = []
    for f in sorted(base.rglob("*.py")):
        name = ".".join(f.relative_to(ROOT.parent).with_suffix("").parts)
        for mod, names in _import_nodes(name, f, modules):
            if (mod.startswith("hmmgait.commands.") and mod != name
                    and any(n.startswith("_") for n in names)):
                bad.append((name, mod, names))
            if where != "hmmgait" and mod.startswith("hmmgait.commands.") and \
                    mod.split(".")[-1] != "_checks" and where != "tests":
                bad.append((name, mod, names))         # scripts call the library, not commands
    assert not bad, bad
