"""Indoor spatial statistics over rooms: hot spots (Gi*), LISA, Moran's I, Geary's C.

An indoor hot spot is a *room* where many more events (people, detections,
Wi-Fi fixes, incidents) are found than the average room would suggest, among
rooms that are *topologically* close -- joined through a door -- and not a
dense patch of a regular grid.  This module turns a room layer (the
``rooms``/``adjacency`` layers of ``indoortopo rooms``, or any polygon layer)
and a point layer of events into the statistics an analyst needs:

* :func:`room_weights` -- spatial weights between rooms as a
  :class:`libpysal.weights.W`: ``"doors"`` (rooms joined through a door, the
  default), ``"walls"`` (polygons within a distance, i.e. sharing a wall) or
  ``"knn"`` (k nearest room centroids); binary or row-standardised.
* :func:`room_values` -- one value per room: events counted by a spatial join
  (optionally weighted by a field of the points, optionally per m\\ :sup:`2`),
  or a numeric field of the room layer.
* :func:`local_gi` (Getis-Ord Gi*), :func:`local_moran` (LISA) and
  :func:`global_autocorrelation` (Moran's I, Geary's C), computed by esda and
  returned as immutable result objects.
* :func:`hotspots` -- everything at once, with the room layer carrying the
  statistics as fields; :func:`grid_hotspots` -- Gi* on a regular grid over
  the same events, for comparison; :func:`write_hotspots` -- the layer and the
  global statistics table (CSV and JSON).

The HTML report is made by :mod:`indoortopo.report`.

Conventions
-----------
* **Gi*** uses binary weights with the room itself included (Getis & Ord
  1992/1995; the "star" statistic), whatever ``transform`` the weights carry:
  esda's analytical moments assume binary weights, and the permutation
  p-values do not depend on row standardisation.  ``z`` is esda's ``Zs``.
* **p-values.** ``p_norm`` is the analytical (normal) p-value of the z-score,
  two-sided; ``p_sim`` is the conditional-permutation pseudo p-value (one-sided,
  in the direction of the observed value: ``(extreme + 1) / (permutations +
  1)``).  Gi_Bin and the global interpretation use a two-sided ``p`` chosen by
  ``p_values``: ``"normal"`` (the default, as ArcGIS *Hot Spot Analysis* computes
  Gi_Bin) or ``"permutation"`` (``min(1, 2 * p_sim)``).  LISA always uses the
  permutation p-value (as ArcGIS *Cluster and Outlier Analysis* does).
* **Permutations.** ``permutations=None`` (the default) takes 999, or with
  ``fdr=True`` enough for the best-ranked room to pass the Benjamini-Hochberg
  threshold (:func:`permutations_needed`); an explicit number too small for
  that is refused with the number needed.
* **Dead-end rooms.** Under plain door contiguity a room with one door has
  a neighbourhood of two (itself and the corridor behind the door), so a
  quiet corridor dilutes it.  By default (``min_neighbours=2``) a room with
  fewer than two neighbours under ``doors`` or ``walls`` weights also gets
  the room with the nearest centroid one more door away (for a dead-end
  room: the nearest room on its corridor), as ArcGIS's *Generate Spatial
  Weights Matrix* adds neighbours by centroid proximity to contiguity
  weights; rooms with two or more doors keep exactly their door neighbours.
  ``min_neighbours=1`` (or 0) is plain contiguity.  The conditional
  permutation test of Gi* keeps the room's own value fixed and shuffles only
  its neighbours, so it asks "are the rooms around this one busy?"; the
  normal p-value tests the room and its neighbours together.
* **Gi_Bin** is ``+-3`` / ``+-2`` / ``+-1`` for hot/cold spots with
  ``p <= 0.01`` / ``0.05`` / ``0.10`` (99/95/90 % confidence), 0 otherwise;
  with ``fdr=True`` each level's threshold is the Benjamini-Hochberg cut-off at
  that level instead.
* **Islands** (rooms without any neighbour) have no neighbourhood to test.
  They are reported with an :class:`IslandWarning` and left out of every
  statistic (which is computed on the other rooms); their results are defined
  as ``z = 0``, ``p = 1``, ``Gi_Bin = 0``, LISA ``I = 0``, quadrant and
  cluster ``"island"``, never significant.  At least 3 connected rooms are
  needed.
* Room ids are the ``room_id`` field (``id_field``); weights use them as ids.
"""

import contextlib
import math
import os
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from dataclasses import field as _dc_field
from pathlib import Path

import numpy as np
import pandas as pd
import geopandas as gpd
from scipy.spatial import cKDTree

from ._validate import Progress, choice
from .errors import ArgumentError, FormatError, InputFileError

with warnings.catch_warnings():
    # libpysal 4.7 (Debian 12) polls a web page on import and warns when offline.
    warnings.filterwarnings("ignore", message="Remote data sets not available",
                            category=UserWarning)
    import libpysal
    from libpysal.weights import W
    import esda
    from esda.getisord import G_Local

__all__ = [
    "WEIGHTS",
    "IslandWarning",
    "StatsWarning",
    "parse_weights",
    "room_weights",
    "RoomValues",
    "room_values",
    "LocalGi",
    "LocalMoran",
    "GlobalAutocorrelation",
    "GridHotspots",
    "HotspotResult",
    "local_gi",
    "local_moran",
    "global_autocorrelation",
    "grid_hotspots",
    "hotspots",
    "gi_bins",
    "fdr_cutoff",
    "P_VALUES",
    "DEFAULT_MIN_NEIGHBOURS",
    "permutations_needed",
    "write_hotspots",
    "read_room_layers",
    "read_events",
]

#: Kinds of spatial weights between rooms.
WEIGHTS = ("doors", "walls", "knn")

#: Fewest neighbours of a room under contiguity (doors, walls) weights by default.
DEFAULT_MIN_NEIGHBOURS = 2

#: p-values behind Gi_Bin and the global interpretation.
P_VALUES = ("normal", "permutation")

#: Permutations when none are asked for and no FDR threshold needs more.
DEFAULT_PERMUTATIONS = 999

#: Most permutations chosen automatically (beyond: refused with the number needed).
MAX_AUTO_PERMUTATIONS = 99_999

#: Confidence levels of Gi_Bin: (bin, two-sided alpha).
_BIN_LEVELS = ((1, 0.10), (2, 0.05), (3, 0.01))

#: LISA quadrant codes of esda (``Moran_Local.q``) -> labels.
_QUADRANTS = {1: "HH", 2: "LH", 3: "LL", 4: "HL"}

#: Largest regular grid :func:`grid_hotspots` builds.
_MAX_GRID_CELLS = 250_000

_FULLY_CONNECTED = "The weights matrix is not fully connected"


class StatsWarning(UserWarning):
    """Something about the input the analyst should know (reprojection, points outside rooms)."""


class IslandWarning(StatsWarning):
    """Rooms without neighbours in the spatial weights (left out of the statistics)."""


def _readonly(a):
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


@contextlib.contextmanager
def _quiet_libpysal():
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=_FULLY_CONNECTED)
        warnings.filterwarnings("ignore", message=".*disconnected component.*")
        warnings.filterwarnings("ignore", message=".*island.*", category=UserWarning,
                                module="libpysal")
        warnings.filterwarnings("ignore", category=RuntimeWarning, module="esda")
        # esda >= 2.6 announces a change of its default p_sim to two-sided; we keep the
        # directed (folded) p_sim, the only one esda 2.5 has, and double it ourselves.
        warnings.filterwarnings("ignore", message="The alternative hypothesis for conditional",
                                category=DeprecationWarning)
        yield


@contextlib.contextmanager
def _seeded(seed):
    """Seed numpy's global generator for esda code without a ``seed`` option; restore after."""
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


# ---------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------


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
    from . import io  # lazy: io loads rasterio; only reading and writing files need it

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
    from . import io  # lazy: io loads rasterio; only reading and writing files need it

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


# ---------------------------------------------------------------------------
# Weights
# ---------------------------------------------------------------------------


def parse_weights(spec):
    """Parse a weights spec ``doors``, ``walls[:DISTANCE]`` or ``knn:K``.

    Returns
    -------
    dict
        Keyword arguments for :func:`room_weights` (``method`` and
        ``distance`` or ``k``).

    Examples
    --------
    >>> parse_weights("knn:6")
    {'method': 'knn', 'k': 6}
    >>> parse_weights("walls:0.3")
    {'method': 'walls', 'distance': 0.3}
    """
    if not isinstance(spec, str):
        raise ArgumentError(f"weights must be a string like 'doors', 'walls' or 'knn:4', got {spec!r}")
    name, _, arg = spec.strip().lower().partition(":")
    choice(name, WEIGHTS, "weights")
    if name == "doors":
        if arg:
            raise ArgumentError(f"weights 'doors' takes no argument, got {spec!r}")
        return {"method": "doors"}
    if name == "knn":
        try:
            k = int(arg)
        except ValueError:
            raise ArgumentError(f"weights knn needs the number of neighbours, e.g. 'knn:4'; got {spec!r}") from None
        return {"method": "knn", "k": k}
    if not arg:
        return {"method": "walls"}
    try:
        return {"method": "walls", "distance": float(arg)}
    except ValueError:
        raise ArgumentError(f"weights walls:DISTANCE needs a number in map units, got {spec!r}") from None


