"""Rooms of a building: per-floor rooms joined by vertical adjacency (:func:`building_rooms`), the connector layer, the building room graph."""

from dataclasses import dataclass, field

import numpy as np
from shapely.geometry import LineString, Point

from .. import _validate
from ..errors import ArgumentError
from ..topology.vector import layer_frame, local_crs, pixel_to_map
from .model import Building


def _map_units_per_metre(plan):
    m = plan.metres_per_pixel
    if not m:
        return 1.0
    w, h = plan.pixel_size
    return 0.5 * (w + h) / m


def connector_layer(building):
    """Connector access points, one per connector and served floor.

    Columns: connector, kind, floor, level, elevation, floors (comma text),
    step_free, cost, cost_unit, row, col.  The geometry is the access
    pixel's centre (the node routes use), for a polygon connector too.
    """
    cols = {k: [] for k in ("connector", "kind", "floor", "level", "elevation", "floors", "step_free",
                            "cost", "cost_unit", "row", "col")}
    geoms = []
    for c in building.connectors:
        for f in c.floors:
            rc = building.access(c.id, f)
            if rc is None:
                continue
            fl = building.floor(f)
            cols["connector"].append(c.id)
            cols["kind"].append(c.kind)
            cols["floor"].append(f)
            cols["level"].append(int(fl.level))
            cols["elevation"].append(float(fl.elevation))
            cols["floors"].append(",".join(c.floors))
            cols["step_free"].append(int(bool(c.step_free)))
            cols["cost"].append(float("nan") if c.cost is None else c.cost)
            cols["cost_unit"].append(c.cost_unit)
            cols["row"].append(int(rc[0]))
            cols["col"].append(int(rc[1]))
            geoms.append(Point(building.access_xy(c.id, f)))
    for k in ("level", "step_free", "row", "col"):
        cols[k] = np.array(cols[k], dtype=np.int64)
    f0 = building.floors[0].plan
    return layer_frame(cols, geoms, building.crs, f0.transform)


@dataclass(frozen=True, eq=False)
class BuildingRooms:
    """Result of :func:`building_rooms`.

    Attributes
    ----------
    building : Building
    floors : dict
        Floor id -> :class:`~indoortopo.topology.jobs.RoomsResult`.
    vertical : list of dict
        Vertical adjacency edges: connector, kind, floor_a, room_a, floor_b,
        room_b, metres (walking equivalent), step_free.
    layers : dict of GeoDataFrame
        ``rooms``, ``doors``, ``adjacency`` (door and connector edges),
        ``connectors``; each with a ``floor`` column.
    """

    building: Building
    floors: dict
    vertical: list
    layers: dict = field(repr=False)


def _sorted_served(building, c):
    fl = [building.floor(f) for f in c.floors if f in building.floor_ids]
    return [f.id for f in sorted(fl, key=lambda f: (f.level, f.elevation))]


