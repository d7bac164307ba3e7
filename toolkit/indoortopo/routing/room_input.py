"""The rooms a routing command names: the plan's own, or an earlier ``indoortopo rooms`` result.

Every command that names rooms (route segments, alternatives, guidance) must
use the same rooms as ``indoortopo rooms`` on the same plan with the same
options.  :func:`plan_rooms` segments them the way :func:`indoortopo.topology.jobs.rooms_job`
does (same defaults: openings and furniture on for a plan in metres), or
takes an existing result: a :class:`~indoortopo.topology.rooms.Rooms`, a
:class:`~indoortopo.topology.jobs.RoomsResult`, a label array, the ``rooms`` layer
(GeoDataFrame or GeoPackage / Shapefile path) or the ``--labels`` raster of
an earlier run.  A layer or raster is checked against the plan's grid and CRS.

Whatever the source, the doors are measured the same way, on the plan's
own heights (:func:`rooms_from_labels`), so that the same labels give the
same doors, door clearances and default bottleneck threshold ``theta``
(with ``openings`` the segmentation measures its doors on the plan cut by
virtual walls, which narrows them).
"""

import math
import os
from pathlib import Path

import numpy as np

from ..errors import ArgumentError, FormatError

__all__ = ["plan_rooms", "rooms_from_labels", "Named"]


class Named:
    """A rooms input with the name the user gave it (``--rooms``, a QGIS parameter) for messages."""

    __slots__ = ("value", "name")

    def __init__(self, value, name):
        self.value, self.name = value, name

_RASTER_SUFFIXES = (".tif", ".tiff", ".png", ".img", ".vrt")
_OPTIONS = ("method", "openings", "furniture")


def rooms_from_labels(pyramid, labels, *, method="labels"):
    """:class:`~indoortopo.topology.rooms.Rooms` with the given room ids, doors found on their borders.

    Parameters
    ----------
    pyramid : Pyramid
    labels : ndarray of int, shape (rows, cols)
        Room id (1..n) of every free pixel; blocked pixels may carry an id
        (furniture drawn into a room) or 0.
    method : str
        Name recorded in the result.

    Returns
    -------
    Rooms
        ``labels`` as given (int32); doors are the pieces of the border
        between two rooms (8-neighbourhood), with the clearance and door
        lines measured as :func:`~indoortopo.topology.rooms.segment_rooms` measures
        them.  ``kernels`` are empty (no component tree is involved).

    Examples
    --------
    >>> from indoortopo.topology.pyramid import contraction_pyramid
    >>> free = np.zeros((7, 13), bool); free[1:6, 1:6] = free[1:6, 7:12] = True; free[3, 6] = True
    >>> lab = np.zeros(free.shape, np.int32); lab[:, :7] = 1; lab[:, 7:] = 2; lab[~free] = 0
    >>> r = rooms_from_labels(contraction_pyramid(free), lab)
    >>> r.count, r.doors.count, r.adjacency.tolist(), r.max_height.tolist()
    (2, 1, [[1, 2, 0]], [3, 3])
    """
    from scipy import ndimage

    from ..topology.rooms import Rooms, doors_from_pairs  # lazy: rooms loads numba kernels; the CLI imports Named at parse time

    labels = np.ascontiguousarray(labels, dtype=np.int32)
    free = pyramid.free
    n = int(labels.max()) if labels.size else 0
    lab = np.where(free, labels, 0).astype(np.int32)
    idx = np.arange(1, n + 1)
    area = np.bincount(labels.ravel(), minlength=n + 1)[1:].astype(np.int64)
    walkable = np.bincount(lab.ravel(), minlength=n + 1)[1:].astype(np.int64)
    height = pyramid.height
    if n:
        max_height = np.asarray(ndimage.maximum(height, lab, idx), dtype=np.int32).reshape(-1)
        pos = ndimage.maximum_position(height, lab, idx)
        rep = np.array([(p if p is not None else (0, 0)) for p in pos], dtype=np.int64).reshape(n, 2)
    else:
        max_height = np.zeros(0, np.int32)
        rep = np.zeros((0, 2), np.int64)
    # border pairs of the padded grid (E, SW, S, SE), as the component tree records them
    rows, cols = lab.shape
    lp = np.zeros((rows + 2, cols + 2), np.int32)
    lp[1:-1, 1:-1] = lab
    w = cols + 2
    lf, hf = lp.ravel(), pyramid._padded.reshape(-1)
    parts = [[], [], [], [], []]
    for off in (1, w - 1, w, w + 1):
        x, y = lf[:-off], lf[off:]
        i = np.flatnonzero((x != y) & (x > 0) & (y > 0))
        j = i + off
        swap = lf[i] > lf[j]
        p, q = np.where(swap, j, i), np.where(swap, i, j)
        parts[0].append(lf[p])
        parts[1].append(lf[q])
        parts[2].append(np.minimum(hf[i], hf[j]).astype(np.int32))
        parts[3].append(p.astype(np.int64))
        parts[4].append(q.astype(np.int64))
    a, b, lvl, p, q = (np.concatenate(v) for v in parts)
    lut = np.arange(n + 1, dtype=np.int32)
    doors = doors_from_pairs((a, b, lvl, p, q, w), lut, n, pyramid)
    return Rooms(labels=labels, count=n, rep=rep, area=area, max_height=max_height,
                 kernel_level=max_height - 1, kernels=tuple(np.zeros(0, np.int64) for _ in range(n)),
                 doors=doors, method=method, walkable=walkable)


