"""Gi* on a regular grid over the same events, for comparison with the rooms: :func:`grid_hotspots`."""

import math
import warnings
from dataclasses import dataclass

import geopandas as gpd
import numpy as np

from ..errors import ArgumentError
from .gi import local_gi, LocalGi
from .inputs import _rooms_frame, StatsWarning
from .values import _align_events, _numeric
from .weights import _w_from, _warn_islands


#: Largest regular grid :func:`grid_hotspots` builds.
_MAX_GRID_CELLS = 250_000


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