def _rooms_frame(rooms):
    """(rooms GeoDataFrame, adjacency or None, doors or None) from the accepted inputs."""
    if isinstance(rooms, Mapping):
        if "rooms" not in rooms or rooms["rooms"] is None:
            raise ArgumentError("rooms is a mapping without a 'rooms' layer; pass the room "
                                "GeoDataFrame or the dict of indoortopo.vector.room_layers")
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


def _doors_pairs(adjacency, ids):
    """Undirected room pairs (a, b) from an adjacency layer / table / Rooms object."""
    if adjacency is None:
        raise ArgumentError(
            "doors weights need the room adjacency (which rooms share a door), and none was "
            "given: 'indoortopo rooms PLAN -o ROOMS.gpkg' writes it as the layer 'adjacency' "
            "(fields room_a, room_b) beside 'rooms' -- use that GeoPackage, pass "
            "adjacency=<that layer or the Rooms result>, or choose weights 'walls' or 'knn:K'")
    if hasattr(adjacency, "doors") and hasattr(adjacency.doors, "room_a"):
        a, b = np.asarray(adjacency.doors.room_a), np.asarray(adjacency.doors.room_b)
    else:
        cols = getattr(adjacency, "columns", ())
        if "room_a" not in cols or "room_b" not in cols:
            raise FormatError(
                "the adjacency layer needs the fields room_a and room_b (as written by "
                f"'indoortopo rooms'); it has {', '.join(map(str, cols)) or 'no fields'}")
        a = pd.to_numeric(adjacency["room_a"], errors="coerce").to_numpy()
        b = pd.to_numeric(adjacency["room_b"], errors="coerce").to_numpy()
    known = set(ids.tolist())
    pairs = set()
    unknown = 0
    for x, y in zip(a, b):
        if x != x or y != y:
            unknown += 1
            continue
        x, y = int(x), int(y)
        if x == y:
            continue
        if x not in known or y not in known:
            unknown += 1
            continue
        pairs.add((min(x, y), max(x, y)))
    if unknown:
        warnings.warn(f"{unknown} adjacency record(s) name rooms that are not in the room layer; "
                      "they were ignored (is the adjacency from the same rooms run?)",
                      StatsWarning, stacklevel=3)
    return pairs


def _walls_pairs(rooms, ids, distance):
    geoms = list(rooms.geometry)
    b = np.array([g.bounds for g in geoms])
    pairs = set()
    for i in range(len(geoms)):
        near = np.nonzero((b[i + 1:, 0] <= b[i, 2] + distance) & (b[i + 1:, 2] >= b[i, 0] - distance)
                          & (b[i + 1:, 1] <= b[i, 3] + distance)
                          & (b[i + 1:, 3] >= b[i, 1] - distance))[0] + i + 1
        for j in near:
            if geoms[i].distance(geoms[j]) <= distance:
                pairs.add((int(ids[i]), int(ids[j])))
    return pairs


def _extend_neighbours(neighbors, min_neighbours, xy):
    """Neighbours through more doors for rooms with fewer than ``min_neighbours`` neighbours.

    ``neighbors`` maps a room id to its (order-1) neighbour ids and is not
    modified.  A room with at least one but fewer than ``min_neighbours``
    neighbours gets the rooms of order 2 (two doors away), then 3, ... until
    it has ``min_neighbours`` or its connected part of the graph is
    exhausted.  Of the last order, the rooms with the nearest centroids
    (``xy``: id -> (x, y)) are taken, as many as needed; rooms at the same
    distance as the last one taken come too.  Rooms with enough neighbours,
    and islands, keep theirs.
    The result is not symmetric: a dead-end room has rooms of its corridor
    as neighbours, they keep their own doors.
    """
    out = {}
    for i, first in neighbors.items():
        if not first or len(first) >= min_neighbours:
            out[i] = sorted(first)
            continue
        seen = {i, *first}
        frontier = set(first)
        while len(seen) - 1 < min_neighbours and frontier:
            frontier = {j for f in frontier for j in neighbors[f]} - seen
            need = min_neighbours - (len(seen) - 1)
            if len(frontier) > need:
                d = {j: math.hypot(xy[j][0] - xy[i][0], xy[j][1] - xy[i][1]) for j in frontier}
                cut = sorted(d.values())[need - 1]
                frontier = {j for j in frontier if d[j] <= cut}
            seen |= frontier
        seen.discard(i)
        out[i] = sorted(seen)
    return out


def _check_min_neighbours(min_neighbours):
    """``min_neighbours`` as an int (None: the default), or an ArgumentError."""
    if min_neighbours is None:
        return DEFAULT_MIN_NEIGHBOURS
    if isinstance(min_neighbours, bool) or not isinstance(min_neighbours, (int, np.integer)) \
            or min_neighbours < 0:
        raise ArgumentError(f"min_neighbours must be an integer >= 0 (0 or 1: the rooms joined "
                            f"through a door only), got {min_neighbours!r}")
    return int(min_neighbours)


def _w_from(neighbors, ids, transform):
    with _quiet_libpysal():
        w = W({i: list(neighbors[i]) for i in ids}, {i: [1.0] * len(neighbors[i]) for i in ids},
              id_order=list(ids), silence_warnings=True)
        w.transform = transform
    return w


def _warn_islands(w, what="room"):
    islands = list(w.islands)
    if islands:
        shown = ", ".join(map(str, islands[:20])) + (" ..." if len(islands) > 20 else "")
        warnings.warn(
            f"{len(islands)} {what}(s) have no neighbour in these weights (islands: {shown}); "
            "they are left out of the statistics and get z = 0, p = 1, Gi_Bin = 0 and the LISA "
            "class 'island'", IslandWarning, stacklevel=3)


