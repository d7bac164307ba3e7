"""The package's imports: one direction, no cycles, no private names across subpackages.

The import graph is read from the source with :mod:`ast`: every ``import``
and ``from ... import`` statement of every module of ``indoortopo``, at the
top level and inside functions, relative and absolute.  An edge ``a -> b``
means module ``a`` names module ``b`` in an import (``from . import x``
names ``x`` when ``x`` is a module, else the package).  A package's
``__init__`` that its submodules import implicitly is not an edge.

The rule (DESIGN.md, issue #21): each module belongs to a layer, by its
top-level name under ``indoortopo`` (``indoortopo.routing.router`` is in
``routing``, see :func:`layer`), and a module imports only from its
own layer or lower ones::

    core < io < evaluate < topology < routing < building < stats = positioning = batch < cli < __main__

``core`` is ``errors``, ``synthetic``, ``_validate``, ``_compile`` and
``_aliases``; ``indoortopo`` itself (``__init__``, the lazy public face) may be
imported by anything (for ``__version__``).  No private name -- a module or an
attribute whose name starts with ``_`` -- is imported from another layer,
except ``_validate`` and ``_compile``, the package-wide internals (argument
checks and progress; the kernel registry) that every layer uses.
"""

import ast
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "toolkit" / "indoortopo"
LAZY = "# lazy:"

#: Layers from the bottom; a module may import its own layer and the ones before it.  Layers of
#: one rank (stats, positioning, batch) may import each other (a cycle among them still fails).
RANKS = {"core": 0, "io": 1, "evaluate": 2, "topology": 3, "routing": 4, "building": 5,
         "stats": 6, "positioning": 6, "batch": 6, "cli": 7, "__main__": 8}
#: Top-level modules of the core layer.
CORE = {"errors", "synthetic", "_validate", "_compile", "_aliases"}
#: Private modules every layer may import (package-wide internals).
SHARED_PRIVATE = {"indoortopo._validate", "indoortopo._compile"}


def layer(name):
    """The layer of module ``name`` (None: a module the rule does not know, which fails a test)."""
    parts = name.split(".")
    if parts[0] != "indoortopo":
        return None
    if len(parts) == 1:
        return "face"
    top = parts[1]
    if top in CORE:
        return "core"
    if top in RANKS:
        return top
    return None


