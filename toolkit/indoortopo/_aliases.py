"""Old module paths of the toolkit, kept importable after the move into subpackages (issue #21).

``import indoortopo.rooms`` (or ``from indoortopo.jobs import rooms_job``, or
unpickling an object saved as ``indoortopo.rooms.Rooms``) still works: a
meta-path finder, installed by ``indoortopo/__init__.py``, answers for the old
names of :data:`ALIASES` with the module at its new path, imported only then.
It is the same module object (``indoortopo.rooms is indoortopo.topology.rooms``),
so a monkeypatch or an ``isinstance`` through either path sees the same thing.

(``import indoortopo`` imports none of them.)  New code should use the new paths; the README's examples do.  Only modules
are aliased: ``indoortopo.routing`` is itself still a package that re-exports
its router's public names.
"""

import importlib
import sys
from importlib.machinery import ModuleSpec

__all__ = []  # nothing public: the finder is installed by the package

#: Old dotted module path -> the module's path since the move.
ALIASES = {
    "indoortopo.pyramid": "indoortopo.topology.pyramid",
    "indoortopo.tree": "indoortopo.topology.tree",
    "indoortopo.rooms": "indoortopo.topology.rooms",
    "indoortopo.clean": "indoortopo.topology.clean",
    "indoortopo.vector": "indoortopo.topology.vector",
    "indoortopo.jobs": "indoortopo.topology.jobs",
    "indoortopo.alternatives": "indoortopo.routing.alternatives",
    "indoortopo.guidance": "indoortopo.routing.guidance",
    "indoortopo.report": "indoortopo.stats.report",
}


class AliasFinder:
    """Finds the old names of :data:`ALIASES`; loading one imports the new module and returns it."""

    def __init__(self, aliases):
        self.aliases = aliases

    def find_spec(self, fullname, path=None, target=None):
        if fullname not in self.aliases:
            return None
        return ModuleSpec(fullname, self)

    def create_module(self, spec):
        # the real module: sys.modules[old name] becomes the module at the new path
        module = importlib.import_module(self.aliases[spec.name])
        spec.loader_state = module.__spec__
        return module

    def exec_module(self, module):
        # executed already, under its new name; importlib has set ``__spec__`` to the alias's
        # spec (it keeps the module's other attributes): give it back its own
        module.__spec__ = module.__spec__.loader_state


def install():
    """Put the finder first on ``sys.meta_path`` (once): before any finder that could find a stale
    copy of an old module (e.g. an editable install of an older checkout)."""
    # by name, not isinstance: a re-import of the package (sys.modules cleared) has a new class
    if not any(type(f).__name__ == "AliasFinder" and type(f).__module__ == __name__ for f in sys.meta_path):
        sys.meta_path.insert(0, AliasFinder(ALIASES))