def room_weights(rooms, *, method="doors", adjacency=None, distance=0.5, k=4, transform="r",
                 id_field="room_id", min_neighbours=None):
    """Spatial weights between rooms as a libpysal ``W`` keyed by room id.

    Parameters
    ----------
    rooms : geopandas.GeoDataFrame or Mapping
        Room polygons with an integer ``id_field`` (default ``room_id``; rows
        are numbered 1..n when the layer has no ``room_id``), or the dict of
        :func:`indoortopo.vector.room_layers` / :func:`read_room_layers`
        (whose ``adjacency`` is then used for ``doors``).
    method : {"doors", "walls", "knn"}
        ``doors``: rooms joined through at least one door (the adjacency's
        ``room_a``/``room_b``).  ``walls``: rooms whose polygons are at most
        ``distance`` map units apart (i.e. they share a wall of at most that
        thickness).  ``knn``: the ``k`` rooms with the nearest centroids (not
        symmetric).
    adjacency : GeoDataFrame, DataFrame or indoortopo.rooms.Rooms, optional
        The door adjacency for ``doors`` (fields ``room_a``, ``room_b``).
    distance : float
        Largest gap between two rooms' polygons for ``walls``, map units
        (default 0.5, i.e. walls up to 50 cm in a metric CRS).
    k : int
        Neighbours per room for ``knn`` (1 <= k < number of rooms).
    transform : {"r", "b"}
        Row-standardised (``"r"``, the default) or binary (``"b"``) weights.
    id_field : str
        Room id field.
    min_neighbours : int, optional
        Fewest neighbours of a room under ``doors`` and ``walls`` weights
        (default :data:`DEFAULT_MIN_NEIGHBOURS`, 2).  A room with fewer (a
        dead-end room with one door) also gets the rooms one more door away,
        those with the nearest centroids first, until it has that many (or its
        connected part of the floor is exhausted); see :func:`_extend_neighbours`.
        Rooms with enough door neighbours keep exactly those.  0 or 1: plain
        contiguity.  Ignored by ``knn``.  As ArcGIS's *Generate Spatial
        Weights Matrix* does for contiguity with *Number of Neighbors*, but
        only through doors.

    Returns
    -------
    libpysal.weights.W
        Ids are the room ids, ``id_order`` the order of the room layer.  The
        inputs are never modified.  With ``min_neighbours`` > 1 the weights
        are not symmetric where a room got extra neighbours (a dead-end room
        has a room of its corridor as neighbour, not the other way round).

    Warns
    -----
    IslandWarning
        When rooms have no neighbour (``W.islands``).

    References
    ----------
    .. [1] ArcGIS Pro, warning 000718 (Generate Spatial Weights Matrix, contiguity with a
       minimum Number of Neighbors: "the nearest noncontiguous neighbors were also used",
       by feature centroids). https://pro.arcgis.com/en/pro-app/latest/tool-reference/
       tool-errors-and-warnings/001001-010000/tool-errors-and-warnings-00701-00725-000718.htm
    .. [2] ArcGIS 10.0, Generate Spatial Weights Matrix: "ensure that all features have at
       least 1 neighbor (8 neighbors is ideal)".
       https://help.arcgis.com/en/arcgisdesktop/10.0/help/005p/005p00000020000000.htm

    Examples
    --------
    >>> import geopandas as gpd, pandas as pd
    >>> from shapely.geometry import box
    >>> rooms = gpd.GeoDataFrame({"room_id": [1, 2, 3]},
    ...                          geometry=[box(0, 0, 1, 1), box(1.2, 0, 2, 1), box(2.2, 0, 3, 1)])
    >>> w = room_weights(rooms, adjacency=pd.DataFrame({"room_a": [1, 2], "room_b": [2, 3]}))
    >>> w.neighbors[2], w.weights[2]
    ([1, 3], [0.5, 0.5])
    >>> room_weights(rooms, method="walls", distance=0.3, transform="b").neighbors[1]
    [2, 3]
    >>> room_weights(rooms, method="walls", distance=0.3, min_neighbours=1).neighbors[1]
    [2]
    """
    rooms, layers_adjacency, _ = _rooms_frame(rooms)
    choice(method, WEIGHTS, "method")
    min_neighbours = _check_min_neighbours(min_neighbours)
    transform = str(transform).lower()
    choice(transform, ("r", "b"), "transform")
    ids = _check_rooms(rooms, id_field)
    neighbors = {int(i): set() for i in ids}
    if method == "doors":
        pairs = _doors_pairs(adjacency if adjacency is not None else layers_adjacency, ids)
    elif method == "walls":
        if isinstance(distance, bool) or not isinstance(distance, (int, float, np.number)) \
                or not math.isfinite(distance) or distance < 0:
            raise ArgumentError(f"distance must be a number >= 0 in map units, got {distance!r}")
        pairs = _walls_pairs(rooms, ids, float(distance))
    else:
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k < len(ids):
            raise ArgumentError(f"k must be an integer from 1 to {len(ids) - 1} (rooms - 1), got {k!r}")
        pts = np.array([(c.x, c.y) for c in rooms.geometry.centroid])
        _, idx = cKDTree(pts).query(pts, k=int(k) + 1)
        for i, row in enumerate(idx):
            neighbors[int(ids[i])] = [int(ids[j]) for j in row if j != i][:int(k)]
        pairs = None
    if pairs is not None:
        for a, b in pairs:
            neighbors[a].add(b)
            neighbors[b].add(a)
        neighbors = {i: sorted(v) for i, v in neighbors.items()}
        if any(0 < len(v) < min_neighbours for v in neighbors.values()):
            xy = {int(r): (c.x, c.y) for r, c in zip(ids, (g.centroid for g in rooms.geometry))}
            neighbors = _extend_neighbours(neighbors, min_neighbours, xy)
    w = _w_from(neighbors, [int(i) for i in ids], transform)
    _warn_islands(w)
    return w


def _describe_weights(w):
    t = {"R": "row-standardised", "B": "binary"}.get(str(w.transform).upper(), str(w.transform))
    links = sum(len(v) for v in w.neighbors.values())
    return (f"{w.n} rooms, {links} directed links, {t}, mean {links / w.n:.2f} neighbours, "
            f"{len(w.islands)} island(s)")


# ---------------------------------------------------------------------------
# Values
# ---------------------------------------------------------------------------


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


# ---------------------------------------------------------------------------
# Statistics
# ---------------------------------------------------------------------------


def fdr_cutoff(p, alpha):
    """Benjamini-Hochberg cut-off: the largest ``p_(k) <= alpha * k / m``, or -1 if none.

    A p-value is significant after FDR correction when ``p <= fdr_cutoff(p, alpha)``
    (the same rule as :func:`esda.fdr`).

    Examples
    --------
    >>> float(fdr_cutoff([0.001, 0.01, 0.03, 0.5], 0.05))
    0.03
    >>> float(fdr_cutoff([0.2, 0.5], 0.05))
    -1.0
    """
    p = np.sort(np.asarray(p, dtype=float).ravel())
    m = len(p)
    if m == 0:
        return -1.0
    ok = np.nonzero(p <= alpha * np.arange(1, m + 1) / m)[0]
    return float(p[ok[-1]]) if len(ok) else -1.0


def format_p(p):
    """A p-value as the report's tables print it (3 decimals; 3 digits below 0.001).

    >>> format_p(0.99178), format_p(0.0004321), format_p(6e-13)
    ('0.992', '0.000432', '6e-13')
    """
    p = float(p)
    return f"{p:.3g}" if abs(p) < 1e-3 and p != 0 else f"{p:.3f}"


def gi_bins(z, p, *, fdr=False):
    """Gi_Bin confidence classes: +-3/+-2/+-1 for p <= 0.01/0.05/0.10 (two-sided), else 0.

    Examples
    --------
    >>> gi_bins([3.0, -2.1, 1.7, 0.2], [0.003, 0.04, 0.09, 0.8]).tolist()
    [3, -2, 1, 0]
    """
    z = np.asarray(z, dtype=float)
    p = np.asarray(p, dtype=float)
    bins = np.zeros(len(z), dtype=np.int8)
    for level, alpha in _BIN_LEVELS:
        cut = fdr_cutoff(p, alpha) if fdr else alpha
        sig = p <= cut
        bins[sig] = (level * np.sign(z[sig])).astype(np.int8)
    return bins


def permutations_needed(n, alpha):
    """Fewest permutations whose smallest two-sided p-value passes FDR for the best of ``n``.

    With ``P`` permutations the smallest two-sided pseudo p-value is
    ``2 / (P + 1)``; the Benjamini-Hochberg threshold of the best-ranked of
    ``n`` tests at level ``alpha`` is ``alpha / n``.  Below this number no
    room can be significant after FDR correction, however extreme.

    Examples
    --------
    >>> permutations_needed(88, 0.05), permutations_needed(88, 0.01)
    (3519, 17599)
    """
    return max(1, int(math.ceil(2.0 * n / alpha - 1e-9)) - 1)


def _round_up(p):
    """Round a number of permutations up to ...999 (999, 3999, 17999)."""
    return int(math.ceil((p + 1) / 1000.0)) * 1000 - 1


def _resolve_permutations(permutations, n, fdr, *, what, levels):
    """The permutations to use, and whether FDR at ``levels`` can be reached.

    ``permutations=None`` picks :data:`DEFAULT_PERMUTATIONS`, or with FDR enough
    for the strictest level in ``levels`` (or the loosest, when the strictest
    needs more than :data:`MAX_AUTO_PERMUTATIONS`).  Returns ``(permutations,
    unreachable levels)``; raises when even the loosest level is unreachable.
    """
    levels = sorted(levels)  # strict first
    if permutations is not None:
        if not fdr:
            return permutations, []
        short = [a for a in levels if permutations < permutations_needed(n, a)]
        if short and short[-1] == levels[-1]:
            need = permutations_needed(n, levels[-1])
            raise ArgumentError(
                f"{what} with FDR over {n} rooms: with {permutations} permutations the smallest "
                f"two-sided p-value is {2.0 / (permutations + 1):.2g}, above the FDR threshold "
                f"{levels[-1] / n:.2g} of the best room at {levels[-1]:g}, so no room could ever "
                f"be significant; use at least {need} permutations (permutations= / "
                "--permutations / Permutations), leave the number to be chosen automatically, or "
                "use normal p-values (p_values='normal' / --p-values normal)")
        return permutations, short
    if not fdr:
        return DEFAULT_PERMUTATIONS, []
    for k, a in enumerate(levels):
        need = _round_up(max(DEFAULT_PERMUTATIONS, permutations_needed(n, a)))
        if need <= MAX_AUTO_PERMUTATIONS:
            return need, levels[:k]
    need = permutations_needed(n, levels[-1])
    raise ArgumentError(
        f"{what} with FDR over {n} rooms needs at least {need} permutations (more than the "
        f"{MAX_AUTO_PERMUTATIONS} chosen automatically); give permutations={need} "
        f"(--permutations {need}) if you can wait, or use normal p-values "
        "(p_values='normal' / --p-values normal)")