def building_rooms(building, *, method="merge", progress=None):
    """Rooms, doors and the building's room graph with vertical adjacency.

    Parameters
    ----------
    building : Building
    method : str
        Room method, as for :func:`indoortopo.topology.jobs.rooms_job`.
    progress : callable, optional

    Returns
    -------
    BuildingRooms

    Notes
    -----
    A connector adds one vertical edge between the rooms of its access
    pixels on each pair of *consecutive* served floors (by level).  Room ids
    are per floor; ``room_key`` (``"F0:12"``) is unique in the building.
    """
    import pandas as pd

    from ..topology.jobs import rooms_job  # lazy: jobs loads the rooms stage's numba kernels; only rooms need it
    if not isinstance(building, Building):
        raise ArgumentError(f"building must be an indoortopo.building.Building, got {type(building).__name__}")
    prog = _validate.Progress(progress)
    results = {}
    n = len(building.floors)
    for i, fl in enumerate(building.floors):
        prog(i / (n + 1), f"floor {fl.id}: rooms")
        results[fl.id] = rooms_job(fl.plan, method=method, progress=prog.sub(i / (n + 1), (i + 1) / (n + 1)))
    prog(n / (n + 1), "vertical adjacency")
    parts = {"rooms": [], "doors": [], "adjacency": []}
    for fl in building.floors:
        lay = results[fl.id].layers
        for key in parts:
            g = lay[key].copy()
            g.insert(0, "floor", fl.id)
            g.insert(1, "level", int(fl.level))
            g.insert(2, "elevation", float(fl.elevation))
            if key == "rooms":
                g.insert(3, "room_key", [f"{fl.id}:{r}" for r in g["room_id"]])
            if key == "adjacency":
                g.insert(3, "kind", "door")
                g["floor_a"] = fl.id
                g["floor_b"] = fl.id
                g["connector"] = ""
                g["metres"] = np.nan
                g["step_free"] = 1
            parts[key].append(g)
    vertical, vgeoms = [], []
    for c in building.connectors:
        served = [f for f in _sorted_served(building, c) if building.access(c.id, f) is not None]
        for fa, fb in zip(served[:-1], served[1:]):
            ra, rb = building.access(c.id, fa), building.access(c.id, fb)
            la, lb = results[fa].rooms, results[fb].rooms
            room_a, room_b = int(la.labels[ra]), int(lb.labels[rb])
            ta, tb = building.floor(fa).plan.transform, building.floor(fb).plan.transform
            pts = []
            if room_a > 0:
                pts.append(pixel_to_map(ta, la.rep[room_a - 1][None, :] + 0.5)[0])
            pts.append(np.array(building.access_xy(c.id, fa)))
            pts.append(np.array(building.access_xy(c.id, fb)))
            if room_b > 0:
                pts.append(pixel_to_map(tb, lb.rep[room_b - 1][None, :] + 0.5)[0])
            vertical.append({"connector": c.id, "kind": c.kind, "floor_a": fa, "room_a": room_a,
                             "floor_b": fb, "room_b": room_b,
                             "metres": building.traversal_metres(c.id, fa, fb),
                             "step_free": int(bool(c.step_free))})
            vgeoms.append(LineString(pts))
    f0 = building.floors[0]
    crs_out = local_crs(building.crs, f0.plan.transform)
    layers = {k: pd.concat(v, ignore_index=True) for k, v in parts.items()}
    import geopandas as gpd
    layers = {k: gpd.GeoDataFrame(v, geometry="geometry", crs=crs_out) for k, v in layers.items()}
    if vertical:
        fa_level = {f.id: (int(f.level), float(f.elevation)) for f in building.floors}
        vt = gpd.GeoDataFrame({
            "floor": [v["floor_a"] for v in vertical],
            "level": np.array([fa_level[v["floor_a"]][0] for v in vertical], dtype=np.int64),
            "elevation": [fa_level[v["floor_a"]][1] for v in vertical],
            "kind": [v["kind"] for v in vertical],
            "door_id": np.full(len(vertical), -1, dtype=np.int64),
            "room_a": np.array([v["room_a"] for v in vertical], dtype=np.int64),
            "room_b": np.array([v["room_b"] for v in vertical], dtype=np.int64),
            "floor_a": [v["floor_a"] for v in vertical], "floor_b": [v["floor_b"] for v in vertical],
            "connector": [v["connector"] for v in vertical],
            "metres": [v["metres"] for v in vertical],
            "step_free": np.array([v["step_free"] for v in vertical], dtype=np.int64),
        }, geometry=vgeoms, crs=crs_out)
        adj = layers["adjacency"]
        layers["adjacency"] = gpd.GeoDataFrame(pd.concat([adj, vt[list(adj.columns)]], ignore_index=True),
                                               geometry="geometry", crs=crs_out)
    layers["adjacency"]["step_free"] = layers["adjacency"]["step_free"].astype(np.int64)
    layers["connectors"] = connector_layer(building)
    prog(1.0, f"{sum(r.rooms.count for r in results.values())} rooms on {n} floors, "
              f"{len(vertical)} vertical edges")
    return BuildingRooms(building=building, floors=results, vertical=vertical, layers=layers)


def building_room_graph(brooms, *, vertical=True):
    """The building's rooms renumbered 1..n, and their adjacency as room pairs.

    Parameters
    ----------
    brooms : BuildingRooms
    vertical : bool
        Include the vertical (connector) edges.

    Returns
    -------
    rooms : geopandas.GeoDataFrame
        The ``rooms`` layer with ``room_id`` = building-wide number 1..n and
        ``floor_room`` = the room's id on its floor.
    adjacency : pandas.DataFrame
        ``room_a``, ``room_b`` (building numbers), ``kind``.
    """
    import pandas as pd
    rooms = brooms.layers["rooms"].copy()
    rooms.insert(4, "floor_room", rooms["room_id"].to_numpy())
    rooms["room_id"] = np.arange(1, len(rooms) + 1, dtype=np.int64)
    uid = {(f, int(r)): int(u) for f, r, u in zip(rooms["floor"], rooms["floor_room"], rooms["room_id"])}
    adj = brooms.layers["adjacency"]
    a, b, kind = [], [], []
    for fa, ra, fb, rb, k in zip(adj["floor_a"], adj["room_a"], adj["floor_b"], adj["room_b"], adj["kind"]):
        if k != "door" and not vertical:
            continue
        ua, ub = uid.get((fa, int(ra))), uid.get((fb, int(rb)))
        if ua is None or ub is None:
            continue
        a.append(ua)
        b.append(ub)
        kind.append(k)
    return rooms, pd.DataFrame({"room_a": np.array(a, dtype=np.int64), "room_b": np.array(b, dtype=np.int64),
                                "kind": kind})
