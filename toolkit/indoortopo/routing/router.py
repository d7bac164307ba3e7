"""Topology-aware shortest paths through a floorplan, as GIS line layers.

A :class:`Router` is built once per plan (it keeps the contraction pyramid,
the edge-weight table, the connected parts and the search's work arrays) and
then answers any number of :meth:`Router.route` queries between points given
in map coordinates.  The graph is the 8-connected grid of free pixels; a
route runs through pixel centres.

Weightings (``w`` = geometric step length in map units: pixel width or
height for orthogonal steps, the true pixel diagonal for diagonal steps;
``h_i, h_j`` = heights of the two pixels in layers):

``"plain"``
    ``w``: the geometrically shortest 8-connected path (octile distance).
``"height"``
    ``w / (h_i + h_j)`` (Ziegler et al.): high, open pixels are cheap, so the
    route keeps to the middle of rooms and doors and off the walls.
``"blend"``
    ``w * ((1 - blend) + 2 * blend / (h_i + h_j))``: ``blend = 0`` is
    ``"plain"``, ``blend = 1`` is twice ``"height"`` (the same routes).  The
    factor 2 makes a step between two wall pixels (height 1) cost ``w`` for
    every ``blend``, so costs stay in map units of wall-hugging length.

Along a route, the :class:`Profile` gives the height (clearance) at every
pixel and marks *bottlenecks*, pixels of height <= ``theta``.  The default
``theta`` is derived from the plan (:func:`default_theta`): 1.25 times the
median clearance (saddle height) of the doors found by
:func:`indoortopo.topology.rooms.segment_rooms`, i.e. "at most a quarter wider than a
typical door of this plan".  :meth:`Router.segments` cuts the route into
room / corridor / door pieces, the raw material for turn-by-turn guidance.
"""

import io as _io
import math
import threading
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from affine import Affine
from scipy import ndimage
from shapely.geometry import LineString

from .. import _compile
from . import _kernels as _rk
from .. import _validate
from ..errors import Arg, ArgumentError, FloorplanError, Message
from .room_input import plan_rooms
from ..io import Floorplan, memory_check, write_bytes_atomic
from ..topology.pyramid import Pyramid, contraction_pyramid
from ..topology.vector import layer_frame, pixel_to_map

__all__ = ["Router", "Route", "Profile", "Segments", "RouteResult", "WEIGHTINGS", "KINDS",
           "ROUTER_BYTES_PER_PIXEL", "route_job", "route_layer", "segment_layer",
           "profile_table", "profile_csv", "write_profile_png", "default_theta"]

WEIGHTINGS = ("height", "plain", "blend")
"""Names of the edge weightings."""

KINDS = ("room", "corridor", "door")
"""Kinds of route segments."""

ROUTER_BYTES_PER_PIXEL = 48
"""Working memory of a router per pixel (pyramid, labels and search arrays)."""

#: A room (or component) is a corridor when its area is at least this many
#: squares of its widest width (2 * max_height): a W x L strip has ratio L / W.
CORRIDOR_RATIO = 4.0

# Step (d_row, d_col) of direction codes 0..7: N, NE, E, SE, S, SW, W, NW.
_STEPS = np.array([(-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)])


# ---------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Route:
    """A shortest route through the plan.

    Attributes
    ----------
    pixels : ndarray of int64, shape (n, 2)
        (row, col) of every pixel on the route, start to goal.
    geometry : shapely.geometry.LineString
        Through the pixel centres, in map coordinates.
    length : float
        Length in map units (sum of the step lengths).
    cost : float
        Sum of the edge weights along the route (the minimised quantity).
    heights : ndarray of int32, shape (n,)
        Height (layers, = chessboard distance to the nearest wall) of every pixel.
    distance : ndarray of float64, shape (n,)
        Distance along the route to every pixel, map units; ``distance[-1] == length``.
    weighting : str
    points : tuple of (float, float)
        The requested start, waypoints and goal, in map coordinates.
    waypoint_index : ndarray of int64, shape (len(points),)
        Index into ``pixels`` of each snapped point.
    settled : int
        Pixels the searches settled (a measure of the work done).
    """

    pixels: np.ndarray
    geometry: LineString
    length: float
    cost: float
    heights: np.ndarray
    distance: np.ndarray
    weighting: str
    points: tuple
    waypoint_index: np.ndarray
    settled: int = 0

    @property
    def start(self):
        return self.points[0]

    @property
    def goal(self):
        return self.points[-1]

    @property
    def via(self):
        return self.points[1:-1]


@dataclass(frozen=True, eq=False)
class Profile:
    """Height along a route and its bottlenecks (the paper's Figure 4).

    Attributes
    ----------
    distance : ndarray of float64, shape (n,)
        Distance along the route, map units.
    height : ndarray of float64, shape (n,)
        Clearance in map units: height in layers times the pixel size
        (``sqrt(|det transform|)``, the side of a square pixel of equal area).
    height_px : ndarray of int32, shape (n,)
        Height in layers.
    bottleneck : ndarray of bool, shape (n,)
        ``height_px <= theta``.
    theta : int
        Threshold in layers.
    pixel_size : float
        Map units per layer used for ``height``.
    """

    distance: np.ndarray
    height: np.ndarray
    height_px: np.ndarray
    bottleneck: np.ndarray
    theta: int
    pixel_size: float

    @property
    def runs(self):
        """ndarray of int64, shape (m, 2): first and last index of each bottleneck run."""
        return _runs(self.bottleneck)


