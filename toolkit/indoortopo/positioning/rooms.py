"""The room layer of positioning and the labelling of fingerprints by the room they lie in.

Part of :mod:`indoortopo.positioning`, which re-exports the public names.
"""

import os
import warnings
from dataclasses import dataclass

import numpy as np
import pandas as pd
import geopandas as gpd
from shapely.geometry import Point

from .. import io
from .._validate import coord
from ..errors import ArgumentError, FormatError
from .fingerprints import Fingerprints, OutsideRoomsWarning, _find_column, _read_layer, _readonly

__all__ = ["RoomsLayer", "read_rooms", "rooms_layer", "LabelledFingerprints", "label_fingerprints"]

# ---------------------------------------------------------------------------
# Rooms
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class RoomsLayer:
    """A room layer as classes: polygons with ids, the door adjacency and provenance.

    Attributes
    ----------
    rooms : geopandas.GeoDataFrame
        ``room_id`` (int64) and polygon geometry, sorted by id.
    adjacency : ndarray of int64, shape (k, 2), or None
        Pairs of room ids joined through a door (``room_a < room_b``).
    source : str
        File the rooms were read from (or ``<in memory>``).
    checksum : str
        SHA-256 of the file, or of the ids and geometry for in-memory layers.
    """

    rooms: gpd.GeoDataFrame
    adjacency: "np.ndarray | None"
    source: str
    checksum: str

    @property
    def room_ids(self):
        return self.rooms["room_id"].to_numpy()

    @property
    def crs(self):
        return self.rooms.crs

    def __repr__(self):
        k = "no adjacency" if self.adjacency is None else f"{len(self.adjacency)} door links"
        return f"RoomsLayer({len(self.rooms)} rooms, {k}, source={self.source!r})"


def _pairs(adjacency, what):
    if adjacency is None:
        return None
    if isinstance(adjacency, pd.DataFrame):
        cols = [_find_column(adjacency, c, c) for c in ("room_a", "room_b")]
        if None in cols:
            raise FormatError(f"the {what} needs fields room_a and room_b")
        arr = adjacency[cols].to_numpy()
    else:
        arr = np.asarray(adjacency)
    arr = np.asarray(arr, dtype=np.int64).reshape(-1, 2)
    return np.unique(np.sort(arr, axis=1), axis=0)


def rooms_layer(rooms, adjacency=None, *, id_field="room_id", source="<in memory>", checksum=None):
    """A :class:`RoomsLayer` from a polygon GeoDataFrame and optional door adjacency.

    Parameters
    ----------
    rooms : geopandas.GeoDataFrame
        Polygons with an integer id field ``id_field``.
    adjacency : DataFrame with room_a, room_b, or array (k, 2), optional
        Rooms joined through a door (the ``adjacency`` layer of ``indoortopo rooms``).
    """
    if not isinstance(rooms, gpd.GeoDataFrame):
        raise ArgumentError(f"rooms must be a GeoDataFrame of polygons, got {type(rooms).__name__}")
    if len(rooms) == 0:
        raise FormatError(f"the room layer {source} is empty")
    idc = _find_column(rooms, id_field, "room id")
    if idc is None:
        raise FormatError(f"the room layer {source} has no field {id_field!r}; its fields are "
                          f"{', '.join(map(str, rooms.columns))} (give id_field=... / --room-id)")
    ids = pd.to_numeric(rooms[idc], errors="coerce")
    if ids.isna().any() or (ids != ids.round()).any():
        raise FormatError(f"field {idc!r} of the room layer {source} must hold integer room ids")
    ids = ids.to_numpy().astype(np.int64)
    if len(np.unique(ids)) != len(ids):
        raise FormatError(f"field {idc!r} of the room layer {source} has repeated ids; room ids "
                          "must be unique")
    if (ids <= 0).any():
        raise FormatError(f"room ids in {source} must be >= 1 (0 means 'no room' here)")
    kinds = set(rooms.geom_type.dropna())
    if not kinds or not kinds <= {"Polygon", "MultiPolygon"}:
        raise FormatError(f"the room layer {source} must hold polygons, got {', '.join(sorted(map(str, kinds))) or 'no geometry'}")
    gdf = gpd.GeoDataFrame({"room_id": ids}, geometry=list(rooms.geometry), crs=rooms.crs)
    gdf = gdf.sort_values("room_id").reset_index(drop=True)
    pairs = _pairs(adjacency, f"adjacency of {source}")
    if checksum is None:
        import hashlib
        h = hashlib.sha256()
        for i, g in zip(gdf["room_id"], gdf.geometry):
            h.update(int(i).to_bytes(8, "little", signed=True))
            h.update(g.wkb)
        checksum = h.hexdigest()
    return RoomsLayer(rooms=gdf, adjacency=pairs, source=source, checksum=checksum)


