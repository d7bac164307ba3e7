"""Every import path the README, the plugin, the benchmarks, the docs and saved models use still imports.

The paths are read from those files when the tests are collected, so a new
README example or a new plugin import is covered without editing this file:

* README.md and DESIGN.md: the import statements of their ``python`` code
  blocks and every dotted name ``indoortopo.a.b`` in their text;
* plugin/, benchmarks/, docs/ and scripts/ (``.py``): every import of
  ``indoortopo`` (also inside functions, parsed with :mod:`ast`) and every
  string that is a dotted ``indoortopo`` name (``importlib.import_module``);
* saved room models (joblib pickles): the class paths a model saved today
  contains (read from a pickled pipeline) and those of models saved before
  (:data:`SAVED_MODEL_PATHS`), which must keep loading.
"""

import ast
import importlib
import pickle
import pickletools
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOTTED = re.compile(r"(?<![\w./-])indoortopo(?:\.[A-Za-z_]\w*)+")
FENCE = re.compile(r"^```python\n(.*?)^```", re.S | re.M)

#: Class paths inside room models saved by earlier versions (``RoomModel.save``): a model file
#: names them, so they must import for ``load_model`` to read it.
SAVED_MODEL_PATHS = ["indoortopo.positioning._features.RSSIFeatures"]


def _imports(tree):
    """Dotted paths (``module`` or ``module.name``) of the indoortopo imports in a syntax tree."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names if a.name.split(".")[0] == "indoortopo"]
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module and \
                node.module.split(".")[0] == "indoortopo":
            out += [f"{node.module}.{a.name}" for a in node.names if a.name != "*"]
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and \
                re.fullmatch(r"indoortopo(\.\w+)+", node.value):
            out.append(node.value)
    return out


def _markdown_paths(path):
    text = path.read_text(encoding="utf-8")
    out = set(DOTTED.findall(text))
    for block in FENCE.findall(text):
        code = "\n".join(line[4:] if line.startswith((">>> ", "... ")) else line for line in block.splitlines())
        try:
            out.update(_imports(ast.parse(code)))
        except SyntaxError:  # a fragment: its import lines alone
            for line in code.splitlines():
                if line.startswith(("import indoortopo", "from indoortopo")):
                    try:
                        out.update(_imports(ast.parse(line.strip())))
                    except SyntaxError:
                        pass
    return out


def _python_paths(folder):
    out = set()
    for p in sorted((ROOT / folder).rglob("*.py")):
        if "ext" in p.relative_to(ROOT).parts:  # a vendored copy of the toolkit
            continue
        out.update(_imports(ast.parse(p.read_text(encoding="utf-8"))))
    return out


def _collect():
    """{dotted path: sorted list of the files naming it}."""
    found = {}
    for name in ("README.md", "DESIGN.md"):
        for d in _markdown_paths(ROOT / name):
            found.setdefault(d, set()).add(name)
    for folder in ("plugin", "benchmarks", "docs", "scripts"):
        if (ROOT / folder).is_dir():
            for d in _python_paths(folder):
                found.setdefault(d, set()).add(folder + "/")
    for d in SAVED_MODEL_PATHS:
        found.setdefault(d, set()).add("saved models")
    return {d: sorted(f) for d, f in sorted(found.items())}


PATHS = _collect()


def resolve(dotted):
    """The object a dotted path names: the longest importable module, then attributes."""
    parts = dotted.split(".")
    for n in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:n]))
        except ModuleNotFoundError as exc:
            if exc.name and not ".".join(parts[:n]).startswith(exc.name):
                raise  # a module that imports something missing, not a missing module
            continue
        for attr in parts[n:]:
            obj = getattr(obj, attr)
        return obj
    raise ModuleNotFoundError(dotted)


def test_the_collector_finds_the_known_paths():
    # the README's routing example and the plugin's lazy imports, as a check on the collector
    assert "indoortopo.routing.Router" in PATHS and "README.md" in PATHS["indoortopo.routing.Router"]
    assert any(f == "plugin/" for fs in PATHS.values() for f in fs)
    assert any(f == "benchmarks/" for fs in PATHS.values() for f in fs)
    assert len(PATHS) > 40


@pytest.mark.parametrize("dotted", sorted(PATHS))
def test_path_imports(dotted):
    try:
        resolve(dotted)
    except (ImportError, AttributeError) as exc:
        pytest.fail(f"{dotted} (used in {', '.join(PATHS[dotted])}) does not import: {exc}")


def test_resolve_fails_on_a_missing_name():
    with pytest.raises(AttributeError, match="nope"):
        resolve("indoortopo.routing.Router.nope")
    with pytest.raises(ModuleNotFoundError):
        resolve("indoortopo_nope.x")


def test_a_saved_model_names_only_importable_classes():
    """The indoortopo classes a model pipeline pickles (as ``RoomModel.save`` writes it) import."""
    pytest.importorskip("sklearn")
    from indoortopo.positioning import _features
    pipe = _features.make_pipeline("knn", floor=-100.0, scaling="none", seed=0, n_train=20)
    names = set()
    last = []
    for op, arg, _ in pickletools.genops(pickle.dumps(pipe, protocol=4)):
        if isinstance(arg, str):
            last = (last + [arg])[-2:]
        if op.name == "STACK_GLOBAL" and len(last) == 2 and last[0].startswith("indoortopo"):
            names.add(".".join(last))
        elif op.name == "GLOBAL" and arg.startswith("indoortopo"):
            names.add(arg.replace(" ", "."))
    assert names, "the pipeline should contain indoortopo's feature step"
    for name in sorted(names | set(SAVED_MODEL_PATHS)):
        resolve(name)