@dataclass(frozen=True, eq=False)
class Segments:
    """A route cut into pieces by rooms (or threshold components).

    Piece ``i`` runs along ``route.pixels[start[i]:stop[i] + 1]``; consecutive
    pieces share their end vertex, so the lengths add up to the route length.

    Attributes
    ----------
    start, stop : ndarray of int64, shape (m,)
        First and last vertex index of each piece.
    kind : ndarray of str, shape (m,)
        ``"room"``, ``"corridor"`` or ``"door"`` (a bottleneck where the route
        passes from one room into another).
    room_id : ndarray of int64, shape (m,)
        Room (or component) of the piece; for a door, the room it leads into.
        0: none (a door piece in components mode at the route's end).
    from_room : ndarray of int64, shape (m,)
        For a door, the room it leaves; otherwise equal to ``room_id``.
    door_id : ndarray of int64, shape (m,)
        Index into ``Rooms.doors`` of a door piece, -1 if unknown or not a door.
    length, cost : ndarray of float64, shape (m,)
        Map units / summed edge weights of each piece.
    min_height : ndarray of int32, shape (m,)
        Lowest height (layers) along each piece.
    by : str
        ``"rooms"`` or ``"tau=N"``.
    """

    start: np.ndarray
    stop: np.ndarray
    kind: np.ndarray
    room_id: np.ndarray
    from_room: np.ndarray
    door_id: np.ndarray
    length: np.ndarray
    cost: np.ndarray
    min_height: np.ndarray
    by: str

    @property
    def count(self):
        return int(self.start.shape[0])


def _runs(mask):
    m = np.asarray(mask, dtype=np.int8)
    d = np.diff(np.r_[0, m, 0])
    return np.stack([np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1], axis=1).astype(np.int64)


# ---------------------------------------------------------------------------
# Argument checks
# ---------------------------------------------------------------------------


