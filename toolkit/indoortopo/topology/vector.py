"""Vector layers in map coordinates: rooms, doors, adjacency, components, tree.

This is the only place where pixel results become world geometry, through
an explicit affine ``transform`` (rasterio convention: ``transform * (col,
row)`` is the map position of a pixel corner) and ``crs`` (WKT or None).
Field names stay within 10 characters, so every layer also fits a Shapefile.

A plan without a CRS gets a local *engineering* CRS on its layers (metres
when the transform scales pixels, e.g. ``--pixel-size`` or a ROS map;
pixels otherwise), because GeoPackage would otherwise label the layers
"Undefined geographic SRS" and GIS software would measure areas in degrees.
"""

import numpy as np
import geopandas as gpd
import shapely
from shapely.geometry import GeometryCollection, LineString, MultiPolygon, Point, Polygon

from ._trace import trace_rings

_SHAPELY2 = int(shapely.__version__.split(".")[0]) >= 2

__all__ = ["local_crs", "layer_frame", "LOCAL_METRE_CRS", "PIXEL_GRID_CRS", "room_layer", "door_layer", "adjacency_layer", "room_layers", "component_layer",
           "tree_layers", "pixel_to_map"]


def _engineering(name, unit):
    return (f'ENGCRS["{name}",EDATUM["Unknown engineering datum"],CS[Cartesian,2],'
            f'AXIS["x",east,ORDER[1],LENGTHUNIT["{unit}",1]],'
            f'AXIS["y",north,ORDER[2],LENGTHUNIT["{unit}",1]]]')


LOCAL_METRE_CRS = _engineering("Local floorplan frame (metres)", "metre")
"""WKT of the CRS given to layers of a plan with a metric transform but no CRS."""

PIXEL_GRID_CRS = _engineering("Floorplan pixel grid", "pixel")
"""WKT of the CRS given to layers of a plan in pixel units (identity transform, no CRS)."""


def local_crs(crs, transform):
    """The CRS to write layers with: ``crs`` itself, or a local engineering CRS if it is None."""
    if crs is not None:
        return crs
    return PIXEL_GRID_CRS if tuple(transform)[:6] == (1, 0, 0, 0, 1, 0) else LOCAL_METRE_CRS


def pixel_to_map(transform, rc):
    """Map (x, y) of continuous pixel coordinates ``rc`` (..., 2) in (row, col) order."""
    rc = np.asarray(rc, dtype=float)
    a, b, c, d, e, f = transform[:6]
    x = a * rc[..., 1] + b * rc[..., 0] + c
    y = d * rc[..., 1] + e * rc[..., 0] + f
    return np.stack([x, y], axis=-1)


def _polygons(labels, count, transform):
    """One (multi)polygon per label 1..count, from exact pixel outlines.

    Parameters
    ----------
    labels : int (H, W)
        Label raster; 0 (and anything outside 1..count) is background.
    count : int
        Number of labels.
    transform : affine.Affine
        Pixel corner to map transform (``transform * (col, row)``).

    Returns
    -------
    list of shapely geometries
        For label ``k`` at index ``k - 1``: a Polygon if its pixels form one
        4-connected component, a MultiPolygon if several, an empty
        GeometryCollection if it has no pixel.  Every geometry is valid.

    Notes
    -----
    The outlines come from :func:`indoortopo.topology._trace.trace_rings`, which walks
    every boundary cycle of every 4-connected component along pixel edges
    and keeps only corner vertices.  Each cycle knows its component and
    whether it is the shell or a hole, so polygons are assembled without
    unions, point-in-polygon tests or repairs.  Pinch vertices (two diagonal
    pixels of a label, the other two of other labels) give two polygons
    touching at a point when the diagonal pixels are in different components
    (4-connectivity does not join them through the corner), and a shell and
    a hole touching at a point when they are joined elsewhere, so every ring
    is simple.  Shells are counter-clockwise and holes clockwise in map
    coordinates.  The result covers exactly the same area as polygonising
    with ``rasterio.features.shapes(connectivity=4)`` and dissolving per
    label, with the same parts and holes.
    """
    lab = np.ascontiguousarray(labels, dtype=np.int32)
    a, b, c, d, e, f = tuple(transform)[:6]
    rows, cols, ring_ptr, ring_comp, ring_hole, comp_label = trace_rings(
        lab, int(count), bool(a * e - b * d > 0))
    xy = np.empty((rows.shape[0], 2))
    xy[:, 0] = a * cols + b * rows + c
    xy[:, 1] = d * cols + e * rows + f
    order = np.lexsort((ring_hole, ring_comp))  # per component: the shell, then its holes
    n_parts = np.bincount(comp_label, minlength=count + 1)
    out = [GeometryCollection()] * count
    if not ring_comp.size:
        return out
    if _SHAPELY2:
        rings = shapely.linearrings(xy, indices=np.repeat(np.arange(ring_comp.shape[0]),
                                                          np.diff(ring_ptr)))
        polys = shapely.polygons(rings[order], indices=ring_comp[order])
        for k in np.flatnonzero(n_parts[comp_label] == 1):
            out[comp_label[k] - 1] = polys[k]
        multi = np.flatnonzero(n_parts[comp_label] > 1)
        if multi.size:
            multi = multi[np.argsort(comp_label[multi], kind="stable")]
            labs = comp_label[multi]
            first = np.r_[True, labs[1:] != labs[:-1]]
            mp = shapely.multipolygons(polys[multi], indices=np.cumsum(first) - 1)
            for lab_k, g in zip(labs[first], mp):
                out[lab_k - 1] = g
        return out
    shells = {}
    holes = {}
    for k in order:
        ring = xy[ring_ptr[k]:ring_ptr[k + 1]]
        if ring_hole[k]:
            holes[ring_comp[k]].append(ring)
        else:
            shells[ring_comp[k]] = ring
            holes[ring_comp[k]] = []
    parts = [[] for _ in range(count)]
    for k, lab_k in enumerate(comp_label):
        parts[lab_k - 1].append(Polygon(shells[k], holes[k]))
    for i, p in enumerate(parts):
        if len(p) == 1:
            out[i] = p[0]
        elif p:
            out[i] = MultiPolygon(p)
    return out