def _same_crs(a, b):
    from pyproj import CRS
    try:
        return CRS.from_user_input(a) == CRS.from_user_input(b)
    except Exception:  # an unparsable CRS is not the plan's
        return False


def _check_labels(labels, pyramid, what, fix):
    labels = np.asarray(labels)
    if labels.shape != pyramid.shape:
        raise ArgumentError(f"{what} has {labels.shape[0]} x {labels.shape[1] if labels.ndim > 1 else 1} "
                            f"pixels, the plan {pyramid.shape[0]} x {pyramid.shape[1]}; {fix}")
    if labels.dtype.kind not in "iub":
        if labels.dtype.kind != "f" or not np.all(np.isfinite(labels)) or np.any(labels != np.round(labels)):
            raise ArgumentError(f"{what} must hold integer room ids, got {labels.dtype} values; {fix}")
    if labels.size and labels.min() < 0:
        raise ArgumentError(f"{what} has negative room ids; {fix}")
    if labels.size and labels.max() >= 2 ** 31:
        raise ArgumentError(f"{what} has room ids beyond 2**31; {fix}")
    labels = labels.astype(np.int32)
    free = pyramid.free
    missing = int(np.count_nonzero(free & (labels == 0)))
    if missing:
        n_free = int(np.count_nonzero(free))
        raise ArgumentError(
            f"{what} gives no room to {missing} of the plan's {n_free} walkable pixels "
            f"({100.0 * missing / max(n_free, 1):.3g} %): it was made from another plan or with other "
            f"reading options (free threshold, band, invert); {fix}")
    return labels


def _grid_text(transform):
    return "(" + ", ".join(f"{v:.6g}" for v in tuple(transform)[:6]) + ")"


def _read_label_raster(path, transform, crs, pyramid, what, fix):
    from .. import io as _io  # lazy: io loads rasterio; the CLI imports Named at parse time
    from ..topology.vector import local_crs  # lazy: vector loads geopandas; the CLI imports Named at parse time

    with _io.OpenRaster(path) as opened:
        ds = opened.ds
        if ds.count < 1:
            raise FormatError(f"{what} {path} has no bands; give the --labels raster of 'indoortopo rooms'")
        if (ds.height, ds.width) != pyramid.shape:
            raise ArgumentError(f"{what} {path} has {ds.height} x {ds.width} pixels, the plan "
                                f"{pyramid.shape[0]} x {pyramid.shape[1]}; {fix}")
        t = ds.transform
        has_geo = not t.is_identity or ds.crs is not None
        plan_geo = not transform.is_identity or crs is not None
        if has_geo or plan_geo:
            scale = math.sqrt(abs(transform.determinant))
            if not np.allclose(tuple(t)[:6], tuple(transform)[:6], rtol=1e-9, atol=1e-6 * scale):
                raise ArgumentError(f"{what} {path} is on the grid {_grid_text(t)}, the plan on "
                                    f"{_grid_text(transform)} (pixel corner to map); {fix}")
            if ds.crs is not None and crs is not None and not _same_crs(ds.crs.to_wkt(), crs):
                raise ArgumentError(f"{what} {path} is in the CRS {ds.crs.to_string()}, the plan in "
                                    f"another one; {fix}")
            if (ds.crs is None) != (crs is None) and ds.crs is not None \
                    and not _same_crs(ds.crs.to_wkt(), local_crs(crs, transform)):
                raise ArgumentError(f"{what} {path} has a CRS and the plan none; {fix}")
        data = ds.read(1)
        valid = ds.read_masks(1) != 0
    data = np.where(valid, data, 0)
    return _check_labels(data, pyramid, f"{what} {path}", fix)


def _labels_from_layer(frame, transform, crs, pyramid, what, fix, id_field="room_id"):
    from rasterio import features

    from ..topology.vector import local_crs  # lazy: vector loads geopandas; the CLI imports Named at parse time

    cols = {str(c).lower(): c for c in frame.columns}
    if id_field not in cols:
        raise FormatError(f"{what} has no field {id_field!r} (its fields: "
                          f"{', '.join(str(c) for c in frame.columns if c != 'geometry')}); "
                          "give the 'rooms' layer written by 'indoortopo rooms'")
    if getattr(frame, "crs", None) is not None:
        if not _same_crs(frame.crs, local_crs(crs, transform)):
            raise ArgumentError(f"{what} is in the CRS {frame.crs.to_string()}, not the plan's; {fix}")
    ids = frame[cols[id_field]].to_numpy()
    try:
        ids = ids.astype(np.int64)
    except (TypeError, ValueError):
        raise FormatError(f"{what}: field {id_field!r} must hold integer room ids") from None
    shapes = [(g, int(i)) for g, i in zip(frame.geometry, ids) if g is not None and not g.is_empty and i > 0]
    if not shapes:
        raise ArgumentError(f"{what} has no room polygons; {fix}")
    labels = features.rasterize(shapes, out_shape=pyramid.shape, transform=transform, fill=0,
                                dtype="int32")
    return _check_labels(labels, pyramid, what, fix)