def _point(value, name):
    try:
        x, y = value
        x, y = float(x), float(y)
    except (TypeError, ValueError):
        raise ArgumentError(f"{name} must be a pair of numbers (x, y) in map units, got {value!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ArgumentError(f"{name} must be finite map coordinates, got ({x}, {y})")
    return x, y


def _fmt(p):
    return f"({_validate.coord(p[0])}, {_validate.coord(p[1])})"


def _positive(value, name, *, allow_none=True):
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not math.isfinite(value) or value < 0:
        raise ArgumentError(Message(Arg(name, bare=True), f" must be a finite number >= 0, got {value!r}"))
    return float(value)


def _weight_table(step_length, levels, weighting, blend):
    """``(table, bucket_width)`` of a weighting: ``table[k, s]`` for a step in direction ``k``
    between two pixels whose heights sum to ``s``, shape (8, 2 * levels + 1)."""
    s = np.arange(2 * levels + 1, dtype=np.float64)
    s[:2] = 2.0  # sums below 2 never occur (free pixels have height >= 1)
    if weighting == "plain":
        factor = np.ones_like(s)
    elif weighting == "height":
        factor = 1.0 / s
    else:
        factor = (1.0 - blend) + 2.0 * blend / s
    table = np.ascontiguousarray(step_length[:, None] * factor[None, :])
    return table, float(table[:, 2:].min()) * (1.0 - 2.0 ** -20)


# ---------------------------------------------------------------------------
# Router
# ---------------------------------------------------------------------------


class Router:
    """Shortest routes on one plan; build once, query many times.

    Parameters
    ----------
    plan : Floorplan, Pyramid or array_like of bool, shape (rows, cols)
        The plan.  A :class:`~indoortopo.io.Floorplan` brings its transform
        and CRS; a pyramid or mask is in pixel units unless ``transform`` is
        given.
    transform : affine.Affine, optional
        Pixel corner to map coordinates (rasterio convention); only with a
        pyramid or mask.
    crs : str, optional
        WKT of the map coordinates; only with a pyramid or mask.
    pyramid : Pyramid, optional
        The plan's contraction pyramid, if already built (with a Floorplan).
    rooms : Rooms, RoomsResult, label array, rooms layer or path, optional
        The plan's rooms from an earlier ``indoortopo rooms`` run: its
        :class:`~indoortopo.topology.rooms.Rooms` or result, its room label array,
        its ``rooms`` layer (GeoDataFrame) or the path of its GeoPackage or
        ``--labels`` raster (checked against the plan's grid and CRS).
        Default: segmented on first use exactly as ``indoortopo rooms``
        segments the plan (:func:`~indoortopo.topology.jobs.rooms_job`: on a
        Floorplan in metres with openings and furniture), so route
        segments, alternatives and guidance name the rooms of the rooms
        layer.
    room_options : dict, optional
        ``method``, ``openings``, ``furniture`` for that segmentation (as
        ``indoortopo rooms --method/--openings/--furniture``); only without
        ``rooms``.
    weighting : {"height", "plain", "blend"}
        Edge weights; see the module docstring.
    blend : float
        In [0, 1]; the share of the height term for ``weighting="blend"``.
    corner_cutting : bool
        Allow diagonal steps past a blocked orthogonal neighbour.  Default
        False: a diagonal step needs both orthogonal neighbours free.
    snap_tolerance : float, optional
        Largest distance (map units) from a point in a wall to the centre of
        the free pixel it is snapped to.  Default: 5 pixel sizes.

    Raises
    ------
    FloorplanError
        Fewer than two free pixels.

    Notes
    -----
    Queries run an exact bucket Dijkstra compiled with numba (see
    :mod:`indoortopo.routing._kernels`): buckets of width below the smallest
    edge weight, so every node of the lowest bucket is final and no heap is
    needed; the search stops when the goal is settled.  A router reuses its
    work arrays and resets only the part a query touched; queries on one
    router are serialised by a lock (build one router per thread for
    parallel queries).

    Examples
    --------
    >>> import numpy as np
    >>> free = np.zeros((5, 7), bool); free[1:4, 1:6] = True
    >>> r = Router(free, weighting="plain")
    >>> route = r.route((1.5, 2.5), (5.5, 2.5))
    >>> route.pixels.tolist(), route.length
    ([[2, 1], [2, 2], [2, 3], [2, 4], [2, 5]], 4.0)
    """

    def __init__(self, plan, *, transform=None, crs=None, pyramid=None, rooms=None,
                 room_options=None, weighting="height", blend=0.5, corner_cutting=False,
                 snap_tolerance=None):
        self._plan = plan if isinstance(plan, Floorplan) else None
        if isinstance(plan, Floorplan):
            if transform is not None or crs is not None:
                raise ArgumentError("transform and crs come from the Floorplan; do not pass them too")
            transform, crs, free = plan.transform, plan.crs, plan.free
        elif isinstance(plan, Pyramid):
            pyramid, free = plan, plan.free
        else:
            free = _validate.free_mask(plan, "plan")
        if pyramid is None:
            memory_check(free.shape, ROUTER_BYTES_PER_PIXEL + 16, what="routing on this plan")
            pyramid = contraction_pyramid(free)
        elif not isinstance(pyramid, Pyramid) or pyramid.shape != free.shape:
            raise ArgumentError("pyramid must be the Pyramid of this plan (same shape)")
        else:
            memory_check(free.shape, ROUTER_BYTES_PER_PIXEL, what="routing on this plan")
        transform = Affine.identity() if transform is None else transform
        if not isinstance(transform, Affine):
            raise ArgumentError(f"transform must be an affine.Affine, got {type(transform).__name__}")
        if abs(transform.determinant) == 0 or not all(math.isfinite(v) for v in tuple(transform)[:6]):
            raise ArgumentError(f"transform {tuple(transform)[:6]} is degenerate; it must be invertible")
        if crs is not None and not isinstance(crs, str):
            raise ArgumentError(f"crs must be a WKT string or None, got {type(crs).__name__}")
        n_free = int(np.count_nonzero(pyramid.free))
        if n_free < 2:
            raise FloorplanError(
                f"the plan has {n_free} walkable pixel; a route needs at least two connected "
                "walkable pixels (check the free threshold or invert the plan)")
        _validate.choice(weighting, WEIGHTINGS, "weighting")
        blend = _positive(blend, "blend", allow_none=False)
        if blend > 1:
            raise ArgumentError(f"blend must be in [0, 1], got {blend}")
        if not isinstance(corner_cutting, (bool, np.bool_)):
            raise ArgumentError(f"corner_cutting must be True or False, got {corner_cutting!r}")
        self.pyramid = pyramid
        self.transform = transform
        self.crs = crs
        self.weighting = weighting
        self.blend = blend
        self.corner_cutting = bool(corner_cutting)
        if room_options is not None and not isinstance(room_options, dict):
            raise ArgumentError(f"room_options must be a dict (method, openings, furniture), "
                                f"got {type(room_options).__name__}")
        self._room_options = dict(room_options or {})
        self._rooms = None
        if rooms is not None or self._room_options:
            self._rooms = plan_rooms(rooms, pyramid=pyramid, plan=self._plan, transform=transform,
                                     crs=crs, options=self._room_options)
        a, b, _, d, e, _ = tuple(transform)[:6]
        #: map length of a step in each direction code
        self.step_length = np.hypot(_STEPS[:, 1] * a + _STEPS[:, 0] * b,
                                    _STEPS[:, 1] * d + _STEPS[:, 0] * e)
        #: map units per layer, for heights in map units
        self.pixel_size = math.sqrt(abs(transform.determinant))
        tol = 5 * float(max(math.hypot(a, d), math.hypot(b, e)))
        self.snap_tolerance = tol if snap_tolerance is None else _positive(snap_tolerance, "snap_tolerance")
        self._inverse = ~transform
        self._wtab, self._delta = _weight_table(self.step_length, pyramid.levels, weighting, blend)
        self._wtabs = {weighting: (self._wtab, self._delta)}
        self._nbuckets = int(float(self._wtab[:, 2:].max()) / self._delta) + 2
        hp = pyramid._padded
        self._width = hp.shape[1]
        self._hp = hp.reshape(-1)
        n = self._hp.shape[0]
        itype = np.int32 if n < 2 ** 31 - 1 else np.int64
        self._dist = np.where(self._hp > 0, np.inf, -np.inf)
        self._parent = np.zeros(n, dtype=np.uint8)
        self._head = np.full(self._nbuckets, -1, dtype=itype)
        self._pool_node = np.full(2 * n_free + 1024, -1, dtype=itype)  # pushes: ~1.3-2 per pixel
        self._pool_next = np.full(2 * n_free + 1024, -1, dtype=itype)  # (touched now, not in a query)
        structure = np.ones((3, 3), bool) if self.corner_cutting else None
        self._parts, self.n_parts = ndimage.label(pyramid.free, structure=structure)
        self._lock = threading.Lock()

    def __repr__(self):
        return (f"Router(shape={self.pyramid.shape}, weighting={self.weighting!r}, "
                f"corner_cutting={self.corner_cutting}, snap_tolerance={self.snap_tolerance:g})")

    # ---------------------------------------------------------------- rooms, theta

    @property
    def rooms(self):
        """The plan's :class:`~indoortopo.topology.rooms.Rooms` (segmented on first use, as ``indoortopo rooms``)."""
        if self._rooms is None:
            self._rooms = plan_rooms(None, pyramid=self.pyramid, plan=self._plan)
        return self._rooms

    @cached_property
    def default_theta(self):
        """int: the plan's bottleneck threshold in layers, see :func:`default_theta`."""
        return default_theta(self.rooms, self.pyramid)

    # ---------------------------------------------------------------- snapping

    def snap(self, point, name="point"):
        """(row, col) of the free pixel a map point snaps to.

        The pixel containing the point if it is free, else the free pixel
        whose centre is nearest, within ``snap_tolerance``.

        Raises
        ------
        ArgumentError
            The point is outside the plan or farther than the tolerance from
            every free pixel.
        """
        x, y = _point(point, name)
        inv = self._inverse
        col = inv.a * x + inv.b * y + inv.c
        row = inv.d * x + inv.e * y + inv.f
        rows, cols = self.pyramid.shape
        if not (0 <= row < rows and 0 <= col < cols):
            ext = pixel_to_map(self.transform, np.array([[0, 0], [rows, cols]]))
            raise ArgumentError(
                f"{name} {_fmt((x, y))} is outside the plan (x from {_validate.coord(min(ext[:, 0]))} "
                f"to {_validate.coord(max(ext[:, 0]))}, y from {_validate.coord(min(ext[:, 1]))} "
                f"to {_validate.coord(max(ext[:, 1]))}); "
                "give a point on the floorplan, in the plan's CRS")
        r, c = int(row), int(col)
        free = self.pyramid.free
        if free[r, c]:
            return r, c
        tol = self.snap_tolerance
        a, b, _, d, e, _ = tuple(self.transform)[:6]
        reach = int(math.ceil(tol / min(self.step_length[[0, 2]]))) + 1
        r0, r1 = max(r - reach, 0), min(r + reach + 1, rows)
        c0, c1 = max(c - reach, 0), min(c + reach + 1, cols)
        rr, cc = np.nonzero(free[r0:r1, c0:c1])
        if rr.size:
            rr, cc = rr + r0, cc + c0
            dx = (cc + 0.5 - col) * a + (rr + 0.5 - row) * b
            dy = (cc + 0.5 - col) * d + (rr + 0.5 - row) * e
            dd = np.hypot(dx, dy)
            i = int(np.argmin(dd))
            if dd[i] <= tol:
                return int(rr[i]), int(cc[i])
            near = f"the nearest walkable pixel centre is {dd[i]:.4g} map units away"
        else:
            near = "no walkable pixel is near"
        raise ArgumentError(Message(
            f"{name} {_fmt((x, y))} is in a wall or other blocked area and {near}, more than ",
            Arg("snap_tolerance", tol, fmt=".4g"), "; move the point into a room or raise ",
            Arg("snap_tolerance", bare=True)))

    # ---------------------------------------------------------------- queries

    def route(self, start, goal, *, via=()):
        """Shortest route from ``start`` through ``via`` (in order) to ``goal``.

        Parameters
        ----------
        start, goal : (float, float)
            Map coordinates (x, y) in the plan's CRS.
        via : sequence of (float, float)
            Waypoints, visited in order.

        Returns
        -------
        Route

        Raises
        ------
        ArgumentError
            A point outside the plan, in a wall beyond ``snap_tolerance``, in
            a different connected part of the free space than the start, or
            a route that would be a single pixel.
        """
        points, snapped = self.snap_points(start, goal, via=via)
        names = ["start"] + [f"via point {i + 1}" for i in range(len(points) - 2)] + ["goal"]
        w = self._width
        flat = [(r + 1) * w + (c + 1) for r, c in snapped]
        pieces, cost, settled = [np.array([flat[0]], dtype=np.int64)], 0.0, 0
        index = [0]
        with self._lock:
            for i in range(1, len(flat)):
                if flat[i] == flat[i - 1]:
                    index.append(index[-1])
                    continue
                found, lo, hi, n_settled, leg_cost, leg = self._search(flat[i - 1], flat[i])
                if not found:  # pragma: no cover - excluded by the part check
                    raise ArgumentError(f"{names[i]} {_fmt(points[i])} cannot be reached")
                settled += n_settled
                cost += leg_cost
                pieces.append(leg[1:])
                index.append(index[-1] + leg.shape[0] - 1)
        path = np.concatenate(pieces)
        return self.route_from_path(path, cost=cost, points=points,
                                    waypoint_index=np.array(index, dtype=np.int64), settled=settled)

    def snap_points(self, start, goal, *, via=()):
        """The checked map points of a query and the pixels they snap to.

        The checks of :meth:`route` before it searches: every point is a
        pair of finite numbers that :meth:`snap` places on a free pixel,
        all of them in the start's connected part of the free space, and
        not all on one pixel.

        Parameters
        ----------
        start, goal : (float, float)
            Map coordinates (x, y) in the plan's CRS.
        via : sequence of (float, float)
            Waypoints, in order.

        Returns
        -------
        points : tuple of (float, float)
            Start, waypoints and goal as floats.
        pixels : list of (int, int)
            (row, col) of each point's pixel, in the same order.

        Raises
        ------
        ArgumentError
            As :meth:`route`.

        Examples
        --------
        >>> import numpy as np
        >>> free = np.zeros((5, 7), bool); free[1:4, 1:6] = True
        >>> Router(free).snap_points((1.5, 2.5), (5.5, 2.5))
        (((1.5, 2.5), (5.5, 2.5)), [(2, 1), (2, 5)])
        """
        try:
            via = list(via)
        except TypeError:
            raise ArgumentError(f"via must be a sequence of (x, y) points, got {via!r}") from None
        names = ["start"] + [f"via point {i + 1}" for i in range(len(via))] + ["goal"]
        points = [_point(p, n) for p, n in zip([start, *via, goal], names)]
        snapped = [self.snap(p, n) for p, n in zip(points, names)]
        part = [int(self._parts[rc]) for rc in snapped]
        for i in range(1, len(points)):
            if part[i] != part[0]:
                how = ("" if self.corner_cutting else
                       "; without corner cutting, areas touching only at a pixel corner are separate")
                raise ArgumentError(
                    f"{names[i]} {_fmt(points[i])} cannot be reached from start {_fmt(points[0])}: "
                    f"they are in different connected parts of the walkable space{how}; check the "
                    "plan for closed doors or gaps, or move the point")
        if all(s == snapped[0] for s in snapped):
            raise ArgumentError(
                f"start {_fmt(points[0])} and goal {_fmt(points[-1])} snap to the same pixel "
                f"(row {snapped[0][0]}, col {snapped[0][1]}); there is nothing to route")
        return tuple(points), snapped

    def distances_from(self, pixel):
        """Cost of the cheapest route from ``pixel`` to every pixel of the plan.

        One search that settles the whole connected part of ``pixel`` (no
        goal), under the router's weighting.

        Parameters
        ----------
        pixel : (int, int)
            (row, col) of a free pixel, e.g. from :meth:`snap`.

        Returns
        -------
        ndarray of float64, shape (rows, cols)
            Summed edge weights; 0 at ``pixel``, nan where no route reaches
            (walls, other connected parts).  A view into a padded array
            of the router's grid (``(rows + 2, cols + 2)``), yours to keep.

        Notes
        -----
        Runs the bucket Dijkstra of :meth:`route` under the router's lock,
        so the cost to a pixel is exactly the ``cost`` of the route to it.

        Examples
        --------
        >>> import numpy as np
        >>> free = np.zeros((3, 5), bool); free[1, 1:4] = True
        >>> Router(free, weighting="plain").distances_from((1, 1))[1]
        array([nan,  0.,  1.,  2., nan])
        """
        w = self._width
        src = (int(pixel[0]) + 1) * w + (int(pixel[1]) + 1)
        with self._lock:
            found, lo, hi, settled = self._run(src, -1)
            d = self._dist
            out = np.where((d <= 0) & np.isfinite(d), -d, np.nan)
            _rk.reset(d, self._head, lo, hi)
        return out.reshape(-1, w)[1:-1, 1:-1]

    def _run(self, src, dst):
        """The bucket Dijkstra from ``src`` (to ``dst``, -1: everything), its pool grown until it fits.

        Returns ``(found, lo, hi, settled)``; the distances of ``lo..hi``
        stay set for the caller, who resets them (lock held).
        """
        while True:
            try:
                found, lo, hi, settled = _rk.bucket_dijkstra(
                    self._hp, self._wtab, self._width, src, dst, 1.0 / self._delta,
                    self._nbuckets, self.corner_cutting, self._dist, self._parent, self._head,
                    self._pool_node, self._pool_next)
            except BaseException:  # pragma: no cover - e.g. KeyboardInterrupt: restore everything
                _rk.reset(self._dist, self._head, 0, self._dist.shape[0] - 1)
                raise
            if settled >= 0:
                return found, lo, hi, settled
            _rk.reset(self._dist, self._head, lo, hi)  # bucket pool full: grow it, search again
            size = 2 * self._pool_node.shape[0]
            self._pool_node = np.empty(size, dtype=self._pool_node.dtype)
            self._pool_next = np.empty(size, dtype=self._pool_next.dtype)

    def _search(self, src, dst):
        found, lo, hi, settled = self._run(src, dst)
        cost = float(self._dist[dst])
        path = _rk.trace(self._parent, self._width, src, dst) if found else None
        _rk.reset(self._dist, self._head, lo, hi)
        return found, lo, hi, settled, cost, path

    # ---------------------------------------------------------------- the search grid

    @property
    def padded_width(self):
        """int: columns of the padded grid, ``cols + 2``.

        The compiled searches work on the plan padded by one blocked pixel
        on every side, flattened row by row: pixel ``(row, col)`` has the
        *flat index* ``(row + 1) * padded_width + col + 1``
        (:meth:`flat_index`, :meth:`pixels_of`).
        """
        return self._width

    @property
    def padded_heights(self):
        """ndarray of int32, shape ((rows + 2) * (cols + 2),): heights on the padded flat grid.

        0 on walls and the padding.  The router's own array, passed to the
        compiled kernels as it is: read it, never write to it.
        """
        return self._hp

    @property
    def weights(self):
        """ndarray of float64, shape (8, 2 * levels + 1): the edge weights of the router's weighting.

        ``weights[k, h_i + h_j]`` is the weight of a step in direction
        ``k`` (0..7: N, NE, E, SE, S, SW, W, NW) between pixels of heights
        ``h_i`` and ``h_j``.  The router's own table: never write to it.
        """
        return self._wtab

    @property
    def bucket_width(self):
        """float: bucket width of the search, just below the smallest weight of :attr:`weights`."""
        return self._delta

    @property
    def n_buckets(self):
        """int: size of the search's bucket ring for :attr:`weights`."""
        return self._nbuckets

    @property
    def index_dtype(self):
        """numpy.dtype: integer type of flat indices in the search's work arrays (int32 or int64)."""
        return self._pool_node.dtype

    @property
    def parts(self):
        """ndarray of int32, shape (rows, cols): connected part of the free space of every pixel (0: wall).

        8-connected with corner cutting, else 4-connected; two pixels have a
        route between them exactly when their parts are equal and not 0.
        Read it, never write to it.
        """
        return self._parts

    def weight_table(self, weighting=None):
        """``(table, bucket_width)`` of a weighting on this router's geometry and heights.

        Parameters
        ----------
        weighting : {"height", "plain", "blend"}, optional
            Default: the router's; ``"blend"`` uses the router's ``blend``.

        Returns
        -------
        table : ndarray of float64, shape (8, 2 * levels + 1)
            As :attr:`weights` (the very array for the router's own
            weighting; others are built once and kept).  Never write to it.
        bucket_width : float

        Examples
        --------
        >>> import numpy as np
        >>> r = Router(np.ones((3, 3), bool), weighting="height")
        >>> r.weight_table()[0] is r.weights, r.weight_table("plain")[0][:, 2].tolist()
        (True, [1.0, 1.4142135623730951, 1.0, 1.4142135623730951, 1.0, 1.4142135623730951, 1.0, 1.4142135623730951])
        """
        weighting = self.weighting if weighting is None else weighting
        if weighting not in self._wtabs:
            _validate.choice(weighting, WEIGHTINGS, "weighting")
            self._wtabs[weighting] = _weight_table(self.step_length, self.pyramid.levels, weighting,
                                                   self.blend)
        return self._wtabs[weighting]

    def flat_index(self, pixels):
        """Flat indices on the padded grid of ``(row, col)`` pixels.

        Parameters
        ----------
        pixels : array_like of int, shape (2,) or (n, 2)

        Returns
        -------
        int or ndarray of int64, shape (n,)

        Examples
        --------
        >>> import numpy as np
        >>> r = Router(np.ones((3, 4), bool))
        >>> r.flat_index((0, 0)), r.flat_index([[0, 0], [2, 3]]).tolist()
        (7, [7, 22])
        """
        px = np.asarray(pixels)
        if px.ndim == 1:
            return (int(px[0]) + 1) * self._width + (int(px[1]) + 1)
        return (px[:, 0].astype(np.int64) + 1) * self._width + px[:, 1] + 1

    def pixels_of(self, flat):
        """ndarray of int64, shape (n, 2): (row, col) of flat indices on the padded grid.

        Examples
        --------
        >>> import numpy as np
        >>> Router(np.ones((3, 4), bool)).pixels_of(np.array([7, 22])).tolist()
        [[0, 0], [2, 3]]
        """
        w = self._width
        flat = np.asarray(flat)
        return np.stack([flat // w - 1, flat % w - 1], axis=1).astype(np.int64)

    def route_from_path(self, path, *, cost, points, waypoint_index, settled=0):
        """A :class:`Route` along a path of flat indices (for searches built on the router).

        Parameters
        ----------
        path : ndarray of int, shape (n,)
            Flat indices on the padded grid (:meth:`flat_index`) of
            8-adjacent pixels, start to goal.
        cost : float
            The path's cost in the search that found it.
        points : sequence of (float, float)
            The requested start, waypoints and goal (map coordinates).
        waypoint_index : ndarray of int64, shape (len(points),)
            Index into ``path`` of each point.
        settled : int
            Pixels the searches settled.

        Returns
        -------
        Route
        """
        rc = self.pixels_of(path)
        steps = self._step_codes(rc)
        seg = self.step_length[steps]
        distance = np.r_[0.0, np.cumsum(seg)]
        xy = pixel_to_map(self.transform, rc + 0.5)
        heights = self._hp[path].astype(np.int32)
        return Route(pixels=rc, geometry=LineString(xy), length=float(distance[-1]),
                     cost=float(cost), heights=heights, distance=distance,
                     weighting=self.weighting, points=tuple(points), waypoint_index=waypoint_index,
                     settled=int(settled))

    @staticmethod
    def _step_codes(rc):
        d = np.diff(rc, axis=0)
        lut = np.full((3, 3), -1, dtype=np.int64)
        lut[_STEPS[:, 0] + 1, _STEPS[:, 1] + 1] = np.arange(8)
        return lut[d[:, 0] + 1, d[:, 1] + 1]

    def edge_costs(self, route):
        """ndarray of float64, shape (n - 1,): the edge weight of every step of ``route``."""
        rc = route.pixels
        h = self.pyramid.height[rc[:, 0], rc[:, 1]]
        return self._wtab[self._step_codes(rc), h[:-1] + h[1:]]

    # ---------------------------------------------------------------- analysis

    def profile(self, route, *, theta=None):
        """The height :class:`Profile` of ``route`` with bottlenecks at ``theta`` (layers).

        ``theta`` defaults to :attr:`default_theta`.
        """
        theta = self.default_theta if theta is None else _validate.level(theta, "theta")
        h = route.heights
        return Profile(distance=route.distance, height=h * self.pixel_size, height_px=h,
                       bottleneck=h <= theta, theta=int(theta), pixel_size=self.pixel_size)

    def segments(self, route, *, tau=None, theta=None):
        """Cut ``route`` into room, corridor and door pieces.

        Parameters
        ----------
        route : Route
        tau : int, optional
            Segment by the threshold components of layer ``tau`` instead of
            by rooms: runs inside one component are room or corridor pieces,
            runs of height <= ``tau`` between them are door pieces.
        theta : int, optional
            Rooms mode: bottleneck threshold in layers (default
            :attr:`default_theta`).  A run of bottleneck pixels where the
            route passes from one room into another is a door piece.

        Returns
        -------
        Segments

        Notes
        -----
        A room or component piece is a *corridor* when the region's area is
        at least ``CORRIDOR_RATIO`` (4) squares of its widest width
        ``2 * max_height``, i.e. longer than 4 widths.
        """
        rc = route.pixels
        h = route.heights
        n = rc.shape[0]
        door_of = {}
        if tau is None:
            rooms = self.rooms
            theta = self.default_theta if theta is None else _validate.level(theta, "theta")
            lab = rooms.labels[rc[:, 0], rc[:, 1]].astype(np.int64)
            dp = rooms.doors.pixels
            rows, cols = self.pyramid.shape
            door_of = dict(zip((dp[:, 0] * cols + dp[:, 1]).tolist(), rooms.doors.pixel_door.tolist()))
            area, hmax = rooms.area, rooms.max_height
            is_door = np.zeros(n, dtype=bool)
            change = np.flatnonzero(lab[1:] != lab[:-1]) + 1
            for a, b in _runs(h <= theta):
                if np.any((change > a) & (change <= b)):
                    is_door[a:b + 1] = True
            by = "rooms"
        else:
            tau = _validate.level(tau, "tau")
            comps = self.pyramid.components(tau)
            lab = comps.labels[rc[:, 0], rc[:, 1]].astype(np.int64)
            is_door = lab == 0
            idx = np.arange(1, comps.count + 1)
            area = np.bincount(comps.labels.ravel(), minlength=comps.count + 1)[1:]
            hmax = np.asarray(ndimage.maximum(self.pyramid.height, comps.labels, idx)).reshape(-1) \
                if comps.count else np.empty(0)
            by = f"tau={tau}"
        corridor = area >= CORRIDOR_RATIO * (2.0 * np.maximum(hmax, 1)) ** 2
        # pieces of pixels: door runs, then runs of equal label
        key = np.where(is_door, -1, lab)
        brk = np.flatnonzero((key[1:] != key[:-1]) | (is_door[1:] != is_door[:-1])) + 1
        first = np.r_[0, brk]
        last = np.r_[brk - 1, n - 1]
        step_cost = self.edge_costs(route)
        cum_cost = np.r_[0.0, np.cumsum(step_cost)]
        out = {k: [] for k in ("start", "stop", "kind", "room_id", "from_room", "door_id", "min_height")}
        for a, b in zip(first, last):
            stop = min(b + 1, n - 1)
            if stop == a:  # a one-pixel piece at the end: part of the previous one
                if out["stop"]:
                    out["stop"][-1] = stop
                continue
            if is_door[a]:
                before = lab[a - 1] if a > 0 else lab[a]
                after = lab[stop] if b + 1 < n else lab[b]
                lab_in = lab[a:b + 1]
                nz = lab_in[lab_in > 0]
                frm = int(before if before > 0 else (nz[0] if nz.size else 0))
                to = int(after if after > 0 else (nz[-1] if nz.size else 0))
                did = -1
                for i in range(a, b + 1):
                    did = door_of.get(int(rc[i, 0] * self.pyramid.shape[1] + rc[i, 1]), -1)
                    if did >= 0:
                        break
                kind, room, from_room = "door", to, frm
            else:
                room = from_room = int(lab[a])
                did = -1
                kind = "corridor" if room > 0 and corridor[room - 1] else "room"
            out["start"].append(a)
            out["stop"].append(stop)
            out["kind"].append(kind)
            out["room_id"].append(room)
            out["from_room"].append(from_room)
            out["door_id"].append(did)
            out["min_height"].append(int(h[a:stop + 1].min()))
        start = np.array(out["start"], dtype=np.int64)
        stop = np.array(out["stop"], dtype=np.int64)
        dist = route.distance
        return Segments(
            start=start, stop=stop, kind=np.array(out["kind"], dtype=object),
            room_id=np.array(out["room_id"], dtype=np.int64),
            from_room=np.array(out["from_room"], dtype=np.int64),
            door_id=np.array(out["door_id"], dtype=np.int64),
            length=dist[stop] - dist[start], cost=cum_cost[stop] - cum_cost[start],
            min_height=np.array(out["min_height"], dtype=np.int32), by=by)

    # ---------------------------------------------------------------- layers

    def layers(self, route, *, segments=None):
        """``{"route": GeoDataFrame}`` plus ``"segments"`` if given, in the plan's CRS."""
        out = {"route": route_layer(route, transform=self.transform, crs=self.crs)}
        if segments is not None:
            out["segments"] = segment_layer(segments, route, transform=self.transform, crs=self.crs)
        return out


def default_theta(rooms, pyramid):
    """The plan's default bottleneck threshold ``theta`` in layers.

    1.25 times the median clearance (saddle height) of the plan's doors,
    rounded to the nearest layer: a pixel of the route is a bottleneck when
    it is at most a quarter wider than a typical door of this plan.  The
    median ignores the few wide "doors" that furniture or open-plan areas
    create; the margin covers the usual spread of door widths (doors of
    0.8-1.0 m in one building).  Without doors (a single room), a quarter of
    the highest height.  At least 1.

    Examples
    --------
    >>> import numpy as np
    >>> from indoortopo.topology.rooms import segment_rooms
    >>> free = np.zeros((7, 13), bool); free[1:6, 1:6] = free[1:6, 7:12] = True; free[3, 6] = True
    >>> p = contraction_pyramid(free)
    >>> default_theta(segment_rooms(p), p)
    1
    """
    c = rooms.doors.clearance
    if c.size:
        return max(1, int(np.floor(1.25 * np.median(c) + 0.5)))
    return max(1, pyramid.levels // 4)


# ---------------------------------------------------------------------------
# GIS layers and tables
# ---------------------------------------------------------------------------


def route_layer(route, *, transform, crs):
    """One line feature: the route with length, cost, weighting, start/goal, n_via, n_pixels, min_height.

    ``length`` is in map units, ``min_height`` in layers (the narrowest
    point of the route).
    """
    return layer_frame({
        "route_id": np.array([1], dtype=np.int64),
        "length": [route.length],
        "cost": [route.cost],
        "weighting": [route.weighting],
        "start_x": [route.start[0]], "start_y": [route.start[1]],
        "goal_x": [route.goal[0]], "goal_y": [route.goal[1]],
        "n_via": np.array([len(route.via)], dtype=np.int64),
        "n_pixels": np.array([route.pixels.shape[0]], dtype=np.int64),
        "min_height": np.array([int(route.heights.min())], dtype=np.int64),
    }, [route.geometry], crs, transform)


def segment_layer(segments, route, *, transform, crs):
    """Segment lines with seg_id, kind, room_id, from_room, door_id, dist_from, dist_to, length, cost, min_height."""
    xy = np.asarray(route.geometry.coords)
    geoms = [LineString(xy[a:b + 1]) for a, b in zip(segments.start, segments.stop)]
    d = route.distance
    return layer_frame({
        "seg_id": np.arange(1, segments.count + 1, dtype=np.int64),
        "kind": [str(k) for k in segments.kind],
        "room_id": segments.room_id,
        "from_room": segments.from_room,
        "door_id": segments.door_id,
        "dist_from": d[segments.start],
        "dist_to": d[segments.stop],
        "length": segments.length,
        "cost": segments.cost,
        "min_height": segments.min_height.astype(np.int64),
        "by": [segments.by] * segments.count,
    }, geoms, crs, transform)


def profile_table(profile, route=None, *, transform=None):
    """The profile as a pandas DataFrame: distance, height, height_px, bottleneck (and x, y, row, col).

    With ``route`` and ``transform``, adds the map position and pixel of
    every row.
    """
    import pandas as pd
    cols = {"distance": profile.distance, "height": profile.height,
            "height_px": profile.height_px.astype(np.int64),
            "bottleneck": profile.bottleneck.astype(np.int64)}
    if route is not None:
        if transform is not None:
            xy = pixel_to_map(transform, route.pixels + 0.5)
            cols["x"], cols["y"] = xy[:, 0], xy[:, 1]
        cols["row"], cols["col"] = route.pixels[:, 0], route.pixels[:, 1]
    return pd.DataFrame(cols)


def profile_csv(profile, route=None, *, transform=None):
    """The profile table as CSV text (header line, ``\\n`` line ends, full float precision).

    Examples
    --------
    >>> p = Profile(np.array([0.0, 1.5]), np.array([0.1, 0.2]), np.array([1, 2], np.int32),
    ...             np.array([True, False]), 1, 0.1)
    >>> print(profile_csv(p), end="")
    distance,height,height_px,bottleneck
    0.0,0.1,1,1
    1.5,0.2,2,0
    """
    table = profile_table(profile, route, transform=transform)
    lines = [",".join(table.columns)]
    cols = [table[c].to_numpy() for c in table.columns]
    for row in zip(*cols):
        lines.append(",".join(repr(float(v)) if isinstance(v, (float, np.floating)) else str(int(v))
                              for v in row))
    return "\n".join(lines) + "\n"


def _profile_png_bytes(profile, *, title=None, unit="map units"):
    import matplotlib
    from matplotlib.figure import Figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    del matplotlib
    fig = Figure(figsize=(8, 3.2), dpi=120)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    d, hgt = profile.distance, profile.height
    ax.fill_between(d, 0, hgt, step="mid", color="#a6cee3", lw=0)
    ax.plot(d, hgt, drawstyle="steps-mid", color="#1f78b4", lw=1.2, label="height (clearance)")
    th = profile.theta * profile.pixel_size
    ax.axhline(th, color="#e31a1c", lw=0.8, ls="--", label=f"theta = {profile.theta} layers")
    for a, b in profile.runs:
        lo = d[max(a - 1, 0)] * 0.5 + d[a] * 0.5 if a > 0 else d[a]
        hi = d[b] * 0.5 + d[min(b + 1, d.size - 1)] * 0.5
        ax.axvspan(lo, hi if hi > lo else lo + 1e-9, color="#fb9a99", alpha=0.5, lw=0)
    ax.set_xlim(d[0], d[-1] if d[-1] > d[0] else d[0] + 1)
    ax.set_ylim(0, max(float(hgt.max()), th) * 1.08)
    ax.set_xlabel(f"distance along route ({unit})")
    ax.set_ylabel(f"height ({unit})")
    ax.set_title(title or "Height profile along the route (shaded: bottlenecks)")
    ax.legend(loc="upper right", fontsize="small")
    fig.tight_layout()
    buf = _io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def write_profile_png(path, profile, *, title=None, unit="map units"):
    """Plot the height profile (bottlenecks shaded) to a PNG, atomically.

    Returns
    -------
    pathlib.Path
    """
    return write_bytes_atomic(path, _profile_png_bytes(profile, title=title, unit=unit), kind="png")


# ---------------------------------------------------------------------------
# Job
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class RouteResult:
    """Result of :func:`route_job`.

    Attributes
    ----------
    plan : Floorplan
    router : Router
    route : Route
    profile : Profile or None
    segments : Segments or None
    layers : dict of GeoDataFrame
        ``"route"`` and, with segments, ``"segments"``.
    """

    plan: Floorplan
    router: Router
    route: Route
    profile: "Profile | None"
    segments: "Segments | None"
    layers: dict = field(repr=False)

    @cached_property
    def profile_table(self):
        """pandas DataFrame of the profile (None without one)."""
        if self.profile is None:
            return None
        return profile_table(self.profile, self.route, transform=self.plan.transform)


def _job_router(plan, progress, group="route", **router_options):
    """The ``Router`` and the ``Progress`` of a job on ``plan`` (the start of every routing job).

    ``group`` names the kernels the job needs (see :data:`indoortopo._compile.GROUPS`).
    """
    if not isinstance(plan, Floorplan):
        raise TypeError(f"plan must be an indoortopo.io.Floorplan, got {type(plan).__name__}")
    prog = _validate.Progress(progress)
    _compile.prepare(group, prog)
    prog(0.0, "computing heights")
    return Router(plan, **router_options), prog


def route_job(plan, start, goal, *, via=(), weighting="height", blend=0.5, corner_cutting=False,
              snap_tolerance=None, segments=True, profile=True, theta=None, tau=None,
              rooms=None, room_options=None, progress=None):
    """A route on a plan with its segments and height profile, as the CLI and QGIS run it.

    Parameters
    ----------
    plan : Floorplan
    start, goal : (float, float)
        Map coordinates in the plan's CRS.
    via : sequence of (float, float)
        Waypoints in order.
    weighting, blend, corner_cutting, snap_tolerance, rooms, room_options
        As for :class:`Router`.
    segments, profile : bool
        Also cut the route into segments / compute its height profile (both
        need the rooms when ``theta`` or ``tau`` is not given).
    theta : int, optional
        Bottleneck threshold (layers); default :func:`default_theta`.
    tau : int, optional
        Segment by the threshold components of layer ``tau`` instead of rooms.
    progress : callable, optional
        ``progress(fraction, message)``; return False to cancel.

    Returns
    -------
    RouteResult

    Examples
    --------
    >>> import numpy as np
    >>> from indoortopo.io import floorplan_from_array
    >>> free = np.zeros((7, 13), bool); free[1:6, 1:6] = free[1:6, 7:12] = True; free[3, 6] = True
    >>> r = route_job(floorplan_from_array(free, pixel_size=0.5), (1.0, 1.75), (5.5, 1.75))
    >>> round(r.route.length, 3), list(r.segments.kind), sorted(r.layers)
    (4.5, ['room', 'door', 'room'], ['route', 'segments'])
    """
    router, prog = _job_router(plan, progress, weighting=weighting, blend=blend,
                               corner_cutting=corner_cutting, snap_tolerance=snap_tolerance,
                               rooms=rooms, room_options=room_options)
    if theta is not None:
        theta = _validate.level(theta, "theta")
    if tau is not None:
        tau = _validate.level(tau, "tau")
    prog(0.3, "searching the route")
    route = router.route(start, goal, via=via)
    theta_eff = theta if theta is not None else tau  # in components mode, bottleneck = outside layer tau
    need_rooms = (segments and tau is None) or (profile and theta_eff is None)
    if need_rooms:
        prog(0.5, "segmenting rooms and doors")
        router.rooms  # noqa: B018
    prog(0.8, "profile and segments")
    prof = router.profile(route, theta=theta_eff) if profile else None
    segs = router.segments(route, tau=tau, theta=theta) if segments else None
    layers = router.layers(route, segments=segs)
    prog(1.0, f"route of {route.length:.6g} map units, cost {route.cost:.6g}")
    return RouteResult(plan=plan, router=router, route=route, profile=prof, segments=segs,
                       layers=layers)