def _warn_unreachable(short, permutations, n, what):
    if short:
        need = permutations_needed(n, short[0])
        warnings.warn(
            f"{what}: with {permutations} permutations and FDR over {n} rooms no room can reach "
            f"the {100 * (1 - short[0]):.0f} % level (p <= {short[0]:g}); use at least {need} "
            "permutations for it", StatsWarning, stacklevel=3)


def _check_stats_options(permutations, seed, *, auto=True):
    if permutations is None and auto:
        pass
    elif isinstance(permutations, bool) or not isinstance(permutations, (int, np.integer)) \
            or permutations < 0:
        raise ArgumentError(f"permutations must be an integer >= 0 (999 is usual), got {permutations!r}")
    else:
        permutations = int(permutations)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ArgumentError(f"seed must be an integer >= 0, got {seed!r}")
    return permutations, int(seed)


def _check_p_values(p_values):
    choice(p_values, P_VALUES, "p_values")
    return p_values


def _prepare(values, w):
    """(y over w.id_order, ids, island mask, copy of w without islands, y without islands)."""
    if not isinstance(w, W):
        raise ArgumentError(f"w must be a libpysal.weights.W, got {type(w).__name__}")
    order = list(w.id_order)
    if isinstance(values, RoomValues):
        pos = {int(i): k for k, i in enumerate(values.ids)}
        missing = [i for i in order if int(i) not in pos]
        if missing or len(pos) != len(order):
            raise ArgumentError("the values and the weights are for different rooms; build both "
                                "from the same room layer")
        y = np.asarray(values.values, dtype=float)[[pos[int(i)] for i in order]]
    else:
        y = np.asarray(values, dtype=float).ravel()
        if len(y) != len(order):
            raise ArgumentError(f"values has {len(y)} entries but the weights have {len(order)} "
                                "rooms; give one value per room in w.id_order")
    if not np.isfinite(y).all():
        raise ArgumentError("values must be finite numbers (no NaN or infinity)")
    island = np.array([len(w.neighbors[i]) == 0 for i in order])
    keep = [i for i, isl in zip(order, island) if not isl]
    if len(keep) < 3:
        raise ArgumentError(f"only {len(keep)} room(s) have neighbours in these weights; the "
                            "statistics need at least 3 connected rooms (try other weights, e.g. "
                            "'walls' or 'knn:K')")
    with _quiet_libpysal():
        sub = W({i: list(w.neighbors[i]) for i in keep},
                {i: list(w.weights[i]) for i in keep}, id_order=keep, silence_warnings=True)
    return y, np.asarray(order), island, sub, y[~island]


def _positions(w):
    """Neighbour positions (in ``w.id_order``) and weights of each row of ``w``."""
    pos = {i: k for k, i in enumerate(w.id_order)}
    nbs = [np.array([pos[j] for j in w.neighbors[i]], dtype=np.int64) for i in w.id_order]
    wts = [np.asarray(w.weights[i], dtype=float) for i in w.id_order]
    return nbs, wts


#: Largest (rooms x permutations x neighbours) block held in memory at once.
_CHUNK = 4_000_000