def read_rooms(path, *, layer=None, id_field="room_id"):
    """Read a room layer and its door adjacency.

    Parameters
    ----------
    path : str or os.PathLike
        GeoPackage of ``indoortopo rooms`` (layers ``rooms`` and
        ``adjacency``), or a room shapefile (``x_rooms.shp`` finds
        ``x_adjacency.shp`` beside it), or a folder of shapefiles.
    layer : str, optional
        Room layer name in a multi-layer file (default ``rooms``).
    id_field : str
        Room id field.

    Returns
    -------
    RoomsLayer
        Without an adjacency layer ``adjacency`` is None (the share of
        errors in door-adjacent rooms is then not reported).
    """
    p = io.existing_path(path, "room layer")
    adjacency = None
    if p.is_dir() or p.suffix.lower() == ".shp":
        rooms_path = p / "rooms.shp" if p.is_dir() else p
        if not rooms_path.is_file():
            raise FormatError(f"no rooms.shp in the folder {p}; give the room shapefile itself")
        stem = rooms_path.stem
        prefix = stem[: -len("rooms")] if stem.endswith("rooms") else None
        rooms = _read_layer(rooms_path, what="room layer")
        if prefix is not None and (rooms_path.parent / f"{prefix}adjacency.shp").is_file():
            adjacency = _read_layer(rooms_path.parent / f"{prefix}adjacency.shp", what="adjacency layer")
        checksum = io.dataset_checksum(rooms_path)
    else:
        names = io.list_layers(p, what="room layer")
        name = io.choose_layer(p, names, layer, preferred="rooms", what="room layer",
                               option="layer=... / --rooms-layer")
        rooms = _read_layer(p, name, what="room layer")
        if "adjacency" in names and name != "adjacency":
            adjacency = _read_layer(p, "adjacency", what="adjacency layer")
        checksum = io.dataset_checksum(p)
    return rooms_layer(rooms, adjacency, id_field=id_field, source=str(p), checksum=checksum)


def _as_rooms(rooms):
    if isinstance(rooms, RoomsLayer):
        return rooms
    if isinstance(rooms, gpd.GeoDataFrame):
        return rooms_layer(rooms)
    if isinstance(rooms, (str, os.PathLike)):
        return read_rooms(rooms)
    raise ArgumentError(f"rooms must be a RoomsLayer, a GeoDataFrame or a path, got {type(rooms).__name__}")


# ---------------------------------------------------------------------------
# Labelling
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class LabelledFingerprints:
    """Fingerprints inside rooms with their room, and those outside every room.

    Attributes
    ----------
    fingerprints : Fingerprints
        The points inside a room.
    room : ndarray of int64, shape (n,)
        Room id of each of them.
    outside : Fingerprints
        The points outside every room (left out of training; listed in the report).
    rooms : RoomsLayer
    """

    fingerprints: Fingerprints
    room: np.ndarray
    outside: Fingerprints
    rooms: RoomsLayer

    def __len__(self):
        return len(self.fingerprints)


