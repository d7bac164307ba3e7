"""Routing: shortest routes through a floorplan, alternatives and turn-by-turn guidance.

``router`` holds :class:`Router` (the height-weighted 8-connected graph of a plan
and its searches), routes, segments and height profiles, and ``route_job``;
``alternatives`` finds K distinct routes, ``guidance`` describes a route in a few
instructions and draws its schematic map.  Their compiled searches sit beside
them (``_kernels``, ``_alternatives_kernels``); ``room_input`` turns the rooms
a caller gives (or segments them) into what they need.

Imports: this package may import the core modules, ``indoortopo.io`` and
``indoortopo.topology``; building, stats, batch and the CLI import it.

The public names of ``router`` (its ``__all__``) are re-exported here, loaded on
first use so that importing a module of this package (e.g. the kernels, to check
numba's cache) does not load the router and its geopandas:
``from indoortopo.routing import Router, route_job`` keeps working.
"""


def __getattr__(name):
    # not for dunders, the private submodules or ``router`` itself (the import system asks for
    # those before it imports them)
    if name == "__all__" or not name.startswith("_") and name != "router":
        import importlib
        router = importlib.import_module(f"{__name__}.router")  # lazy: the router (and geopandas) on use
        if name == "__all__":
            return list(router.__all__)
        if name in router.__all__:
            value = getattr(router, name)
            globals()[name] = value
            return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    import importlib
    router = importlib.import_module(f"{__name__}.router")  # lazy: as in __getattr__
    return sorted(set(globals()) | set(router.__all__))
