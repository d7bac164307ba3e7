"""Hot spots over all floors of a building: :func:`building_hotspots`, :func:`floor_summary`."""

import dataclasses

import pandas as pd
from shapely import affinity

from ..building import building_room_graph
from ..errors import ArgumentError
from .hotspots import hotspots


def building_hotspots(brooms, events=None, *, field=None, floor_field="floor", vertical=True,
                      weights="doors", **options):
    """Room hot spots (Gi*, LISA, global statistics) over all floors of a building.

    Parameters
    ----------
    brooms : BuildingRooms
    events : geopandas.GeoDataFrame, optional
        Point events with a ``floor_field`` column naming the floor id of
        each event (in the floors' CRS).
    field : str, optional
        Numeric field of the rooms layer instead of events.
    floor_field : str
    vertical : bool
        Rooms joined by a connector are neighbours too (``doors`` weights).
    weights : str
        As for :func:`indoortopo.stats.hotspots`; ``walls`` and ``knn``
        stay within a floor.
    **options
        Passed to :func:`indoortopo.stats.hotspots` (permutations, seed,
        fdr, alpha, per_area, weight, transform...; not ``grid``).

    Returns
    -------
    HotspotResult
        Its ``layer`` has ``floor``, ``floor_room`` (id on the floor) and
        ``room_id`` (building number) besides the statistics.

    Notes
    -----
    Floors overlap in map coordinates, so every floor's rooms and events are
    shifted apart along x during the computation (so that events fall in
    the rooms of their own floor and wall/knn neighbours are on one floor),
    and shifted back in the result.
    """
    if "grid" in options and options["grid"] is not None:
        raise ArgumentError("grid comparison is not available for buildings; run it per floor")
    options.pop("grid", None)
    rooms, adj = building_room_graph(brooms, vertical=vertical)
    floors = [f.id for f in brooms.building.floors]
    minx, _, maxx, _ = rooms.total_bounds
    step = (maxx - minx) * 2.0 + 1.0
    offset = {f: i * step for i, f in enumerate(floors)}
    shift = rooms["floor"].map(offset).to_numpy()
    shifted = rooms.copy()
    shifted["geometry"] = [affinity.translate(g, dx, 0.0) for g, dx in zip(rooms.geometry, shift)]
    ev = None
    if events is not None:
        if floor_field not in events.columns:
            raise ArgumentError(
                f"the events need a field {floor_field!r} with the floor id of each event (floors: "
                f"{', '.join(floors)}); add it or pass floor_field=...")
        fl = events[floor_field].astype(str)
        bad = sorted(set(fl) - set(floors))
        if bad:
            raise ArgumentError(f"events name floors that are not in the building: {', '.join(bad)} "
                                f"(floors: {', '.join(floors)})")
        ev = events.copy()
        if events.crs is not None and rooms.crs is not None and not events.crs == rooms.crs:
            try:  # the floors are shifted apart in the rooms' map units
                ev = ev.to_crs(rooms.crs)
            except Exception as exc:
                raise ArgumentError(f"the events are in {events.crs.name} and cannot be reprojected "
                                    f"to the floors' CRS ({rooms.crs.name}): {exc}") from None
        dxs = fl.map(offset).to_numpy()
        ev["geometry"] = [None if g is None else affinity.translate(g, dx, 0.0)
                          for g, dx in zip(ev.geometry, dxs)]
        ev = ev.set_geometry("geometry")
    result = hotspots(shifted, ev, field=field, weights=weights, adjacency=adj, **options)
    layer = result.layer.copy()
    back = layer["floor"].map(offset).to_numpy()
    layer["geometry"] = [affinity.translate(g, -dx, 0.0) for g, dx in zip(layer.geometry, back)]
    layer = layer.set_geometry("geometry")
    params = dict(result.parameters, vertical=bool(vertical), floors=floors)
    return dataclasses.replace(result, layer=layer, parameters=params, doors=None)


def floor_summary(result):
    """Per floor and building-wide: rooms, hot spots, cold spots (|Gi_Bin| >= 2), mean value.

    Parameters
    ----------
    result : HotspotResult
        From :func:`building_hotspots`.

    Returns
    -------
    pandas.DataFrame
        One row per floor and a last row ``floor = "building"``.
    """
    lay = result.layer
    rows = []
    for f, g in list(lay.groupby("floor", sort=False)) + [("building", lay)]:
        rows.append({"floor": f, "rooms": int(len(g)), "hot": int((g["gi_bin"] >= 2).sum()),
                     "cold": int((g["gi_bin"] <= -2).sum()), "mean_value": float(g["value"].mean())})
    return pd.DataFrame(rows)