def _points_in_crs(xy, crs, rooms):
    """GeoDataFrame of points in the rooms' CRS (reprojected when both CRSs are known)."""
    pts = gpd.GeoDataFrame({"_i": np.arange(len(xy))}, geometry=[Point(p) for p in xy], crs=crs)
    if rooms.crs is None or crs is None:
        return pts.set_crs(rooms.crs, allow_override=True) if rooms.crs is not None else pts
    if pts.crs == rooms.crs:
        return pts
    try:
        return pts.to_crs(rooms.crs)
    except Exception as exc:
        raise FormatError(f"the fingerprints' CRS cannot be transformed to the rooms' CRS: {exc}; "
                          "give the fingerprints in the rooms' CRS") from None


def _room_at(points, rooms):
    """Room id at each point (0 outside); points on shared edges go to the lowest id.

    Point-in-polygon by bounding box then exact test (shapely 2 vectorised,
    shapely 1.8 prepared geometries), so no spatial index package is needed.
    """
    import shapely
    x, y = points.geometry.x.to_numpy(), points.geometry.y.to_numpy()
    out = np.zeros(len(points), dtype=np.int64)
    vectorised = hasattr(shapely, "intersects_xy")
    if not vectorised:
        from shapely.prepared import prep
    # rooms sorted by id: a point already labelled keeps the lowest id
    for rid, geom in zip(rooms.rooms["room_id"].to_numpy(), rooms.rooms.geometry):
        if geom is None or geom.is_empty:
            continue
        x0, y0, x1, y1 = geom.bounds
        cand = np.flatnonzero((out == 0) & (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1))
        if not len(cand):
            continue
        if vectorised:
            hit = shapely.intersects_xy(geom, x[cand], y[cand])
        else:
            pg = prep(geom)
            hit = np.array([pg.intersects(Point(x[i], y[i])) for i in cand], dtype=bool)
        out[cand[hit]] = int(rid)
    return out


def label_fingerprints(fingerprints, rooms):
    """Label fingerprints with the room they lie in (spatial join).

    Parameters
    ----------
    fingerprints : Fingerprints
        With positions, all on one floor.
    rooms : RoomsLayer, GeoDataFrame or path

    Returns
    -------
    LabelledFingerprints

    Warns
    -----
    OutsideRoomsWarning
        When some points lie outside every room (they are kept in ``outside``).

    Raises
    ------
    FormatError
        No positions, several floors, or no point inside any room (wrong CRS?).
    """
    rooms = _as_rooms(rooms)
    if not isinstance(fingerprints, Fingerprints):
        raise ArgumentError(f"fingerprints must be Fingerprints, got {type(fingerprints).__name__}")
    fp = fingerprints
    if fp.xy is None:
        raise FormatError(f"the fingerprints ({fp.source}) have no positions, so they cannot be "
                          "labelled with rooms: give point geometries or x/y fields (--x/--y)")
    if fp.floor is not None:
        floors = sorted({str(v) for v in fp.floor})
        if len(floors) > 1:
            raise ArgumentError(f"the fingerprints span the floors {', '.join(floors)}, but a room "
                                "layer is one floor: select one with floor=... (--floor)")
    room = _room_at(_points_in_crs(fp.xy, fp.crs, rooms), rooms)
    inside = room > 0
    if not inside.any():
        b = rooms.rooms.total_bounds
        raise FormatError(
            f"none of the {len(fp)} fingerprints lies in a room of {rooms.source} (rooms span "
            f"x {coord(b[0])}..{coord(b[2])}, y {coord(b[1])}..{coord(b[3])}; points x "
            f"{coord(fp.xy[:, 0].min())}..{coord(fp.xy[:, 0].max())}, y "
            f"{coord(fp.xy[:, 1].min())}..{coord(fp.xy[:, 1].max())}); "
            "check the CRS and the coordinate fields")
    out = fp.subset(~inside)
    if len(out):
        shown = ", ".join(map(str, out.ids[:10])) + (" ..." if len(out) > 10 else "")
        warnings.warn(f"{len(out)} of {len(fp)} fingerprints lie outside every room (ids {shown}); "
                      "they are left out of training", OutsideRoomsWarning, stacklevel=2)
    return LabelledFingerprints(fingerprints=fp.subset(inside), room=_readonly(room[inside]),
                                outside=out, rooms=rooms)
