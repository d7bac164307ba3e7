"""indoortopo: indoor topology from floorplan rasters.

A plain black-and-white floorplan (white = walkable) becomes rooms, doors and
a room adjacency graph through the contraction pyramid of its free space, and
then routes, hot spots and positioning over those rooms.  The stages are
modules (``io``, ``pyramid``, ``tree``, ``rooms``, ``vector``, ``jobs``,
``routing``, ``stats``, ...); the names below are the small public face,
imported on first use so that ``import indoortopo`` stays fast.

Examples
--------
>>> import numpy as np
>>> import indoortopo
>>> free = np.zeros((7, 13), bool); free[1:6, 1:6] = free[1:6, 7:12] = True; free[3, 6] = True
>>> indoortopo.segment_rooms(free).count
2
"""

import importlib

from . import _aliases

__version__ = "0.1.0"

_aliases.install()  # the old module paths stay importable, see _aliases

_EXPORTS = {
    "Floorplan": "io",
    "read_floorplan": "io",
    "floorplan_from_array": "io",
    "write_layers": "io",
    "write_raster": "io",
    "Pyramid": "topology.pyramid",
    "contraction_pyramid": "topology.pyramid",
    "threshold_components": "topology.pyramid",
    "ComponentTree": "topology.tree",
    "component_tree": "topology.tree",
    "Rooms": "topology.rooms",
    "segment_rooms": "topology.rooms",
    "room_layers": "topology.vector",
    "rooms_job": "topology.jobs",
    "pyramid_job": "topology.jobs",
    "tree_job": "topology.jobs",
    "Router": "routing",
    "route_job": "routing",
    "hotspots": "stats",
    "IndoorTopoError": "errors",
}

__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'indoortopo' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