def _conditional_p(y, nbs, wts, factor, permutations, seed):
    """Conditional randomisation of local statistics (the algorithm of esda's ``crand``).

    For room ``i`` the observed statistic is ``factor[i] * (w_i . y[neighbours])``; it is
    compared with the same sum over ``permutations`` random sets of ``k_i`` other rooms
    (room ``i`` itself is never drawn).  All rooms share one matrix of random draws, as
    in esda.  Returns the pseudo p-value of the tail the observed value lies in,
    ``(min(upper, lower) + 1) / (P + 1)`` with ``upper`` = random values >= observed and
    ``lower`` = random values <= observed, and the mean and standard deviation of the
    random values.

    Notes
    -----
    Two deliberate differences from esda's ``crand``:

    * Ties count in both tails.  esda counts ``random >= observed`` and folds with
      ``P - larger``, so a room at the minimum (no events, like all its neighbours)
      gets the smallest possible p-value, i.e. a "significant" cold spot, whenever
      values repeat (counts!).  Without ties both rules give the same p-value.
    * numpy (a seeded ``numpy.random.Generator``) instead of esda's numba kernels,
      which are compiled anew in every process (15-40 s).  The same seed gives the same
      p-values on every stack.
    """
    n = len(y)
    card = np.array([len(nb) for nb in nbs])
    kmax = int(card.max())
    rng = np.random.default_rng(seed)
    draws = np.empty((permutations, kmax), dtype=np.int64)
    for r in range(permutations):
        draws[r] = rng.choice(n - 1, size=kmax, replace=False)
    observed = np.array([factor[i] * float(wts[i] @ y[nbs[i]]) if len(nbs[i]) else 0.0
                         for i in range(n)])
    extreme = np.full(n, float(permutations))
    mean = np.zeros(n)
    std = np.zeros(n)
    for k in np.unique(card):
        if k == 0:
            continue
        members = np.nonzero(card == k)[0]
        idx = draws[:, :k]
        y0, y1 = y[idx], y[np.minimum(idx + 1, n - 1)]   # draw j >= i means room j + 1
        step = max(1, _CHUNK // max(1, permutations * k))
        for c in range(0, len(members), step):
            g = members[c:c + step]
            vals = np.where(idx[None] >= g[:, None, None], y1[None], y0[None])  # (g, P, k)
            wg = np.stack([wts[i] for i in g])
            rnd = np.einsum("gpk,gk->gp", vals, wg) * factor[g][:, None]
            obs = observed[g][:, None]
            tol = 1e-9 * np.maximum(1.0, np.abs(obs))  # same set, other summation order
            upper = (rnd >= obs - tol).sum(axis=1)
            lower = (rnd <= obs + tol).sum(axis=1)
            extreme[g] = np.minimum(upper, lower)
            mean[g] = rnd.mean(axis=1)
            std[g] = rnd.std(axis=1)
    return (extreme + 1.0) / (permutations + 1.0), mean, std


def _copy_w(w):
    with _quiet_libpysal():
        return W({i: list(w.neighbors[i]) for i in w.id_order},
                 {i: list(w.weights[i]) for i in w.id_order}, id_order=list(w.id_order),
                 silence_warnings=True)


def _binary(w):
    with _quiet_libpysal():
        b = W({i: list(w.neighbors[i]) for i in w.id_order},
              {i: [1.0] * len(w.neighbors[i]) for i in w.id_order}, id_order=list(w.id_order),
              silence_warnings=True)
    return b


def _fill(island, sub_values, fill, dtype=float):
    out = np.full(len(island), fill, dtype=dtype)
    out[~island] = sub_values
    return _readonly(out)


@dataclass(frozen=True, eq=False)
class LocalGi:
    """Local Getis-Ord Gi* per room.

    Attributes
    ----------
    ids : numpy.ndarray, shape (n,)
        Room ids (``w.id_order``).
    g : numpy.ndarray, shape (n,)
        Gi* statistic (share of the total in the room and its neighbours).
    z : numpy.ndarray, shape (n,)
        Analytical z-score (esda ``Zs``); > 0 hotter than average.
    p_norm : numpy.ndarray, shape (n,)
        Two-sided analytical p-value of ``z``.
    p_sim : numpy.ndarray, shape (n,)
        Conditional-permutation pseudo p-value (esda ``p_sim``, one-sided; the
        room's own value held fixed); NaN without permutations.
    p : numpy.ndarray, shape (n,)
        The two-sided p-value used for ``bin`` (see ``p_values``).
    bin : numpy.ndarray of int8, shape (n,)
        Gi_Bin, -3..3.
    island : numpy.ndarray of bool, shape (n,)
    permutations, seed : int
    fdr : bool
    p_values : {"normal", "permutation"}
    """

    ids: np.ndarray
    g: np.ndarray
    z: np.ndarray
    p_norm: np.ndarray
    p_sim: np.ndarray
    p: np.ndarray
    bin: np.ndarray
    island: np.ndarray
    permutations: int
    seed: int
    fdr: bool
    p_values: str

    def hot(self, level=2):
        """Ids of hot spots with ``Gi_Bin >= level`` (2 = 95 % confidence)."""
        return self.ids[self.bin >= level]

    def cold(self, level=2):
        """Ids of cold spots with ``Gi_Bin <= -level``."""
        return self.ids[self.bin <= -level]


def local_gi(values, w, *, permutations=None, seed=0, fdr=False, p_values="normal"):
    """Local Getis-Ord Gi* (``star=True``) with z-scores, p-values and Gi_Bin.

    Parameters
    ----------
    values : RoomValues or array_like, shape (n,)
        Non-negative values (an array is in ``w.id_order``).
    w : libpysal.weights.W
        Spatial weights (not modified; Gi* uses them as binary weights with
        each room's own value included).
    permutations : int, optional
        Conditional permutations for ``p_sim`` (0: analytical only).  None
        (the default): 999, or with ``p_values="permutation"`` and ``fdr``
        enough for the 99 % class (at most :data:`MAX_AUTO_PERMUTATIONS`).
    seed : int
        Seed of the permutations (same seed, same p-values).
    fdr : bool
        Benjamini-Hochberg False Discovery Rate correction of Gi_Bin.
    p_values : {"normal", "permutation"}
        p-value behind Gi_Bin: the normal p-value of the z-score (the
        default, as ArcGIS's Gi_Bin) or the two-sided permutation p-value
        ``min(1, 2 * p_sim)``.

    Returns
    -------
    LocalGi

    Raises
    ------
    ArgumentError
        With ``p_values="permutation"`` and ``fdr``, when ``permutations`` is
        too small for any room to be significant (the message gives the number
        needed).

    Notes
    -----
    ``z`` is ``(sum_j w_ij x_j - xbar W_i) / (s sqrt((n S_1i - W_i^2) / (n - 1)))``
    over the room and its neighbours (Ord & Getis 1995, eq. 14), its normal
    p-value two-sided.  The permutation p-value holds the room's own value
    fixed and shuffles its neighbours (conditional randomisation, Anselin
    1995), so it tests the neighbours only: a busy dead-end room beside a
    quiet corridor is not significant by it.

    References
    ----------
    .. [1] Ord, J. K., Getis, A. (1995). Local spatial autocorrelation statistics:
       distributional issues and an application. Geographical Analysis 27(4),
       286-306. https://doi.org/10.1111/j.1538-4632.1995.tb00912.x

    Examples
    --------
    A 6 x 6 block of rooms (rook contiguity) with four busy rooms in the middle:

    >>> from libpysal.weights import lat2W
    >>> y = [30.0 if i in (14, 15, 20, 21) else 1.0 for i in range(36)]
    >>> gi = local_gi(y, lat2W(6, 6), seed=1)
    >>> bool((gi.bin[[14, 15, 20, 21]] > 0).all()), gi.bin[[0, 5, 30, 35]].tolist()
    (True, [0, 0, 0, 0])
    """
    permutations, seed = _check_stats_options(permutations, seed)
    _check_p_values(p_values)
    if p_values == "permutation" and permutations == 0:
        raise ArgumentError("p_values='permutation' needs permutations > 0; use p_values='normal' "
                            "for analytical p-values only")
    y, ids, island, sub, ys = _prepare(values, w)
    if (ys < 0).any():
        raise ArgumentError("Gi* needs non-negative values (counts, rates, amounts); shift or "
                            "choose another field")
    if ys.sum() <= 0:
        raise ArgumentError("all values are 0 in the connected rooms; Gi* has nothing to compare")
    if np.ptp(ys) == 0:
        raise ArgumentError("all rooms have the same value; there is no hot or cold spot to find")
    by_perm = p_values == "permutation"
    permutations, short = _resolve_permutations(
        permutations, len(ys), fdr and by_perm, what="Gi* with permutation p-values",
        levels=(0.01, 0.05))  # the 99 % and 95 % classes
    _warn_unreachable(short, permutations, len(ys), "Gi* with permutation p-values")
    binary = _binary(sub)
    with _quiet_libpysal():
        g = G_Local(ys, binary, transform="B", permutations=0, star=True, n_jobs=1)
    z = np.asarray(g.Zs, dtype=float)
    p_norm = np.minimum(1.0, 2.0 * np.asarray(g.p_norm, dtype=float))
    if permutations:
        nbs, wts = _positions(binary)
        p_sim, _, _ = _conditional_p(ys, nbs, wts, np.ones(len(ys)), permutations, seed)
    else:
        p_sim = np.full(len(ys), np.nan)
    # A room whose neighbourhood (itself included) holds every room has the
    # global total as its local total: it cannot differ from the average, and
    # esda's z is 0/0.  Give it the defined "nothing to see" result.
    whole = ~np.isfinite(z)
    z[whole] = 0.0
    p_norm[whole] = 1.0
    p_sim[whole] = 1.0
    p = np.minimum(1.0, 2.0 * p_sim) if by_perm else p_norm
    bins = gi_bins(z, p, fdr=fdr)
    return LocalGi(ids=_readonly(ids), g=_fill(island, g.Gs, 0.0), z=_fill(island, z, 0.0),
                   p_norm=_fill(island, p_norm, 1.0), p_sim=_fill(island, p_sim, 1.0),
                   p=_fill(island, p, 1.0), bin=_fill(island, bins, 0, np.int8),
                   island=_readonly(island), permutations=permutations, seed=seed, fdr=bool(fdr),
                   p_values=p_values)


@dataclass(frozen=True, eq=False)
class LocalMoran:
    """Local Moran's I (LISA) per room.

    Attributes
    ----------
    ids : numpy.ndarray, shape (n,)
    I : numpy.ndarray, shape (n,)
        Local Moran's I (esda ``Is``).
    z_sim : numpy.ndarray, shape (n,)
        z-score of I against its permutation distribution.
    p_sim : numpy.ndarray, shape (n,)
        Permutation pseudo p-value (esda, one-sided).
    p : numpy.ndarray, shape (n,)
        Two-sided ``min(1, 2 * p_sim)`` used for significance.
    quadrant : numpy.ndarray of str, shape (n,)
        ``HH`` (high value, high neighbours), ``LL``, ``HL`` (high among low:
        an outlier), ``LH``; ``island`` for islands.
    significant : numpy.ndarray of bool, shape (n,)
    cluster : numpy.ndarray of str, shape (n,)
        ``quadrant`` where significant, ``ns`` (not significant) elsewhere,
        ``island`` for islands.
    z : numpy.ndarray, shape (n,)
        Standardised values (for the Moran scatter plot; 0 for islands).
    lag : numpy.ndarray, shape (n,)
        Row-standardised spatial lag of ``z`` (0 for islands).
    alpha : float
    permutations, seed : int
    fdr : bool
    transform : str
    """

    ids: np.ndarray
    I: np.ndarray  # noqa: E741
    z_sim: np.ndarray
    p_sim: np.ndarray
    p: np.ndarray
    quadrant: np.ndarray
    significant: np.ndarray
    cluster: np.ndarray
    z: np.ndarray
    lag: np.ndarray
    island: np.ndarray
    alpha: float
    permutations: int
    seed: int
    fdr: bool
    transform: str

    def counts(self):
        """Number of rooms per cluster class, as a dict."""
        return {c: int((self.cluster == c).sum()) for c in ("HH", "LL", "HL", "LH", "ns", "island")}


def _check_alpha(alpha):
    if isinstance(alpha, bool) or not isinstance(alpha, (int, float, np.number)) or not 0 < alpha < 1:
        raise ArgumentError(f"alpha must be between 0 and 1 (0.05 is usual), got {alpha!r}")
    return float(alpha)


def local_moran(values, w, *, permutations=None, seed=0, fdr=False, alpha=0.05):
    """Local Moran's I (LISA) with quadrants HH/LL/HL/LH and significance.

    Parameters
    ----------
    values : RoomValues or array_like, shape (n,)
    w : libpysal.weights.W
        Used with its own ``transform`` (row-standardised or binary); not
        modified.
    permutations : int, optional
        Conditional permutations (> 0).  None (the default): 999, or with
        ``fdr`` enough for the best room to pass the FDR threshold at
        ``alpha`` (at most :data:`MAX_AUTO_PERMUTATIONS`).
    seed : int
    fdr : bool
        Benjamini-Hochberg correction of the significance.
    alpha : float
        Two-sided significance level (default 0.05).

    Returns
    -------
    LocalMoran

    Examples
    --------
    >>> from libpysal.weights import lat2W
    >>> y = [30.0 if i in (14, 15, 20, 21) else 1.0 for i in range(36)]
    >>> lisa = local_moran(y, lat2W(6, 6), permutations=999, seed=1)
    >>> lisa.quadrant[[14, 15, 0]].tolist(), lisa.cluster[[14, 15, 0]].tolist()
    (['HH', 'HH', 'LL'], ['HH', 'HH', 'ns'])
    """
    permutations, seed = _check_stats_options(permutations, seed)
    if permutations == 0:
        raise ArgumentError("local_moran needs permutations > 0 for its p-values (999 is usual)")
    alpha = _check_alpha(alpha)
    y, ids, island, sub, ys = _prepare(values, w)
    if np.ptp(ys) == 0:
        raise ArgumentError("all rooms have the same value; LISA has nothing to compare")
    if permutations is None:
        try:
            permutations, _ = _resolve_permutations(None, len(ys), fdr, what="LISA",
                                                    levels=(alpha,))
        except ArgumentError:
            permutations = MAX_AUTO_PERMUTATIONS  # the warning below says what is missing
    transform = str(w.transform).lower()
    if transform not in ("r", "b"):
        transform = "r"
    with _quiet_libpysal():
        lm = esda.Moran_Local(ys, sub, transformation=transform, permutations=0, n_jobs=1)
        tw = _binary(sub) if transform == "b" else _copy_w(sub)
        tw.transform = transform
    zs_esda = np.asarray(lm.z, dtype=float)
    nbs, wts = _positions(tw)
    scale = (len(ys) - 1) / float((zs_esda ** 2).sum())  # esda's Is = scale * z_i * lag_i
    p_sim, mean, std = _conditional_p(zs_esda, nbs, wts, zs_esda * scale, permutations, seed)
    with np.errstate(divide="ignore", invalid="ignore"):
        z_sim = np.where(std > 0, (np.asarray(lm.Is) - mean) / std, 0.0)
    p = np.minimum(1.0, 2.0 * p_sim)
    if fdr and permutations < permutations_needed(len(ys), alpha):
        _warn_unreachable([alpha], permutations, len(ys), "LISA")
    cut = fdr_cutoff(p, alpha) if fdr else alpha
    sig = p <= cut
    quad = np.array([_QUADRANTS.get(int(q), "ns") for q in lm.q], dtype=object)
    cluster = np.where(sig, quad, "ns").astype(object)
    zs = zs_esda
    rs = _binary(sub)
    with _quiet_libpysal():
        rs.transform = "r"
    lag = rs.sparse @ zs
    isl = lambda a, fill, dt=float: _fill(island, a, fill, dt)  # noqa: E731
    return LocalMoran(ids=_readonly(ids), I=isl(lm.Is, 0.0), z_sim=isl(z_sim, 0.0),
                      p_sim=isl(p_sim, 1.0), p=isl(p, 1.0),
                      quadrant=isl(quad, "island", object), significant=isl(sig, False, bool),
                      cluster=isl(cluster, "island", object), z=isl(zs, 0.0), lag=isl(lag, 0.0),
                      island=_readonly(island), alpha=alpha, permutations=permutations, seed=seed,
                      fdr=bool(fdr), transform=transform)


@dataclass(frozen=True, eq=False)
class GlobalAutocorrelation:
    """Global Moran's I and Geary's C over the rooms.

    Attributes
    ----------
    n : int
        Rooms used (islands excluded).
    moran_i, moran_ei : float
        Moran's I and its expectation under no autocorrelation, -1/(n-1).
    moran_z, moran_p_norm : float
        z-score and two-sided analytical p-value (normality assumption).
    moran_p_sim : float
        Permutation pseudo p-value (esda, one-sided); NaN without permutations.
    geary_c, geary_ec : float
        Geary's C and its expectation, 1.
    geary_z, geary_p_norm : float
        z-score and two-sided analytical p-value.
    geary_p_sim : float
    permutations, seed : int
    transform : str
    alpha : float
    p_values : {"normal", "permutation"}
        Which two-sided p-value :attr:`moran_p`, :attr:`geary_p` and the
        interpretation use (permutation: ``min(1, 2 * p_sim)``; normal when
        there are no permutations).
    """

    n: int
    moran_i: float
    moran_ei: float
    moran_z: float
    moran_p_norm: float
    moran_p_sim: float
    geary_c: float
    geary_ec: float
    geary_z: float
    geary_p_norm: float
    geary_p_sim: float
    permutations: int
    seed: int
    transform: str
    alpha: float = 0.05
    p_values: str = "normal"

    def _p(self, which):
        sim = getattr(self, f"{which}_p_sim")
        if self.p_values == "permutation" and sim == sim:
            return min(1.0, 2.0 * sim)
        return getattr(self, f"{which}_p_norm")

    @property
    def p_kind(self):
        """Words for the p-value quoted: ``normal`` or ``permutations``."""
        return ("permutations" if self.p_values == "permutation" and self.moran_p_sim == self.moran_p_sim
                else "normal")

    @property
    def moran_p(self):
        """Two-sided p-value used in the interpretation (see ``p_values``)."""
        return self._p("moran")

    @property
    def geary_p(self):
        """Two-sided p-value used in the interpretation (see ``p_values``)."""
        return self._p("geary")

    def interpretation(self):
        """The global statistics in plain words (a list of sentences)."""
        a = self.alpha
        out = []
        conf = f"{100 * (1 - a):.0f} %"
        mp = f"two-sided {self.p_kind} p = {format_p(self.moran_p)}"
        gp = f"two-sided {self.p_kind} p = {format_p(self.geary_p)}"
        if self.moran_p <= a:
            if self.moran_i > self.moran_ei:
                out.append(f"Moran's I = {self.moran_i:.3f} ({mp}): the pattern is "
                           "clustered -- rooms with high values tend to be joined to rooms with high "
                           "values, and quiet rooms to quiet rooms, more than chance would give "
                           f"(significant at {conf}).")
            else:
                out.append(f"Moran's I = {self.moran_i:.3f} ({mp}): the pattern is "
                           "dispersed, like a checkerboard -- busy rooms tend to be next to quiet "
                           f"rooms (significant at {conf}).")
        else:
            out.append(f"Moran's I = {self.moran_i:.3f} ({mp}): no evidence of "
                       "clustering -- the values look as if they were spread at random over the "
                       f"rooms (not significant at {conf}).")
        if self.geary_p <= a:
            kind = ("similar values next to each other (positive autocorrelation)"
                    if self.geary_c < self.geary_ec else
                    "neighbouring rooms differing more than chance (negative autocorrelation)")
            out.append(f"Geary's C = {self.geary_c:.3f} ({gp}), which is "
                       f"{'below' if self.geary_c < 1 else 'above'} 1: {kind}.")
        else:
            out.append(f"Geary's C = {self.geary_c:.3f} ({gp}): close enough to 1 "
                       "to be chance -- neighbours are neither clearly alike nor clearly different.")
        return out

    def as_dict(self):
        """The fields as a JSON-friendly dict (NaN -> None)."""
        d = {}
        for k in self.__dataclass_fields__:
            v = getattr(self, k)
            if isinstance(v, float) and v != v:
                v = None
            d[k] = v
        for k in ("moran_p", "geary_p"):
            v = getattr(self, k)
            d[k] = None if v != v else v
        return d

    def table(self):
        """One row per statistic: statistic, value, expected, z, p_norm, p_sim (one-sided), p, p_values.

        ``p`` is the two-sided p-value the interpretation quotes, ``p_values``
        which one it is (``normal`` or ``permutations``).
        """
        return pd.DataFrame({
            "statistic": ["Moran's I", "Geary's C"],
            "value": [self.moran_i, self.geary_c],
            "expected": [self.moran_ei, self.geary_ec],
            "z": [self.moran_z, self.geary_z],
            "p_norm": [self.moran_p_norm, self.geary_p_norm],
            "p_sim": [self.moran_p_sim, self.geary_p_sim],
            "p": [self.moran_p, self.geary_p],
            "p_values": [self.p_kind] * 2,
            "n": [self.n, self.n],
            "permutations": [self.permutations] * 2,
            "seed": [self.seed] * 2,
            "weights": [self.transform] * 2,
        })


def global_autocorrelation(values, w, *, permutations=999, seed=0, alpha=0.05, p_values="normal"):
    """Global Moran's I and Geary's C with analytical and permutation p-values.

    Parameters
    ----------
    values : RoomValues or array_like, shape (n,)
    w : libpysal.weights.W
        Used with its own ``transform``; not modified.
    permutations : int
        Random permutations for the pseudo p-values (0: analytical only).
    seed : int
        Seed (numpy's global generator is seeded for esda and restored after).
    alpha : float
        Level used by :meth:`GlobalAutocorrelation.interpretation`.
    p_values : {"normal", "permutation"}
        Which p-value the interpretation quotes (two-sided either way).

    Returns
    -------
    GlobalAutocorrelation

    Examples
    --------
    >>> from libpysal.weights import lat2W
    >>> checker = [(r + c) % 2 for r in range(4) for c in range(4)]
    >>> g = global_autocorrelation(checker, lat2W(4, 4), permutations=99)
    >>> round(g.moran_i, 3), g.moran_p < 0.05, g.geary_c > 1
    (-1.0, True, True)
    """
    permutations, seed = _check_stats_options(permutations, seed, auto=False)
    alpha = _check_alpha(alpha)
    _check_p_values(p_values)
    y, ids, island, sub, ys = _prepare(values, w)
    if np.ptp(ys) == 0:
        raise ArgumentError("all rooms have the same value; Moran's I and Geary's C are undefined")
    transform = str(w.transform).lower()
    if transform not in ("r", "b"):
        transform = "r"
    with _quiet_libpysal(), _seeded(seed):
        m = esda.Moran(ys, sub, transformation=transform, permutations=permutations, two_tailed=True)
        c = esda.Geary(ys, sub, transformation=transform, permutations=permutations)
    nan = float("nan")
    return GlobalAutocorrelation(
        n=int(len(ys)), moran_i=float(m.I), moran_ei=float(m.EI), moran_z=float(m.z_norm),
        moran_p_norm=float(m.p_norm), moran_p_sim=float(m.p_sim) if permutations else nan,
        geary_c=float(c.C), geary_ec=float(c.EC), geary_z=float(c.z_norm),
        geary_p_norm=float(min(1.0, 2.0 * c.p_norm)),
        geary_p_sim=float(c.p_sim) if permutations else nan,
        permutations=permutations, seed=seed, transform=transform, alpha=alpha, p_values=p_values)


# ---------------------------------------------------------------------------
# Grid comparison
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class GridHotspots:
    """Gi* on a regular grid of square cells over the same events.

    Attributes
    ----------
    layer : geopandas.GeoDataFrame
        One square per cell that overlaps a room: ``cell_id``, ``row``,
        ``col``, ``n_events``, ``gi_z``, ``gi_p``, ``gi_bin``.
    gi : LocalGi
        The statistics (ids = ``cell_id``), queen contiguity weights.
    cell : float
        Cell size, map units.
    shape : tuple of int
        (rows, cols) of the full grid over the rooms' extent.
    """

    layer: object
    gi: LocalGi
    cell: float
    shape: tuple


def grid_hotspots(rooms, events, cell, *, weight=None, permutations=None, seed=0, fdr=False,
                  p_values="normal"):
    """Gi* of event counts on a regular grid over the rooms (for comparison).

    Parameters
    ----------
    rooms : geopandas.GeoDataFrame or Mapping
        Room polygons; the grid covers their extent and keeps the cells that
        overlap a room.
    events : geopandas.GeoDataFrame
        Points (reprojected like :func:`room_values`).
    cell : float
        Cell size in map units.
    weight, permutations, seed, fdr, p_values
        As for :func:`room_values` and :func:`local_gi`.

    Returns
    -------
    GridHotspots
    """
    from shapely.geometry import box
    from shapely.ops import unary_union
    from shapely.prepared import prep

    rooms, _, _ = _rooms_frame(rooms)
    if isinstance(cell, bool) or not isinstance(cell, (int, float, np.number)) \
            or not math.isfinite(cell) or cell <= 0:
        raise ArgumentError(f"grid cell size must be a number > 0 in map units, got {cell!r}")
    cell = float(cell)
    x0, y0, x1, y1 = rooms.total_bounds
    cols, rows = max(1, math.ceil((x1 - x0) / cell)), max(1, math.ceil((y1 - y0) / cell))
    if rows * cols > _MAX_GRID_CELLS:
        raise ArgumentError(f"a {cell:g} grid over the rooms has {rows * cols} cells (more than "
                            f"{_MAX_GRID_CELLS}); choose a larger cell size")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StatsWarning)
        pts, _ = _align_events(events, rooms, [])
    footprint = prep(unary_union(list(rooms.geometry)))
    cells, rc = [], []
    for r in range(rows):
        top = y1 - r * cell
        for c in range(cols):
            b = box(x0 + c * cell, top - cell, x0 + (c + 1) * cell, top)
            if footprint.intersects(b):
                cells.append(b)
                rc.append((r, c))
    rc = np.array(rc, dtype=np.int64).reshape(-1, 2)
    if len(cells) < 3:
        raise ArgumentError(f"a {cell:g} grid gives only {len(cells)} cell(s) over the rooms; "
                            "choose a smaller cell size")
    index = -np.ones((rows, cols), dtype=np.int64)
    index[rc[:, 0], rc[:, 1]] = np.arange(len(rc))
    xy = np.array([(g.x, g.y) for g in pts.geometry]).reshape(-1, 2)
    wv = np.ones(len(xy))
    if weight is not None:
        wv, bad = _numeric(events.loc[pts.index, weight], f"events field {weight!r}")
        wv = np.where(bad, 0.0, wv)
    ci = np.floor((xy[:, 0] - x0) / cell).astype(np.int64)
    ri = np.floor((y1 - xy[:, 1]) / cell).astype(np.int64)
    ci[xy[:, 0] == x1] = cols - 1  # points on the far edges belong to the last cells
    ri[xy[:, 1] == y0] = rows - 1
    ok = (ci >= 0) & (ci < cols) & (ri >= 0) & (ri < rows)
    cid = np.full(len(xy), -1, dtype=np.int64)
    cid[ok] = index[ri[ok], ci[ok]]
    inside = cid >= 0
    counts = np.bincount(cid[inside], weights=wv[inside], minlength=len(rc)).astype(float)
    neighbors = {}
    for k, (r, c) in enumerate(rc):
        nb = []
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if (dr or dc) and 0 <= r + dr < rows and 0 <= c + dc < cols and index[r + dr, c + dc] >= 0:
                    nb.append(int(index[r + dr, c + dc]))
        neighbors[k] = nb
    w = _w_from(neighbors, list(range(len(rc))), "b")
    _warn_islands(w, "grid cell")
    gi = local_gi(counts, w, permutations=permutations, seed=seed, fdr=fdr, p_values=p_values)
    layer = gpd.GeoDataFrame({
        "cell_id": np.arange(len(rc), dtype=np.int64), "row": rc[:, 0], "col": rc[:, 1],
        "n_events": counts, "gi_z": np.asarray(gi.z), "gi_p": np.asarray(gi.p),
        "gi_bin": np.asarray(gi.bin).astype(np.int64)}, geometry=cells, crs=rooms.crs)
    return GridHotspots(layer=layer, gi=gi, cell=cell, shape=(rows, cols))


