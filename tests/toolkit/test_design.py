"""DESIGN.md stays true of the code: its package map, the modules and names it quotes.

The checks read the page as text: the package map table must list every
subpackage and public top-level module of ``indoortopo`` and nothing else,
every dotted ``indoortopo.…`` name quoted in backticks must import, and
every ``….py`` path quoted must exist.
"""

import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "toolkit" / "indoortopo"
DESIGN = (ROOT / "DESIGN.md").read_text(encoding="utf-8")


def _package_map():
    """The first column of the table under the heading 'Package map': names like ``io/`` or ``errors``."""
    section = DESIGN.split("## Package map", 1)[1].split("\n## ", 1)[0]
    return [m.group(1) for m in re.finditer(r"^\| `([\w/.]+)` \|", section, re.M)]


def _on_disk():
    out = {f"{p.name}/" for p in PACKAGE.iterdir() if (p / "__init__.py").is_file()}
    out |= {p.stem for p in PACKAGE.glob("*.py") if not p.name.startswith("_")}
    return out


def test_package_map_lists_every_subpackage_and_public_module():
    listed = _package_map()
    assert len(listed) == len(set(listed)), "a row is repeated in DESIGN.md's package map"
    assert set(listed) == _on_disk(), (
        f"DESIGN.md's package map lists {sorted(set(listed) - _on_disk())} that do not exist and "
        f"misses {sorted(_on_disk() - set(listed))}")


def _dotted_names():
    """``indoortopo.a.b`` and, for a subpackage ``a``, ``a.b`` quoted in backticks."""
    names = set(re.findall(r"`(indoortopo(?:\.\w+)+)", DESIGN))
    subpackages = "|".join(p.rstrip("/") for p in _on_disk() if p.endswith("/"))
    names |= {f"indoortopo.{m}" for m in re.findall(rf"`((?:{subpackages})(?:\.\w+)+)", DESIGN)}
    return sorted(n for n in names if not n.endswith(".py"))


@pytest.mark.parametrize("name", _dotted_names())
def test_quoted_names_import(name):
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ModuleNotFoundError:
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr)  # AttributeError names what DESIGN.md gets wrong
        return
    pytest.fail(f"DESIGN.md quotes {name}, which does not import")


def _rows():
    """{subpackage folder: its package-map row's text}."""
    section = DESIGN.split("## Package map", 1)[1].split("\n## ", 1)[0]
    return {m.group(1): m.group(0) for m in re.finditer(r"^\| `(\w+/)` \|.*$", section, re.M)}


def _paths():
    """Quoted ``….py`` paths: a bare name in a package-map row is a file of that row's subpackage."""
    out = set()
    for folder, row in _rows().items():
        out |= {f"toolkit/indoortopo/{folder}{p}" for p in re.findall(r"`(\w+\.py)`", row)}
        out |= {f"toolkit/indoortopo/{p}" for p in re.findall(r"`(\w+/\w+\.py)`", row)}
    rest = DESIGN
    for row in _rows().values():
        rest = rest.replace(row, "")
    out |= set(re.findall(r"`((?:[\w.]+/)*\w+\.py)`", rest))
    return sorted(out)


@pytest.mark.parametrize("path", _paths())
def test_quoted_paths_exist(path):
    candidates = [ROOT / path, PACKAGE / path, ROOT / "toolkit" / path, ROOT / "tests" / path]
    assert any(c.is_file() for c in candidates), f"DESIGN.md quotes {path}, which is not a file"