def plan_rooms(rooms, *, pyramid, plan=None, transform=None, crs=None, options=None, name="rooms"):
    """The rooms routing uses on this plan.

    Parameters
    ----------
    rooms : None, Rooms, RoomsResult, array_like of int, GeoDataFrame, str or os.PathLike
        None: segment as ``indoortopo rooms`` does (with ``options``).  A
        label array must have the plan's shape; a layer or file must be
        on the plan's grid and in its CRS.
    pyramid : Pyramid
    plan : Floorplan, optional
        With ``rooms=None``, segmented with :func:`~indoortopo.topology.jobs.rooms_job`
        (its metres per pixel switch openings and furniture on by default).
    transform, crs
        The plan's grid, for layers and rasters.
    options : dict, optional
        ``method``, ``openings``, ``furniture`` of :func:`~indoortopo.topology.jobs.rooms_job`.
    name : str
        The argument's name in the messages (``"rooms"``, ``"--rooms"``, ...).

    Returns
    -------
    Rooms
    """
    from ..topology.rooms import Rooms, segment_rooms  # lazy: rooms loads numba kernels; only to segment

    if isinstance(rooms, Named):
        rooms, name = rooms.value, rooms.name
    options = dict(options or {})
    unknown = sorted(set(options) - set(_OPTIONS))
    if unknown:
        raise ArgumentError(f"room_options has no {', '.join(map(repr, unknown))}; "
                            f"it takes {', '.join(_OPTIONS)}")
    fix = (f"run 'indoortopo rooms' on this plan with the same reading options and give its "
           f"result as {name}, or leave {name} out to segment the plan")
    if rooms is None:
        if plan is not None:
            from ..topology.jobs import rooms_job  # lazy: jobs loads the rooms stage; only to segment
            made = rooms_job(plan, pyramid=pyramid, **options).rooms
        else:
            made = segment_rooms(pyramid, **options)
        return rooms_from_labels(pyramid, made.labels, method=made.method)
    if options:
        raise ArgumentError(f"room_options segment the plan; with {name} given the rooms are "
                            "already made, leave room_options out")
    if isinstance(rooms, Rooms):
        if rooms.labels.shape != pyramid.shape:
            raise ArgumentError(f"{name} are the rooms of a plan of {rooms.labels.shape}, this plan "
                                f"has {pyramid.shape}; {fix}")
        return rooms_from_labels(pyramid, _check_labels(rooms.labels, pyramid, name, fix),
                                 method=rooms.method)
    if hasattr(rooms, "rooms") and isinstance(getattr(rooms, "rooms"), Rooms):  # RoomsResult
        return plan_rooms(rooms.rooms, pyramid=pyramid, name=name)
    from affine import Affine
    transform = Affine.identity() if transform is None else transform
    if isinstance(rooms, (str, os.PathLike)):
        p = Path(os.fspath(rooms)).expanduser()
        from ..io import existing_path, read_vector  # lazy: io loads rasterio; only to read a file
        existing_path(p, f"{name} file")
        if p.suffix.lower() in _RASTER_SUFFIXES:
            labels = _read_label_raster(p, transform, crs, pyramid, f"{name} raster", fix)
        else:
            from ..io import list_layers  # lazy: io loads rasterio; only to read a file
            layers = list_layers(p, what=f"{name} file")
            layer = "rooms" if "rooms" in layers else None
            frame = read_vector(p, layer=layer, what=f"{name} layer")
            labels = _labels_from_layer(frame, transform, crs, pyramid, f"{name} layer {p}", fix)
        return rooms_from_labels(pyramid, labels, method="given")
    if hasattr(rooms, "geometry") and hasattr(rooms, "columns"):  # a GeoDataFrame
        labels = _labels_from_layer(rooms, transform, crs, pyramid, f"{name} layer", fix)
        return rooms_from_labels(pyramid, labels, method="given")
    try:
        arr = np.asarray(rooms)
    except Exception:
        arr = None
    if arr is None or arr.ndim != 2:
        raise ArgumentError(f"{name} must be Rooms, a RoomsResult, a label array of the plan's shape, "
                            f"a rooms layer or the path of a rooms GeoPackage / label raster, "
                            f"got {type(rooms).__name__}")
    return rooms_from_labels(pyramid, _check_labels(arr, pyramid, f"{name} labels", fix), method="given")