# ---------------------------------------------------------------------------
# Everything at once
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class HotspotResult:
    """Result of :func:`hotspots`.

    Attributes
    ----------
    layer : geopandas.GeoDataFrame
        The room layer (a copy) with the fields ``value``, ``n_events``
        (events only), ``island``, ``gi_z``, ``gi_p``, ``gi_psim``,
        ``gi_pnorm``, ``gi_bin``, ``lisa_i``, ``lisa_z``, ``lisa_p``,
        ``lisa_q``, ``lisa_cl`` (all names within 10 characters).
    values : RoomValues
    weights : libpysal.weights.W
    gi : LocalGi
    lisa : LocalMoran
    global_stats : GlobalAutocorrelation
    grid : GridHotspots or None
    doors : geopandas.GeoDataFrame or None
        The door lines (for maps), when known.
    parameters : dict
        Method and options used.
    provenance : dict
        Inputs (files, CRS, counts) -- filled by the caller or the CLI.
    """

    layer: object
    values: RoomValues
    weights: object
    gi: LocalGi
    lisa: LocalMoran
    global_stats: GlobalAutocorrelation
    grid: object
    doors: object
    parameters: dict
    provenance: dict

    def significant(self):
        """Rooms that are a Gi* hot/cold spot (|Gi_Bin| >= 2) or a significant LISA class."""
        lay = self.layer
        mask = (lay["gi_bin"].abs() >= 2) | (~lay["lisa_cl"].isin(["ns", "island"]))
        cols = [c for c in ("room_id", "value", "n_events", "gi_z", "gi_p", "gi_bin", "lisa_cl",
                            "lisa_p") if c in lay.columns]
        return pd.DataFrame(lay.loc[mask, cols]).sort_values("gi_z", ascending=False)

    def table(self):
        """The global statistics table (one row per statistic)."""
        return self.global_stats.table()

    def summary(self):
        """A few lines of text for the terminal / the QGIS log."""
        gi, lisa = self.gi, self.lisa
        lines = [
            f"{self.values.n} rooms, values: {self.values.label}",
            f"Gi* hot spots (95 %+): {', '.join(map(str, gi.hot())) or 'none'}; "
            f"cold spots: {', '.join(map(str, gi.cold())) or 'none'}"
            + f" ({gi.p_values} p-values" + (", FDR corrected)" if gi.fdr else ")"),
            "LISA clusters: " + ", ".join(f"{k} {v}" for k, v in lisa.counts().items() if v),
        ]
        lines += self.global_stats.interpretation()
        return lines


