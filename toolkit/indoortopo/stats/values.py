"""One value per room (:func:`room_values`): events counted by a spatial join, or a field of the rooms."""

import warnings
from dataclasses import dataclass, field as _dc_field

import geopandas as gpd
import numpy as np
import pandas as pd

from ..errors import ArgumentError, FormatError
from .inputs import _check_rooms, _readonly, _rooms_frame, StatsWarning


@dataclass(frozen=True, eq=False)
class RoomValues:
    """One value per room, and how it was obtained.

    Attributes
    ----------
    ids : numpy.ndarray of int64, shape (n,)
        Room ids, in the order of the room layer.
    values : numpy.ndarray of float64, shape (n,)
        The analysed value of each room (count, weighted sum, field value,
        or that per m\\ :sup:`2` when ``per_area``).
    counts : numpy.ndarray of float64, shape (n,) or None
        Events per room (weighted sum with ``weight``); None for a field.
    area : numpy.ndarray of float64, shape (n,)
        Room areas in map units\\ :sup:`2`.
    source : str
        ``"events"`` or ``"field"``.
    field : str or None
        The room field used.
    weight : str or None
        The events' weighting field.
    per_area : bool
    n_events : int
        Events in the layer (with a geometry).
    n_inside : int
        Events that fell in a room.
    outside : numpy.ndarray of int64
        Row positions (0-based, in the events layer) of the events outside
        every room.
    n_no_geometry : int
        Events without geometry (ignored).
    notes : tuple of str
        What the analyst should know (reprojection, points outside rooms);
        each was also issued as a :class:`StatsWarning`.
    events_crs : str or None
        The events' CRS before any reprojection.
    """

    ids: np.ndarray
    values: np.ndarray
    counts: object
    area: np.ndarray
    source: str
    field: object = None
    weight: object = None
    per_area: bool = False
    n_events: int = 0
    n_inside: int = 0
    outside: np.ndarray = _dc_field(default_factory=lambda: _readonly(np.empty(0, np.int64)))
    n_no_geometry: int = 0
    notes: tuple = ()
    events_crs: object = None

    @property
    def n(self):
        """Number of rooms."""
        return len(self.ids)

    @property
    def label(self):
        """Words for the value, e.g. ``events per m2`` or ``field occupancy``."""
        if self.source == "events":
            base = f"sum of {self.weight} over events" if self.weight else "events"
        else:
            base = f"field {self.field}"
        return base + (" per m2" if self.per_area else "")


def _numeric(series, what):
    if not (pd.api.types.is_numeric_dtype(series) and not pd.api.types.is_bool_dtype(series)):
        raise FormatError(f"{what} must be numeric, but it holds {series.dtype} values; "
                          "choose a numeric field or convert it first")
    v = series.to_numpy(dtype=float)
    bad = ~np.isfinite(v)
    return v, bad


def _note(notes, message):
    notes.append(message)
    warnings.warn(message, StatsWarning, stacklevel=4)


def _crs_text(crs):
    if crs is None:
        return None
    try:
        epsg = crs.to_epsg()
    except Exception:
        epsg = None
    return f"EPSG:{epsg}" if epsg else crs.name


