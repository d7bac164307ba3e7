"""Spatial weights between rooms (:func:`room_weights`): doors, walls or k nearest, dead-end rooms, islands."""

import math
import warnings

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from .._validate import choice
from ..errors import ArgumentError, FormatError
from ._pysal import _quiet_libpysal, W
from .inputs import _check_rooms, _rooms_frame, IslandWarning, StatsWarning


#: Kinds of spatial weights between rooms.
WEIGHTS = ("doors", "walls", "knn")


#: Fewest neighbours of a room under contiguity (doors, walls) weights by default.
DEFAULT_MIN_NEIGHBOURS = 2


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
        :func:`indoortopo.topology.vector.room_layers` / :func:`read_room_layers`
        (whose ``adjacency`` is then used for ``doors``).
    method : {"doors", "walls", "knn"}
        ``doors``: rooms joined through at least one door (the adjacency's
        ``room_a``/``room_b``).  ``walls``: rooms whose polygons are at most
        ``distance`` map units apart (i.e. they share a wall of at most that
        thickness).  ``knn``: the ``k`` rooms with the nearest centroids (not
        symmetric).
    adjacency : GeoDataFrame, DataFrame or indoortopo.topology.rooms.Rooms, optional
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