def _room_doors(layers, rooms):
    if isinstance(layers, Mapping):
        d = layers.get("doors")
        if d is not None and len(d):
            return d
    return None


def hotspots(rooms, events=None, *, field=None, weight=None, per_area=False, weights="doors",
             adjacency=None, distance=0.5, k=4, transform="r", min_neighbours=None,
             permutations=None, seed=0, fdr=False, alpha=0.05, p_values="normal", grid=None, id_field="room_id",
             provenance=None, progress=None):
    """Room hot spots (Gi*), LISA clusters and global autocorrelation in one call.

    Parameters
    ----------
    rooms : geopandas.GeoDataFrame or Mapping
        Room polygons, or the dict of room layers (``rooms``, ``adjacency``,
        ``doors``) as :func:`indoortopo.vector.room_layers` and
        :func:`read_room_layers` give it.
    events, field, weight, per_area
        The values, as for :func:`room_values`.
    weights : str
        ``doors``, ``walls[:DISTANCE]`` or ``knn:K`` (:func:`parse_weights`).
    adjacency, distance, k, transform, min_neighbours
        As for :func:`room_weights` (``distance``/``k`` in ``weights`` win);
        ``min_neighbours`` (default 2) gives a dead-end room the nearest room
        one more door away as a neighbour too, 0 or 1 keeps plain doors.
    permutations : int, optional
        Permutations of every pseudo p-value.  None (the default): 999, or
        with ``fdr`` enough for the best room to pass the FDR threshold (of
        LISA at ``alpha``, and with ``p_values="permutation"`` of Gi* at 99 %).
    seed, fdr, alpha, p_values
        As for :func:`local_gi`, :func:`local_moran`,
        :func:`global_autocorrelation`; ``p_values`` (``"normal"``, the
        default, or ``"permutation"``) is behind Gi_Bin and the global
        interpretation.
    grid : float, optional
        Also run Gi* on a regular grid of this cell size (map units).
    id_field : str
    provenance : dict, optional
        Input description for the report (files, CRS...).
    progress : callable, optional
        ``progress(fraction, message)``; returning False cancels.

    Returns
    -------
    HotspotResult
        Nothing is written; use :func:`write_hotspots` and
        :func:`indoortopo.report.write_report`.
    """
    prog = Progress(progress)
    layers = rooms
    rooms_gdf, _, _ = _rooms_frame(rooms)
    spec = parse_weights(weights)
    spec = {"distance": distance, "k": k, **spec}
    permutations, seed = _check_stats_options(permutations, seed)
    if permutations == 0:
        raise ArgumentError("permutations must be > 0: the LISA significance comes from "
                            "permutations (999 is usual)")
    alpha = _check_alpha(alpha)
    _check_p_values(p_values)
    min_neighbours = _check_min_neighbours(min_neighbours)
    if grid is not None and events is None:
        raise ArgumentError("grid comparison counts events: it needs events, not a field")
    prog(0.0, "values per room")
    values = room_values(layers, events, field=field, weight=weight, per_area=per_area,
                         id_field=id_field)
    prog(0.1, f"{spec['method']} weights")
    w = room_weights(layers, adjacency=adjacency, transform=transform, id_field=id_field,
                     min_neighbours=min_neighbours, **spec)
    if permutations is None:
        n = sum(1 for i in w.id_order if w.neighbors[i])
        try:
            chosen = [_resolve_permutations(None, n, fdr, what="LISA", levels=(alpha,))[0]]
        except ArgumentError:  # LISA then warns what it cannot reach
            chosen = [MAX_AUTO_PERMUTATIONS]
        if p_values == "permutation":
            chosen.append(_resolve_permutations(None, n, fdr, what="Gi* with permutation p-values",
                                                levels=(0.01, 0.05))[0])
        permutations = max(chosen)
    prog(0.2, f"local Gi* ({permutations} permutations)")
    gi = local_gi(values, w, permutations=permutations, seed=seed, fdr=fdr, p_values=p_values)
    prog(0.45, "local Moran's I (LISA)")
    lisa = local_moran(values, w, permutations=permutations, seed=seed, fdr=fdr, alpha=alpha)
    prog(0.7, "global Moran's I and Geary's C")
    glob = global_autocorrelation(values, w, permutations=permutations, seed=seed, alpha=alpha,
                                  p_values=p_values)
    grid_result = None
    if grid is not None:
        prog(0.8, f"grid comparison ({grid:g} cells)")
        grid_result = grid_hotspots(rooms_gdf, events, grid, weight=weight,
                                    permutations=None if p_values == "permutation" else permutations,
                                    seed=seed, fdr=fdr, p_values=p_values)
    layer = rooms_gdf.copy()
    if id_field not in layer.columns:
        layer.insert(0, id_field, np.asarray(values.ids))
    cols = {"value": np.asarray(values.values)}
    if values.counts is not None:
        cols["n_events"] = np.asarray(values.counts)
    cols.update({
        "island": np.asarray(gi.island).astype(np.int64),
        "gi_z": np.asarray(gi.z), "gi_p": np.asarray(gi.p), "gi_psim": np.asarray(gi.p_sim),
        "gi_pnorm": np.asarray(gi.p_norm), "gi_bin": np.asarray(gi.bin).astype(np.int64),
        "lisa_i": np.asarray(lisa.I), "lisa_z": np.asarray(lisa.z_sim), "lisa_p": np.asarray(lisa.p),
        "lisa_q": np.asarray(lisa.quadrant).astype(str), "lisa_cl": np.asarray(lisa.cluster).astype(str),
    })
    for name, col in cols.items():  # w.id_order is the room layer's order
        layer[name] = col
    geom = layer.geometry.name
    layer = layer[[c for c in layer.columns if c != geom] + [geom]]
    params = {
        "values": values.label, "weights": spec["method"],
        "weights_detail": _describe_weights(w),
        "distance": spec["distance"] if spec["method"] == "walls" else None,
        "k": spec["k"] if spec["method"] == "knn" else None,
        "min_neighbours": None if spec["method"] == "knn" else min_neighbours,
        "transform": str(w.transform).lower(), "permutations": permutations, "seed": seed,
        "fdr": bool(fdr), "alpha": alpha, "p_values": gi.p_values, "grid": grid,
        "esda": esda.__version__, "libpysal": libpysal.__version__,
    }
    prov = dict(provenance or {})
    prov.setdefault("rooms", len(layer))
    prov.setdefault("rooms_crs", _crs_text(rooms_gdf.crs))
    if values.source == "events":
        prov.setdefault("events", values.n_events)
        prov.setdefault("events_inside", values.n_inside)
        prov.setdefault("events_outside", int(len(values.outside)))
        prov.setdefault("events_no_geometry", values.n_no_geometry)
        prov.setdefault("events_crs", values.events_crs)
    prov.setdefault("islands", [int(i) for i in np.asarray(gi.ids)[np.asarray(gi.island)]])
    prov.setdefault("notes", list(values.notes))
    prog(1.0, "statistics done")
    return HotspotResult(layer=layer, values=values, weights=w, gi=gi, lisa=lisa, global_stats=glob,
                         grid=grid_result, doors=_room_doors(layers, rooms_gdf), parameters=params,
                         provenance=prov)