def _align_events(events, rooms, notes):
    """Events as points in the rooms' CRS (reprojected and said so)."""
    if events is None:
        raise ArgumentError("give events (a point layer) or field (a numeric room field)")
    geom_name = getattr(events, "_geometry_column_name", None)
    if not isinstance(events, gpd.GeoDataFrame) or geom_name is None or geom_name not in events.columns:
        raise FormatError(
            "the events have no geometry (a table without points); convert them to a point layer "
            "first, e.g. QGIS 'Create points layer from table' or ogr2ogr with -oo X_POSSIBLE_NAMES=x "
            "-oo Y_POSSIBLE_NAMES=y")
    if len(events) == 0:
        raise ArgumentError("the events layer is empty: there is nothing to count; check the file "
                            "or the layer name")
    geoms = events.geometry
    missing = (geoms.isna() | geoms.is_empty).to_numpy()
    if missing.all():
        raise FormatError(f"none of the {len(events)} events has a geometry; convert the table to "
                          "points first (QGIS 'Create points layer from table')")
    kinds = set(geoms[~missing].geom_type)
    if not kinds <= {"Point"}:
        raise FormatError(f"events must be points, got {', '.join(sorted(kinds))}; use centroids "
                          "(QGIS 'Centroids') or explode multipoints first")
    if missing.any():
        _note(notes, f"{int(missing.sum())} of {len(events)} events have no geometry and were ignored")
    crs_r, crs_e = rooms.crs, events.crs
    if crs_r is not None and crs_e is not None and not crs_r == crs_e:
        try:
            moved = events.loc[~missing].to_crs(crs_r)
        except Exception as exc:
            raise ArgumentError(
                f"the events are in {_crs_text(crs_e)} and cannot be reprojected to the rooms' CRS "
                f"({_crs_text(crs_r)}): {exc}; a floorplan without a real CRS needs events in its "
                "own local frame") from None
        _note(notes, f"events were reprojected from {_crs_text(crs_e)} to the rooms' CRS "
                     f"({_crs_text(crs_r)})")
        return moved, missing
    if (crs_r is None) != (crs_e is None):
        who = "events" if crs_e is None else "rooms"
        _note(notes, f"the {who} have no CRS; the events are assumed to be in the same coordinates "
                     "as the rooms")
    return events.loc[~missing], missing


def _point_rooms(xy, geoms, ids):
    """Position of the room containing each point (boundary included), -1 outside.

    A point on the boundary of several rooms goes to the room with the
    smallest id.  (No spatial index needed: Debian's geopandas lacks rtree.)
    """
    import shapely
    from shapely.geometry import Point
    from shapely.prepared import prep

    room_of = np.full(len(xy), -1, dtype=np.int64)
    vectorised = getattr(shapely, "intersects_xy", None)  # shapely >= 2
    for k in np.argsort(ids, kind="stable"):
        g = geoms[k]
        x0, y0, x1, y1 = g.bounds
        cand = np.nonzero((room_of < 0) & (xy[:, 0] >= x0) & (xy[:, 0] <= x1)
                          & (xy[:, 1] >= y0) & (xy[:, 1] <= y1))[0]
        if not len(cand):
            continue
        if vectorised is not None:
            hit = vectorised(g, xy[cand, 0], xy[cand, 1])
        else:
            pg = prep(g)
            hit = np.array([pg.intersects(Point(x, y)) for x, y in xy[cand]], dtype=bool)
        room_of[cand[hit]] = k
    return room_of