def _modules():
    """{dotted name: path} of every module of the package."""
    out = {}
    for p in sorted(PACKAGE.rglob("*.py")):
        parts = list(p.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def _is_package(name, modules):
    return modules[name].name == "__init__.py"


def _imports(name, path, modules):
    """[(target module, line number, in a function, source line)] of the imports in one module."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    lines = path.read_text(encoding="utf-8").splitlines()
    here = name if _is_package(name, modules) else name.rpartition(".")[0]
    out, seen = [], set()

    def visit(node, in_function):
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            targets = []
            if isinstance(child, ast.Import):
                targets = [a.name for a in child.names]
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = here.split(".")
                    base = base[:len(base) - (child.level - 1)]
                    mod = ".".join(base + ([child.module] if child.module else []))
                else:
                    mod = child.module or ""
                targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in modules else mod
                           for a in child.names]
            for t in targets:
                # ``import indoortopo.a.b`` and ``from indoortopo.a.b import c``: the deepest module
                while t and t not in modules:
                    t = t.rpartition(".")[0]
                if t and t != name and (t, child.lineno) not in seen:
                    seen.add((t, child.lineno))
                    out.append((t, child.lineno, in_function, lines[child.lineno - 1]))
            visit(child, inner)

    visit(tree, False)
    return out


def _graph():
    modules = _modules()
    return modules, {m: _imports(m, p, modules) for m, p in modules.items()}


def _from_names(name, path, modules):
    """[(module, attribute, line number, source line)] of ``from module import attribute`` (not modules)."""
    text = path.read_text(encoding="utf-8")
    lines = text.splitlines()
    here = name if _is_package(name, modules) else name.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.split(".")
                mod = ".".join(base[:len(base) - (node.level - 1)] + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod not in modules:
                continue
            out += [(mod, a.name, node.lineno, lines[node.lineno - 1]) for a in node.names
                    if f"{mod}.{a.name}" not in modules]
    return out


def _private(module):
    """Whether a module path has a private part (``indoortopo.topology._kernels``)."""
    return any(p.startswith("_") and not p.startswith("__") for p in module.split(".")[1:])


def upward(graph):
    """["module:line -> target (layer a -> layer b)"] of the imports that point up the layers."""
    out = []
    for m, imps in sorted(graph.items()):
        src = layer(m)
        for t, line, inner, _ in imps:
            dst = layer(t)
            if src in (None, "face") or dst in (None, "face"):
                continue
            if RANKS[dst] > RANKS[src]:
                out.append(f"{m}:{line} -> {t} ({src} -> {dst}{', in a function' if inner else ''})")
    return out


def private_across(graph, names):
    """["module:line ..."] of the private modules and attributes imported from another layer."""
    out = []
    for m in sorted(graph):
        src = layer(m)
        if src in (None, "face"):
            continue
        for t, line, _, _ in graph[m]:
            if layer(t) != src and t not in SHARED_PRIVATE and _private(t):
                out.append(f"{m}:{line} imports the private module {t}")
        for t, attr, line, _ in names.get(m, ()):
            if layer(t) not in (src, "face") and t not in SHARED_PRIVATE and attr.startswith("_"):
                out.append(f"{m}:{line} imports the private {t}.{attr}")
    return out


def _all_names():
    modules = _modules()
    return {m: _from_names(m, p, modules) for m, p in modules.items()}


def _cycles(edges):
    """Strongly connected components with more than one module (Tarjan), each as a sorted list."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def strong(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                strong(w)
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

    for v in sorted(edges):
        if v not in index:
            strong(v)
    return out


def test_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_graph_reads_function_level_and_relative_imports():
    _, graph = _graph()
    top = {t for t, _, inner, _ in graph["indoortopo.routing.alternatives"] if not inner}
    assert {"indoortopo.routing.router", "indoortopo.routing._alternatives_kernels", "indoortopo.io"} <= top
    inner = {t for t, _, inner, _ in graph["indoortopo.building.rooms"] if inner}
    assert "indoortopo.topology.jobs" in inner  # building_rooms loads the rooms stage on use
    assert "indoortopo.positioning._features" in {t for t, *_ in graph["indoortopo.positioning.training"]}


def test_rule_checks_find_what_they_should():
    graph = {
        "indoortopo.topology.rooms": [("indoortopo.routing.router", 3, True, ""),  # up
                                      ("indoortopo.io", 4, False, ""), ("indoortopo._validate", 5, False, "")],
        "indoortopo.routing.router": [("indoortopo.topology._kernels", 7, False, ""),  # private module
                                      ("indoortopo", 8, False, ""), ("indoortopo.topology.rooms", 9, False, "")],
        "indoortopo.routing.alternatives": [("indoortopo.routing._kernels", 1, False, "")],  # same layer: fine
    }
    names = {"indoortopo.routing.router": [("indoortopo.topology.rooms", "_doors", 9, ""),  # private name
                                           ("indoortopo.topology.rooms", "Rooms", 9, "")]}
    assert upward(graph) == ["indoortopo.topology.rooms:3 -> indoortopo.routing.router "
                             "(topology -> routing, in a function)"]
    assert private_across(graph, names) == [
        "indoortopo.routing.router:7 imports the private module indoortopo.topology._kernels",
        "indoortopo.routing.router:9 imports the private indoortopo.topology.rooms._doors"]
    assert layer("indoortopo.building.route") == "building" and layer("indoortopo.cli.route") == "cli"
    assert layer("indoortopo.topology._kernels") == "topology" and layer("indoortopo.errors") == "core"
    assert layer("indoortopo.nope") is None


def test_every_module_has_a_layer():
    unknown = [m for m in _modules() if layer(m) is None]
    assert not unknown, f"modules without a layer (add them to RANKS or CORE): {unknown}"


def test_imports_point_down_the_layers():
    _, graph = _graph()
    bad = [v for v in upward(graph)]
    assert not bad, "imports pointing up the layers (" + " < ".join(RANKS) + "):\n" + "\n".join(bad)


def test_no_private_names_across_layers():
    _, graph = _graph()
    bad = private_across(graph, _all_names())
    assert not bad, ("private names imported from another layer (make them public, or move the code "
                     "to the layer that owns them):\n" + "\n".join(bad))


def test_no_import_cycles():
    _, graph = _graph()
    edges = {m: {t for t, *_ in imps} for m, imps in graph.items()}
    cycles = _cycles(edges)
    report = []
    for comp in cycles:
        inside = set(comp)
        for m in comp:
            for t, line, inner, _ in graph[m]:
                if t in inside:
                    report.append(f"{m}:{line} -> {t}{' (in a function)' if inner else ''}")
    assert not cycles, "import cycles:\n" + "\n".join(report)


def test_function_level_imports_say_why():
    """An in-package import inside a function is there for start-up time, and says so."""
    _, graph = _graph()
    bare = [f"{m}:{line}: {src.strip()}" for m, imps in graph.items()
            for t, line, inner, src in imps if inner and LAZY not in src]
    assert not bare, ("in-package imports inside functions without a '# lazy: <reason>' comment "
                      "(move them to the top, or say why they wait):\n" + "\n".join(bare))


def test_every_module_imports_alone():
    """Each module imported with none of the package loaded before it (one interpreter, cleared between)."""
    names = sorted(n for n in _modules() if n != "indoortopo.__main__")
    code = textwrap.dedent(f"""
        import importlib, sys, traceback
        failed = []
        for name in {names!r}:
            for m in [m for m in sys.modules if m == "indoortopo" or m.startswith("indoortopo.")]:
                del sys.modules[m]
            try:
                importlib.import_module(name)
            except Exception:
                failed.append(name + ": " + traceback.format_exc().strip().splitlines()[-1])
        print("\\n".join(failed))
        sys.exit(1 if failed else 0)
    """)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=str(PACKAGE.parent), timeout=600)
    assert done.returncode == 0, "modules that fail to import alone:\n" + done.stdout + done.stderr


def test_split_packages_keep_their_public_names():
    """building, stats, batch and positioning became packages: every name of their ``__all__`` (the
    old modules' public names) still resolves."""
    code = textwrap.dedent("""
        import importlib
        missing = []
        for pkg in ("indoortopo.building", "indoortopo.stats", "indoortopo.batch", "indoortopo.positioning"):
            m = importlib.import_module(pkg)
            missing += [f"{pkg}.{n}" for n in m.__all__ if not hasattr(m, n)]
        print(" ".join(missing))
    """)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=str(PACKAGE.parent), timeout=600)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == []


def test_building_does_not_import_stats():
    """The direction of the split: stats imports building (building hot spots), never the other way."""
    _, graph = _graph()
    building = [m for m in graph if m == "indoortopo.building" or m.startswith("indoortopo.building.")]
    back = [f"{m}:{line}" for m in building for t, line, *_ in graph[m]
            if t == "indoortopo.stats" or t.startswith("indoortopo.stats.")]
    assert not back, back
    assert "indoortopo.building" in {t for t, *_ in graph["indoortopo.stats.building"]}
