"""The inputs of the statistics: room layers and events read and checked, the warnings the analyst sees."""

from collections.abc import Mapping

import geopandas as gpd
import numpy as np
import pandas as pd

from ..errors import ArgumentError, FormatError, InputFileError


class StatsWarning(UserWarning):
    """Something about the input the analyst should know (reprojection, points outside rooms)."""


class IslandWarning(StatsWarning):
    """Rooms without neighbours in the spatial weights (left out of the statistics)."""


def _readonly(a):
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


def read_room_layers(path, *, layer=None):
    """Read a room layer and, when present, its ``adjacency`` and ``doors`` layers.

    Parameters
    ----------
    path : str or os.PathLike
        A GeoPackage (as written by ``indoortopo rooms``: layers ``rooms``,
        ``doors``, ``adjacency``), a ``.shp`` (``x_rooms.shp`` finds
        ``x_adjacency.shp`` and ``x_doors.shp`` beside it; ``rooms.shp`` finds
        ``adjacency.shp`` and ``doors.shp``), or a folder of such shapefiles.
    layer : str, optional
        Name of the room layer in a multi-layer file (default ``rooms``, or the
        only layer).

    Returns
    -------
    dict
        ``{"rooms": GeoDataFrame, "adjacency": GeoDataFrame or None, "doors":
        GeoDataFrame or None, "source": str}``.
    """
    from .. import io  # lazy: io loads rasterio; only reading and writing files need it

    p = io.existing_path(path, "room layer",
                         hint="; make it with 'indoortopo rooms PLAN -o ROOMS.gpkg'")
    out = {"rooms": None, "adjacency": None, "doors": None, "source": str(p)}
    if p.is_dir() or p.suffix.lower() == ".shp":
        if p.is_dir():
            folder, prefix, rooms_path = p, "", p / "rooms.shp"
        else:
            folder, stem = p.parent, p.stem
            prefix = stem[:-len("rooms")] if stem.endswith("rooms") else None
            rooms_path = p
        if not rooms_path.is_file():
            raise InputFileError(f"no rooms.shp in the folder {p}; give the room shapefile itself")
        out["rooms"] = io.read_vector(rooms_path, what="room layer")
        if prefix is not None:
            for key in ("adjacency", "doors"):
                side = folder / f"{prefix}{key}.shp"
                if side.is_file():
                    out[key] = io.read_vector(side, what=f"{key} layer")
        return out
    names = io.list_layers(p, what="the room layer")
    layer = io.choose_layer(p, names, layer, preferred="rooms", what="room layer",
                            option="layer=... / --rooms-layer")
    out["rooms"] = io.read_vector(p, layer=layer, what="room layer")
    for key in ("adjacency", "doors"):
        if key in names and key != layer:
            out[key] = io.read_vector(p, layer=key, what=f"{key} layer")
    return out


def read_events(path, *, layer=None):
    """Read a point layer of events (any vector format GDAL reads).

    Returns a GeoDataFrame, or a plain DataFrame for a table without
    geometry (which :func:`room_values` then refuses with an explanation).
    """
    from .. import io  # lazy: io loads rasterio; only reading and writing files need it

    p = io.existing_path(path, "events file")
    if layer is None and p.is_file():
        try:
            names = io.list_layers(p)
        except FormatError:
            names = []
        if len(names) > 1:
            raise ArgumentError(f"{p} has the layers {', '.join(names)}; choose the events layer "
                                "(layer=... / --events-layer)")
    return io.read_vector(p, layer=layer, what="events")


def _rooms_frame(rooms):
    """(rooms GeoDataFrame, adjacency or None, doors or None) from the accepted inputs."""
    if isinstance(rooms, Mapping):
        if "rooms" not in rooms or rooms["rooms"] is None:
            raise ArgumentError("rooms is a mapping without a 'rooms' layer; pass the room "
                                "GeoDataFrame or the dict of indoortopo.topology.vector.room_layers")
        return rooms["rooms"], rooms.get("adjacency"), rooms.get("doors")
    return rooms, None, None


def _check_rooms(rooms, id_field):
    if not isinstance(rooms, gpd.GeoDataFrame):
        raise ArgumentError(f"rooms must be a GeoDataFrame of room polygons, got {type(rooms).__name__}")
    if len(rooms) < 3:
        raise ArgumentError(f"the room layer has {len(rooms)} room(s); spatial statistics need at "
                            "least 3 rooms")
    geoms = rooms.geometry
    if geoms.isna().any() or geoms.is_empty.any():
        raise FormatError(f"{int((geoms.isna() | geoms.is_empty).sum())} room(s) have no geometry; "
                          "remove them or repair the layer")
    kinds = set(geoms.geom_type)
    if not kinds <= {"Polygon", "MultiPolygon"}:
        raise FormatError(f"the room layer must hold polygons, got {', '.join(sorted(kinds))}")
    if id_field is None or id_field not in rooms.columns:
        if id_field not in (None, "room_id"):
            raise ArgumentError(f"the room layer has no field {id_field!r}; its fields are "
                                f"{', '.join(c for c in rooms.columns if c != rooms.geometry.name)}")
        return np.arange(1, len(rooms) + 1, dtype=np.int64)
    raw = rooms[id_field]
    if not pd.api.types.is_integer_dtype(raw):
        if pd.api.types.is_float_dtype(raw) and raw.notna().all() and (raw % 1 == 0).all():
            raw = raw.astype(np.int64)
        else:
            raise FormatError(f"room id field {id_field!r} must hold integers, got {raw.dtype}")
    ids = raw.to_numpy(dtype=np.int64)
    if len(np.unique(ids)) != len(ids):
        raise FormatError(f"room id field {id_field!r} has duplicate values; ids must be unique")
    return ids