def room_values(rooms, events=None, *, field=None, weight=None, per_area=False, id_field="room_id"):
    """One value per room: events counted by spatial join, or a numeric room field.

    Parameters
    ----------
    rooms : geopandas.GeoDataFrame or Mapping
        Room polygons (or the dict of room layers).
    events : geopandas.GeoDataFrame, optional
        Point events.  Reprojected to the rooms' CRS when it differs (with
        a :class:`StatsWarning`).  A point on the boundary of two rooms counts
        for the room with the smaller id; points outside every room are
        counted in ``outside`` and reported, not silently dropped.
    field : str, optional
        Numeric field of the room layer to analyse instead of events.
    weight : str, optional
        Numeric field of the events: each event counts with this weight.
    per_area : bool
        Divide by the room area (a rate per map unit\\ :sup:`2`, i.e. per
        m\\ :sup:`2` in a metric CRS).
    id_field : str

    Returns
    -------
    RoomValues

    Examples
    --------
    >>> import geopandas as gpd
    >>> from shapely.geometry import Point, box
    >>> rooms = gpd.GeoDataFrame({"room_id": [1, 2, 3]},
    ...                          geometry=[box(0, 0, 2, 2), box(2, 0, 4, 2), box(4, 0, 5, 2)])
    >>> ev = gpd.GeoDataFrame(geometry=[Point(1, 1), Point(1.5, 0.5), Point(4.5, 1)])
    >>> room_values(rooms, ev).values
    array([2., 0., 1.])
    >>> room_values(rooms, ev, per_area=True).values
    array([0.5, 0. , 0.5])
    """
    rooms, _, _ = _rooms_frame(rooms)
    ids = _check_rooms(rooms, id_field)
    area = rooms.geometry.area.to_numpy(dtype=float)
    if per_area and not (area > 0).all():
        raise FormatError("per_area needs rooms with a positive area; some rooms have area 0")
    if rooms.crs is not None and rooms.crs.is_geographic and per_area:
        raise ArgumentError("per_area needs a projected CRS (areas in m2), but the rooms are in "
                            f"{_crs_text(rooms.crs)}; reproject the room layer")
    if (events is None) == (field is None):
        raise ArgumentError("give exactly one of events (a point layer) and field (a numeric "
                            "room field)")
    notes = []
    if field is not None:
        if weight is not None:
            raise ArgumentError("weight is a field of the events; it cannot be used with field=")
        if field not in rooms.columns or field == rooms.geometry.name:
            raise ArgumentError(
                f"the room layer has no field {field!r}; its fields are "
                f"{', '.join(c for c in rooms.columns if c != rooms.geometry.name)}")
        v, bad = _numeric(rooms[field], f"room field {field!r}")
        if bad.any():
            raise FormatError(f"room field {field!r} is empty (NULL/NaN) for {int(bad.sum())} "
                              f"room(s) (ids {', '.join(map(str, ids[bad][:10]))}); fill them in "
                              "(e.g. with 0) first")
        values = v / area if per_area else v
        return RoomValues(ids=_readonly(ids), values=_readonly(values), counts=None,
                          area=_readonly(area), source="field", field=field, per_area=bool(per_area))

    pts, missing = _align_events(events, rooms, notes)
    n_events = int(len(events) - missing.sum())
    positions = np.nonzero(~missing)[0]
    if weight is not None:
        if weight not in events.columns or weight == events.geometry.name:
            raise ArgumentError(f"the events have no field {weight!r}; their fields are "
                                f"{', '.join(c for c in events.columns if c != events.geometry.name)}")
        wv, bad = _numeric(events[weight], f"events field {weight!r}")
        wv = wv[positions]
        if bad[positions].any():
            raise FormatError(f"events field {weight!r} is empty (NULL/NaN) for "
                              f"{int(bad[positions].sum())} event(s); fill them in first")
    else:
        wv = np.ones(len(positions))
    xy = np.array([(g.x, g.y) for g in pts.geometry], dtype=float).reshape(-1, 2)
    room_of = _point_rooms(xy, list(rooms.geometry), ids)
    inside = room_of >= 0
    counts = np.bincount(room_of[inside], weights=wv[inside], minlength=len(rooms)).astype(float)
    outside = positions[~inside].astype(np.int64)
    if len(outside):
        _note(notes, f"{len(outside)} of {n_events} events lie outside every room and are not "
                     f"counted (first rows: {', '.join(map(str, outside[:10]))})")
    if not inside.any():
        raise ArgumentError(f"none of the {n_events} events lies in a room; are the events from "
                            "this floor and in the right CRS?")
    values = counts / area if per_area else counts
    return RoomValues(ids=_readonly(ids), values=_readonly(values), counts=_readonly(counts),
                      area=_readonly(area), source="events", weight=weight, per_area=bool(per_area),
                      n_events=n_events, n_inside=int(inside.sum()), outside=_readonly(outside),
                      n_no_geometry=int(missing.sum()), notes=tuple(notes),
                      events_crs=_crs_text(events.crs))