def write_hotspots(result, path, *, table=None, update=True):
    """Write the room layer with the statistics, and the global statistics table.

    Parameters
    ----------
    result : HotspotResult
    path : str or os.PathLike
        ``.gpkg`` (layers ``hotspots`` and, with a grid comparison,
        ``grid``) or ``.shp``/folder (one shapefile per layer, see
        :func:`indoortopo.io.write_layers`).
    table : str or os.PathLike, optional
        Global statistics as CSV; a JSON file with the same name and the
        suffix ``.json`` is written beside it.  Default: ``<path
        stem>_global.csv`` beside ``path`` (``global.csv`` in a folder).
    update : bool, default True
        Passed to :func:`indoortopo.io.write_layers`: keep the other layers of
        an existing GeoPackage; ``False`` replaces a file the caller made.

    Returns
    -------
    list of pathlib.Path
        Every file written.
    """
    from . import io  # lazy: io loads rasterio; only reading and writing files need it

    p = io.check_output_path(path, "vector")
    if table is None:
        if io.vector_driver(p) == "ESRI Shapefile" and p.suffix.lower() != ".shp":
            table = p.with_name(p.name + "_global.csv")  # beside the folder
        else:
            table = p.with_name(p.stem + "_global.csv")
    table = Path(os.fspath(table))
    if table.suffix.lower() != ".csv":
        raise ArgumentError(f"the statistics table {table} must end in .csv (a .json is written "
                            "beside it)")
    io.check_output_path(table, "text")
    io.check_output_path(table.with_suffix(".json"), "json")
    layers = {"hotspots": result.layer}
    if result.grid is not None:
        layers["grid"] = result.grid.layer
    written = list(io.write_layers(p, layers, update=update))
    written.append(io.write_text(table, result.table().to_csv(index=False)))
    written.append(io.write_json(table.with_suffix(".json"), {
        "global": result.global_stats.as_dict(),
        "interpretation": result.global_stats.interpretation(),
        "hot_spots": [int(i) for i in result.gi.hot()],
        "cold_spots": [int(i) for i in result.gi.cold()],
        "lisa": result.lisa.counts(),
        "parameters": result.parameters,
        "provenance": result.provenance,
    }))
    return written