def layer_frame(columns, geometry, crs, transform):
    """A GeoDataFrame of ``columns`` and ``geometry`` in the plan's CRS (:func:`local_crs` without one)."""
    return gpd.GeoDataFrame(columns, geometry=geometry, crs=local_crs(crs, transform))


def room_layer(rooms, *, transform, crs):
    """Room polygons with id, area, walkable, perimeter, max_height, kernel_lvl, door_count.

    ``area`` (of the polygon), ``walkable`` (its free pixels, without the
    furniture drawn in) and ``perimeter`` are in map units; ``max_height``
    is in layers.
    """
    geoms = _polygons(rooms.labels, rooms.count, transform)
    return layer_frame({
        "room_id": np.arange(1, rooms.count + 1, dtype=np.int64),
        "area": np.array([g.area for g in geoms]),
        "walkable": rooms.walkable * abs(transform.determinant),
        "perimeter": np.array([g.length for g in geoms]),
        "max_height": rooms.max_height.astype(np.int64),
        "kernel_lvl": rooms.kernel_level.astype(np.int64),
        "door_count": rooms.door_count(),
    }, geoms, crs, transform)


def door_layer(rooms, *, transform, crs, pixel_size=None):
    """Door lines from wall to wall with door_id, room_a, room_b, width (map units), clearance, narrow.

    ``narrow`` is 1 for a door narrower than
    :data:`indoortopo.topology.rooms.NARROW_DOOR_M` (0.5 m) when ``pixel_size``
    (metres per pixel) is given, else 0 (see :meth:`indoortopo.topology.rooms.Doors.narrow`).
    """
    d = rooms.doors
    narrow = d.narrow(pixel_size) if pixel_size is not None else np.zeros(d.count, dtype=bool)
    ends = pixel_to_map(transform, d.ends)
    geoms = [LineString(e) for e in ends]
    return layer_frame({
        "door_id": np.arange(d.count, dtype=np.int64),
        "room_a": d.room_a.astype(np.int64),
        "room_b": d.room_b.astype(np.int64),
        "width": np.hypot(*(ends[:, 1] - ends[:, 0]).T) if d.count else np.empty(0),
        "clearance": d.clearance.astype(np.int64),
        "narrow": narrow.astype(np.int64),
    }, geoms, crs, transform)


def adjacency_layer(rooms, *, transform, crs):
    """Room graph edges: lines from room A's point through the door to room B's point."""
    d = rooms.doors
    reps = pixel_to_map(transform, rooms.rep + 0.5)
    mids = pixel_to_map(transform, d.ends.mean(axis=1)) if d.count else np.empty((0, 2))
    geoms = [LineString([reps[a - 1], mids[k], reps[b - 1]])
             for k, (a, b) in enumerate(zip(d.room_a, d.room_b))]
    return layer_frame({
        "door_id": np.arange(d.count, dtype=np.int64),
        "room_a": d.room_a.astype(np.int64),
        "room_b": d.room_b.astype(np.int64),
    }, geoms, crs, transform)


def room_layers(rooms, *, transform, crs, pixel_size=None):
    """The ``rooms``, ``doors`` and ``adjacency`` layers as a dict of GeoDataFrames.

    ``pixel_size`` (metres per pixel, optional) sets the doors' ``narrow`` field.
    """
    return {"rooms": room_layer(rooms, transform=transform, crs=crs),
            "doors": door_layer(rooms, transform=transform, crs=crs, pixel_size=pixel_size),
            "adjacency": adjacency_layer(rooms, transform=transform, crs=crs)}


def component_layer(components, *, transform, crs):
    """Polygons of the threshold-connected components at ``components.tau``."""
    geoms = _polygons(components.labels, components.count, transform)
    return layer_frame({
        "comp_id": np.arange(1, components.count + 1, dtype=np.int64),
        "tau": np.full(components.count, components.tau, dtype=np.int64),
        "area": np.array([g.area for g in geoms]),
    }, geoms, crs, transform)


def tree_layers(tree, *, transform, crs):
    """Tree nodes as points (at a pixel of each component) and parent links as lines."""
    pts = pixel_to_map(transform, tree.rep + 0.5)
    is_kernel = np.zeros(tree.n_nodes, dtype=np.int64)
    is_kernel[tree.kernels] = 1
    is_max = np.zeros(tree.n_nodes, dtype=np.int64)
    is_max[tree.maximal] = 1
    nodes = layer_frame({
        "node_id": np.arange(tree.n_nodes, dtype=np.int64),
        "level": tree.level.astype(np.int64),
        "area_px": tree.area.astype(np.int64),
        "parent": tree.parent.astype(np.int64),
        "peak": tree.peak.astype(np.int64),
        "kernel": is_kernel,
        "maximal": is_max,
    }, [Point(p) for p in pts], crs, transform)
    child = np.flatnonzero(tree.parent >= 0)
    links = layer_frame({
        "child": child.astype(np.int64),
        "parent": tree.parent[child].astype(np.int64),
        "level": tree.level[child].astype(np.int64),
    }, [LineString([pts[tree.parent[i]], pts[i]]) for i in child], crs, transform)
    return {"nodes": nodes, "links": links}
