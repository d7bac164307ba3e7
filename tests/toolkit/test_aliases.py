"""Old module paths (before the subpackages of issue #21) still import, lazily, as the same modules."""

import importlib
import importlib.util
import json
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from indoortopo import _aliases

PACKAGE = Path(_aliases.__file__).resolve().parent


def _file(name):
    base = PACKAGE.parent.joinpath(*name.split("."))
    return base.with_suffix(".py") if base.with_suffix(".py").is_file() else base / "__init__.py"


def _fresh(code):
    """Run ``code`` in a new interpreter (nothing of indoortopo imported before), return its JSON."""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.splitlines()[-1])


def test_the_table_names_moved_modules():
    assert len(_aliases.ALIASES) >= 8
    for old, new in _aliases.ALIASES.items():
        assert _file(new).is_file(), f"{old} -> {new}: the target does not exist"
        assert not _file(old).is_file(), f"{old} still exists as a file: the alias would hide it"


@pytest.mark.parametrize("old", sorted(_aliases.ALIASES))
def test_old_path_is_the_new_module(old):
    new = _aliases.ALIASES[old]
    out = _fresh(f"""
import json, sys, importlib
import indoortopo
before = sorted(m for m in sys.modules if m.startswith("indoortopo."))
mod = importlib.import_module({old!r})
print(json.dumps({{"before": before, "same": mod is sys.modules[{new!r}] and sys.modules[{old!r}] is mod,
                  "name": mod.__name__, "spec": mod.__spec__.name, "file": mod.__file__}}))
""")
    assert out["before"] == ["indoortopo._aliases"]  # import indoortopo imports no aliased module
    assert out["same"]
    assert out["name"] == out["spec"] == new  # the module keeps its own name and spec
    assert Path(out["file"]) == _file(new)


def test_from_import_and_attribute_forms():
    out = _fresh("""
import json
import indoortopo.rooms as r
from indoortopo.jobs import rooms_job
from indoortopo import guidance
import indoortopo.topology.rooms, indoortopo.topology.jobs, indoortopo.routing.guidance
import indoortopo
print(json.dumps([r is indoortopo.topology.rooms, rooms_job is indoortopo.topology.jobs.rooms_job,
                  guidance is indoortopo.routing.guidance, indoortopo.rooms is r]))
""")
    assert out == [True, True, True, True]


def test_other_names_are_not_answered():
    finder = _aliases.AliasFinder(_aliases.ALIASES)
    assert finder.find_spec("indoortopo.nope") is None
    assert finder.find_spec("indoortopo.topology.rooms") is None
    assert importlib.util.find_spec("indoortopo.nope") is None
    with pytest.raises(ModuleNotFoundError, match="indoortopo.nope"):
        importlib.import_module("indoortopo.nope")


def test_install_is_once():
    before = [f for f in sys.meta_path if isinstance(f, _aliases.AliasFinder)]
    _aliases.install()
    assert [f for f in sys.meta_path if isinstance(f, _aliases.AliasFinder)] == before
    assert len(before) == 1 and sys.meta_path.index(before[0]) == 0


def test_pickle_saved_with_an_old_class_path_loads():
    from indoortopo.topology.rooms import Rooms, segment_rooms
    free = np.zeros((7, 13), bool)
    free[1:6, 1:6] = free[1:6, 7:12] = True
    free[3, 6] = True
    rooms = segment_rooms(free)
    data = pickle.dumps(rooms, protocol=2)  # GLOBAL opcodes: "c<module>\n<name>\n"
    assert b"cindoortopo.topology.rooms\nRooms\n" in data
    old = data.replace(b"cindoortopo.topology.rooms\n", b"cindoortopo.rooms\n")
    assert old != data
    back = pickle.loads(old)
    assert isinstance(back, Rooms)
    assert back.count == rooms.count == 2
    np.testing.assert_array_equal(back.labels, rooms.labels)


def test_a_reimported_package_installs_no_second_finder():
    out = _fresh("""
import json, sys
import indoortopo
for m in [m for m in sys.modules if m == "indoortopo" or m.startswith("indoortopo.")]:
    del sys.modules[m]
import indoortopo.rooms
print(json.dumps(sum(type(f).__name__ == "AliasFinder" for f in sys.meta_path)))
""")
    assert out == 1
