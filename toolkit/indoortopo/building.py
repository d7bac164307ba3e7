"""Multi-floor buildings: floor plans joined by stairs, elevators and ramps.

A :class:`Building` is a set of :class:`Floor` s (each a
:class:`~indoortopo.io.Floorplan` with a floor id, level number and
elevation) and a set of :class:`Connector` s (stairs, elevators, ramps:
points or polygons in map coordinates, with the floors they serve).
Topology is extracted per floor in 2D (:func:`building_rooms`); connectors
add *vertical adjacency* edges between the rooms they join, and
:class:`BuildingRouter` finds routes from ``(x, y, floor)`` to ``(x, y,
floor)`` through connectors, optionally through waypoints (``via``), and
:func:`building_alternatives` up to ``k`` distinct routes (other connectors,
other corridors; the rules are in :mod:`indoortopo._building_alternatives`).

The building file
-----------------
A YAML (``.yaml``/``.yml``) or JSON (``.json``) file; relative paths are
relative to the file::

    name: Sample office            # optional
    walking_speed: 1.3             # m/s, converts connector costs in seconds (optional)
    floors:
      - id: F0                     # unique floor id (text)
        level: 0                   # integer level number (default: position in the list)
        elevation: 0.0             # metres (default: 3 m x level)
        raster: sample_floor.tif   # any plan io.read_floorplan reads
        # optional reading options: band, free_threshold, invert, pixel_size
      - id: F1
        level: 1
        elevation: 3.5
        raster: sample_floor2.tif
        # crs: EPSG:25832          # optional: CRS of a raster that has none (PNG + world file)
    connectors: sample_connectors.geojson   # a vector file, or a list (below)

The first floor sets the building's CRS and grid.  A floor in the same CRS
keeps its own raster, whatever its origin and pixel size: floors meet only
through connectors in map coordinates, so nothing needs resampling.  A floor
in another CRS is reprojected onto the first floor's grid (its transform,
shape and CRS; nearest neighbour, blocked outside the floor's raster), and
its ``Floor.reprojected`` and ``Floorplan.source`` say so (``building
validate`` reports it as *info*).  The floors cannot be aligned -- an error
naming the floor, both CRSs and the fix -- when one has a CRS and another
has none, when there is no transformation between the CRSs, when less than
half of the floor's walkable area lies on the first floor's raster (a
warning when any of it is cut off), or when the first floor's pixels are
more than twice as large as the floor's (resampling would close doors; warp
the floor into the building's CRS at its own resolution instead, e.g. with
``gdalwarp -t_srs``).  Floors without a CRS must all be in one local frame.
``crs`` gives the CRS of a georeferenced raster that has none, e.g. a PNG
with a world file; it cannot contradict a raster's own CRS, and it needs
map coordinates (not pixel units or ``pixel_size``).

Connectors are features with the properties ``id`` (text), ``kind``
(``stairs``, ``elevator`` or ``ramp``), ``floors`` (the floor ids it serves:
a JSON list or comma-separated text), and optionally ``cost`` (one
traversal between two consecutive served floors), ``cost_unit`` (``m``
walking-equivalent metres, default, or ``s`` seconds), ``step_free``
(default: true for elevators and ramps, false for stairs) and ``floor``
(the floor the feature is drawn on: features with the same ``id`` and
different ``floor`` give the connector's shape per floor).  The geometry is
a point or a polygon in map coordinates of the building's CRS (the first
floor's), also on floors that were reprojected; a connector layer is not
reprojected, whatever CRS its file declares.  A GeoJSON file is read with the
standard library; other formats (GeoPackage, shapefile) through geopandas.
Inline, a connector is a mapping with the same keys plus ``x`` and ``y``
(a point) or ``polygon`` (a list of ``[x, y]``)::

    connectors:
      - {id: S1, kind: stairs, floors: [F0, F1], x: 413002.5, y: 5317990.0}

Costs
-----
A connector's traversal is converted to *walking-equivalent metres*: its
``cost`` times the number of floor steps (seconds times ``walking_speed``),
or by default from the elevation difference ``dz``: stairs ``4 dz``
(:data:`STAIRS_FACTOR`), ramps ``12 dz`` (:data:`RAMP_FACTOR`, a 1:12
ramp), elevators ``(20 s + dz / 1 m/s) * walking_speed``.  In the route
cost, a walking-equivalent metre costs what a metre walked at the
connector's landings costs in the router's weighting: factor 1 for
``plain``, ``1 / (h_a + h_b)`` for ``height`` and ``(1 - blend) + 2 blend /
(h_a + h_b)`` for ``blend``, where ``h_a, h_b`` are the heights (layers) of
the connector's access pixels on the two floors -- a stairwell is taken to
be as open as its landings.  Metres are converted to map units with the
plan's metres per map unit when known (else a map unit is a metre).
"""

import heapq
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from shapely.geometry import LineString, Point, Polygon, shape

from . import _align
from . import _validate
from ._building_alternatives import (
    _MAX_STRETCH,
    ALTERNATIVE_METHODS,
    MAX_SHARING,
    BuildingAlternative,
    BuildingAlternatives,
    alternatives_for,
    building_alternatives_layer,
)
from ._building_core import BuildingRoute, Leg, Transfer, _at, route_legs_layer
from ._building_guidance import BuildingGuidance, BuildingInstruction, guide_route
from .errors import ArgumentError, FloorplanError, FormatError, InputFileError
from .io import Floorplan, finite_number, parse_json_file, read_yaml, short_repr
from .io import geographic_problem as _geographic_problem, read_floorplan_any_crs as _read_floorplan
from .routing import WEIGHTINGS, Router
from .vector import layer_frame, local_crs, pixel_to_map

__all__ = ["Floor", "Connector", "Building", "Problem", "BuildingRooms", "BuildingRouter",
           "BuildingRoute", "Leg", "Transfer", "CONNECTOR_KINDS", "STAIRS_FACTOR", "RAMP_FACTOR",
           "ELEVATOR_WAIT", "ELEVATOR_SPEED", "STAIRS_PENALTY", "DEFAULT_WALKING_SPEED",
           "load_building", "validate_building", "read_connectors", "connectors_from_frame",
           "building_rooms", "building_route", "connector_layer", "route_legs_layer",
           "building_room_graph", "building_hotspots", "floor_summary", "guide_building",
           "BuildingInstruction", "BuildingGuidance", "building_alternatives", "BuildingAlternatives",
           "BuildingAlternative", "building_alternatives_layer", "ALTERNATIVE_METHODS", "MAX_SHARING"]

CONNECTOR_KINDS = ("stairs", "elevator", "ramp")
"""Kinds of connectors."""

STAIRS_FACTOR = 4.0
"""Walking-equivalent metres per metre of height climbed on stairs."""

RAMP_FACTOR = 12.0
"""Walking-equivalent metres per metre of height on a ramp (a 1:12 slope)."""

ELEVATOR_WAIT = 20.0
"""Seconds of waiting for an elevator, once per ride."""

ELEVATOR_SPEED = 1.0
"""Metres of height per second in an elevator."""

STAIRS_PENALTY = 100.0
"""Walking-equivalent metres added per stairs or ramp use with ``prefer_elevators``."""

DEFAULT_WALKING_SPEED = 1.3
"""Metres per second, to convert connector costs given in seconds."""

DEFAULT_STOREY = 3.0
"""Metres per level for floors without an elevation."""


# ---------------------------------------------------------------------------
# Data
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Floor:
    """One floor of a building.

    Attributes
    ----------
    id : str
        Unique floor id.
    level : int
        Level number (0 ground floor, 1 first floor, -1 basement ...).
    elevation : float
        Floor height above the building's datum, metres.
    plan : Floorplan
    reprojected : str
        Empty if the plan is used as read; otherwise how :class:`Building`
        reprojected it onto the first floor's grid (from which CRS, pixel
        sizes, any walkable area cut off).  Set by :class:`Building`.
    """

    id: str
    level: int
    elevation: float
    plan: Floorplan
    reprojected: str = ""

    def __post_init__(self):
        if not isinstance(self.id, str) or not self.id:
            raise ArgumentError(f"a floor id must be non-empty text, got {self.id!r}")
        if isinstance(self.level, bool) or not isinstance(self.level, (int, np.integer)):
            raise ArgumentError(f"floor {self.id!r}: level must be an integer, got {self.level!r}")
        if not isinstance(self.elevation, (int, float, np.number)) or isinstance(self.elevation, bool) \
                or not math.isfinite(self.elevation):
            raise ArgumentError(f"floor {self.id!r}: elevation must be a finite number of metres, "
                                f"got {self.elevation!r}")
        if not isinstance(self.plan, Floorplan):
            raise ArgumentError(f"floor {self.id!r}: plan must be an indoortopo.io.Floorplan, "
                                f"got {type(self.plan).__name__}")
        if not isinstance(self.reprojected, str):
            raise ArgumentError(f"floor {self.id!r}: reprojected must be text, "
                                f"got {type(self.reprojected).__name__}")


@dataclass(frozen=True, eq=False)
class Connector:
    """Stairs, an elevator or a ramp joining floors.

    Attributes
    ----------
    id : str
    kind : {"stairs", "elevator", "ramp"}
    floors : tuple of str
        The floor ids it serves (at least two).
    geometry : shapely Point or Polygon
        Its shape in map coordinates on every served floor without a shape
        of its own.
    cost : float or None
        One traversal between two consecutive served floors; None: from the
        elevations (see the module docstring).
    cost_unit : {"m", "s"}
        Walking-equivalent metres or seconds.
    step_free : bool
    per_floor : dict
        Floor id -> shape on that floor (from features with a ``floor``).
    """

    id: str
    kind: str
    floors: tuple
    geometry: object = None
    cost: "float | None" = None
    cost_unit: str = "m"
    step_free: "bool | None" = None
    per_floor: dict = field(default_factory=dict)

    def __post_init__(self):
        if not isinstance(self.id, str) or not self.id:
            raise ArgumentError(f"a connector id must be non-empty text, got {self.id!r}")
        if self.kind not in CONNECTOR_KINDS:
            raise ArgumentError(f"connector {self.id!r}: kind must be one of "
                                f"{', '.join(CONNECTOR_KINDS)}, got {self.kind!r}")
        floors = tuple(str(f) for f in self.floors)
        object.__setattr__(self, "floors", floors)
        if self.cost is not None:
            c = self.cost
            if isinstance(c, bool) or not isinstance(c, (int, float, np.number)) or not math.isfinite(c) or c < 0:
                raise ArgumentError(f"connector {self.id!r}: cost must be a number >= 0, got {c!r}")
            object.__setattr__(self, "cost", float(c))
        if self.cost_unit not in ("m", "s"):
            raise ArgumentError(f"connector {self.id!r}: cost_unit must be 'm' (metres) or 's' "
                                f"(seconds), got {self.cost_unit!r}")
        if self.step_free is None:
            object.__setattr__(self, "step_free", self.kind != "stairs")
        elif not isinstance(self.step_free, (bool, np.bool_)):
            raise ArgumentError(f"connector {self.id!r}: step_free must be true or false, "
                                f"got {self.step_free!r}")
        for g in [self.geometry, *self.per_floor.values()]:
            if g is not None and not isinstance(g, (Point, Polygon)):
                raise ArgumentError(f"connector {self.id!r}: geometry must be a point or a polygon, "
                                    f"got {getattr(g, 'geom_type', type(g).__name__)}")
        if self.geometry is None and not self.per_floor:
            raise ArgumentError(f"connector {self.id!r} has no geometry")

    def geometry_on(self, floor):
        """The connector's shape on ``floor`` (None if it has none there)."""
        return self.per_floor.get(floor, self.geometry)


@dataclass(frozen=True)
class Problem:
    """One finding of :func:`validate_building`.

    Attributes
    ----------
    severity : {"error", "warning", "info"}
        ``info`` says what was done (a floor reprojected) and needs no fix.
    where : str
        ``"file"``, ``"floor F0"`` or ``"connector S1"``.
    message : str
    """

    severity: str
    where: str
    message: str

    def __str__(self):
        return f"{self.severity}: {self.where}: {self.message}"


def _same_crs(a, b):
    if a is None or b is None:
        return a is b
    if a == b:
        return True
    try:
        from pyproj import CRS
        return CRS.from_user_input(a) == CRS.from_user_input(b)
    except Exception:  # pragma: no cover - unparsable WKT
        return False


def _crs_name(crs):
    if crs is None:
        return "no CRS"
    try:
        from pyproj import CRS
        c = CRS.from_user_input(crs)
        epsg = c.to_epsg()
        return f"EPSG:{epsg}" if epsg else c.name
    except Exception:  # pragma: no cover
        return "an unreadable CRS"


def _bounds(plan):
    rows, cols = plan.shape
    xy = pixel_to_map(plan.transform, np.array([[0, 0], [0, cols], [rows, 0], [rows, cols]], float))
    return xy[:, 0].min(), xy[:, 1].min(), xy[:, 0].max(), xy[:, 1].max()


def _align_floor(floor, first):
    """``floor`` (in another CRS than ``first``) on the first floor's grid: (Floor, problems).

    Raises FloorplanError when it cannot be aligned (see the module docstring).
    """
    if floor.plan.crs is None or first.plan.crs is None:
        missing, other = (floor, first) if floor.plan.crs is None else (first, floor)
        role = " (the first floor, which sets the building's CRS)" if missing is first else ""
        name = _crs_name(other.plan.crs)
        raise FloorplanError(
            f"floor {missing.id!r}{role} has no CRS but floor {other.id!r} is in {name}, so floor "
            f"{floor.id!r} cannot be reprojected onto the grid of floor {first.id!r}; the floors cannot be "
            f"aligned: georeference the raster of floor {missing.id!r} in {name} (a GeoTIFF with a CRS), or "
            f"give a raster with a world file its CRS with 'crs: {name}' on floor {missing.id!r} in "
            "the building file")
    aligned = _align.onto_grid(floor.plan, first.plan, floor=floor.id, target_floor=first.id)
    problems = []
    if aligned.lost_pixels:
        problems.append(Problem(
            "warning", f"floor {floor.id}",
            f"{_align.percent(aligned.lost)} of its walkable area ({aligned.lost_pixels} pixels) lies outside "
            f"the raster of floor {first.id!r} and was cut off when it was reprojected onto that grid; extend "
            f"the raster of floor {first.id!r} (the first floor sets the building's grid) or list the largest "
            "floor first"))
    return Floor(floor.id, floor.level, floor.elevation, aligned.plan, reprojected=aligned.note), problems


class Building:
    """Floors and the connectors between them.

    Parameters
    ----------
    floors : sequence of Floor
        Unique ids, overlapping in map coordinates.  The first floor sets
        the building's CRS and grid; a floor in another CRS is reprojected
        onto that grid (see "The building file" in the module docstring),
        so ``building.floors`` then holds a new :class:`Floor` for it, with
        ``reprojected`` set.  Floors without a CRS must all be in one frame.
    connectors : sequence of Connector
        Unique ids; geometry in the building's CRS.
    name : str
    walking_speed : float
        Metres per second for connector costs in seconds.

    Raises
    ------
    FloorplanError
        The floors cannot be aligned: a CRS on some floors only, no
        transformation between the CRSs, no (or too little) overlap, or a
        first floor far coarser than a floor to reproject onto its grid.
    ArgumentError
        Duplicate ids, no floors, bad walking speed.

    Notes
    -----
    Connectors are *checked* by :meth:`problems` (a connector in a wall, or
    serving an unknown floor), not on construction, so that a faulty
    building can still be inspected; routing skips a connector on a floor
    where it has no walkable access pixel.

    Examples
    --------
    >>> import numpy as np
    >>> from indoortopo.io import floorplan_from_array
    >>> free = np.zeros((6, 10), bool); free[1:5, 1:9] = True
    >>> plan = floorplan_from_array(free, pixel_size=1.0)
    >>> b = Building([Floor("F0", 0, 0.0, plan), Floor("F1", 1, 3.0, plan)],
    ...              [Connector("S1", "stairs", ["F0", "F1"], Point(1.5, 3.5))])
    >>> b.floor_ids, b.access("S1", "F1"), [str(p) for p in b.problems()]
    (('F0', 'F1'), (2, 1), [])
    """

    def __init__(self, floors, connectors=(), *, name="building", walking_speed=DEFAULT_WALKING_SPEED,
                 source=""):
        floors = tuple(floors)
        connectors = tuple(connectors)
        if not floors:
            raise ArgumentError("a building needs at least one floor")
        for f in floors:
            if not isinstance(f, Floor):
                raise ArgumentError(f"floors must be indoortopo.building.Floor objects, got {type(f).__name__}")
        for c in connectors:
            if not isinstance(c, Connector):
                raise ArgumentError(f"connectors must be Connector objects, got {type(c).__name__}")
        for what, items in (("floor", floors), ("connector", connectors)):
            seen = set()
            for it in items:
                if it.id in seen:
                    raise ArgumentError(f"{what} id {it.id!r} is used twice; ids must be unique")
                seen.add(it.id)
        if isinstance(walking_speed, bool) or not isinstance(walking_speed, (int, float)) \
                or not math.isfinite(walking_speed) or walking_speed <= 0:
            raise ArgumentError(f"walking_speed must be a number of metres per second > 0, got {walking_speed!r}")
        first = floors[0]
        b0 = _bounds(first.plan)
        aligned, align_problems = [first], []
        for f in floors[1:]:
            if not _same_crs(f.plan.crs, first.plan.crs):
                f, probs = _align_floor(f, first)
                aligned.append(f)
                align_problems.extend(probs)
                continue
            aligned.append(f)
            b = _bounds(f.plan)
            if b[0] >= b0[2] or b[2] <= b0[0] or b[1] >= b0[3] or b[3] <= b0[1]:
                raise FloorplanError(
                    f"floor {f.id!r} (x {b[0]:.10g}..{b[2]:.10g}, y {b[1]:.10g}..{b[3]:.10g}) does not overlap "
                    f"floor {first.id!r} (x {b0[0]:.10g}..{b0[2]:.10g}, y {b0[1]:.10g}..{b0[3]:.10g}) in map "
                    "coordinates; the floors cannot be aligned: georeference them in one frame")
        floors = tuple(aligned)
        self.floors = floors
        self.connectors = connectors
        self.name = str(name)
        self.walking_speed = float(walking_speed)
        self.source = str(source)
        self._floor = {f.id: f for f in floors}
        self._conn = {c.id: c for c in connectors}
        self._access = {}
        self._problems = align_problems
        self._check_connectors()

    def __repr__(self):
        return (f"Building({self.name!r}, floors={list(self.floor_ids)}, "
                f"connectors={[c.id for c in self.connectors]})")

    @property
    def floor_ids(self):
        """tuple of str, in the order given."""
        return tuple(f.id for f in self.floors)

    @property
    def crs(self):
        """WKT of the building's CRS, the first floor's (None without); connectors are in it."""
        return self.floors[0].plan.crs

    def floor(self, floor_id):
        """The :class:`Floor` with id ``floor_id`` (ArgumentError if unknown)."""
        key = str(floor_id)
        if key not in self._floor:
            raise ArgumentError(f"floor {floor_id!r} is not in the building; its floors are "
                                f"{', '.join(self.floor_ids)}")
        return self._floor[key]

    def connector(self, connector_id):
        """The :class:`Connector` with id ``connector_id``."""
        if connector_id not in self._conn:
            raise ArgumentError(f"connector {connector_id!r} is not in the building")
        return self._conn[connector_id]

    # -------------------------------------------------------------- checks

    def _locate(self, conn, floor):
        """(row, col) of the connector's access pixel on ``floor``, or a problem message."""
        g = conn.geometry_on(floor.id)
        plan = floor.plan
        inv = ~plan.transform
        rows, cols = plan.shape
        if g is None:
            return f"has no shape on floor {floor.id!r}"
        if isinstance(g, Point):
            x, y = g.x, g.y
            col = inv.a * x + inv.b * y + inv.c
            row = inv.d * x + inv.e * y + inv.f
            if not (0 <= row < rows and 0 <= col < cols):
                return f"point ({x:.10g}, {y:.10g}) is outside the raster of floor {floor.id!r}"
            r, c = int(row), int(col)
            if not plan.free[r, c]:
                return (f"point ({x:.10g}, {y:.10g}) is in a wall (a blocked pixel, row {r}, col {c}) on "
                        f"floor {floor.id!r}; move it onto the walkable floor")
            return (r, c)
        # polygon: free pixels whose centres are inside; the one nearest its representative point
        xs, ys = [], []
        minx, miny, maxx, maxy = g.bounds
        corners = np.array([[minx, miny], [minx, maxy], [maxx, miny], [maxx, maxy]])
        cc = inv.a * corners[:, 0] + inv.b * corners[:, 1] + inv.c
        rr = inv.d * corners[:, 0] + inv.e * corners[:, 1] + inv.f
        r0, r1 = max(int(np.floor(rr.min())), 0), min(int(np.ceil(rr.max())) + 1, rows)
        c0, c1 = max(int(np.floor(cc.min())), 0), min(int(np.ceil(cc.max())) + 1, cols)
        if r0 >= r1 or c0 >= c1:
            return f"polygon is outside the raster of floor {floor.id!r}"
        pr, pc = np.nonzero(plan.free[r0:r1, c0:c1])
        pr, pc = pr + r0, pc + c0
        if pr.size:
            xy = pixel_to_map(plan.transform, np.stack([pr, pc], axis=1) + 0.5)
            from shapely import prepared
            pg = prepared.prep(g)
            inside = np.array([pg.contains(Point(p)) for p in xy], dtype=bool)
            xs, ys = pr[inside], pc[inside]
            xy = xy[inside]
        if len(xs) == 0:
            return (f"polygon has no walkable pixel inside on floor {floor.id!r} (it lies in a wall); "
                    "move it onto the walkable floor")
        rep = g.representative_point()
        i = int(np.argmin(np.hypot(xy[:, 0] - rep.x, xy[:, 1] - rep.y)))
        return (int(xs[i]), int(ys[i]))

    def _check_connectors(self):
        probs = self._problems
        served = {f: 0 for f in self.floor_ids}
        for c in self.connectors:
            where = f"connector {c.id}"
            known = [f for f in c.floors if f in self._floor]
            for f in c.floors:
                if f not in self._floor:
                    probs.append(Problem("error", where, f"serves floor {f!r}, which is not in the "
                                         f"building (floors: {', '.join(self.floor_ids)})"))
            if len(set(c.floors)) < 2:
                probs.append(Problem("error", where, f"serves {len(set(c.floors))} floor(s) "
                                     f"({', '.join(c.floors) or 'none'}); a connector joins at least two"))
            for f in c.per_floor:
                if f not in c.floors:
                    probs.append(Problem("error", where, f"is drawn on floor {f!r} but does not serve "
                                         f"it (floors: {', '.join(c.floors)}); add {f!r} to its floors "
                                         "or move the feature"))
            for f in known:
                res = self._locate(c, self._floor[f])
                if isinstance(res, str):
                    probs.append(Problem("error", where, res))
                else:
                    self._access[(c.id, f)] = res
                    served[f] += 1
        if len(self.floors) > 1:
            for f, n in served.items():
                if n == 0:
                    probs.append(Problem("warning", f"floor {f}", "no connector reaches this floor, so "
                                         "it is unreachable from the other floors; add stairs, an "
                                         "elevator or a ramp serving it"))

    def problems(self):
        """list of :class:`Problem`: connectors in walls, unknown floors, floors without connectors."""
        return list(self._problems)

    def access(self, connector_id, floor_id):
        """(row, col) of the connector's access pixel on the floor, or None if it has none."""
        return self._access.get((connector_id, str(floor_id)))

    def access_xy(self, connector_id, floor_id):
        """Map (x, y) of the access pixel's centre, or None."""
        rc = self.access(connector_id, floor_id)
        if rc is None:
            return None
        xy = pixel_to_map(self.floor(floor_id).plan.transform, np.array([rc], float) + 0.5)[0]
        return float(xy[0]), float(xy[1])

    def connectors_on(self, floor_id, *, step_free=False):
        """Ids of the connectors with an access pixel on the floor (only step-free ones if asked)."""
        return [c.id for c in self.connectors if (c.id, floor_id) in self._access
                and (c.step_free or not step_free)]

    def traversal_metres(self, connector_id, floor_a, floor_b):
        """Walking-equivalent metres of riding/climbing the connector from floor_a to floor_b.

        Examples
        --------
        >>> import numpy as np
        >>> from indoortopo.io import floorplan_from_array
        >>> free = np.zeros((4, 4), bool); free[1:3, 1:3] = True
        >>> plan = floorplan_from_array(free, pixel_size=1.0)
        >>> b = Building([Floor("A", 0, 0.0, plan), Floor("B", 1, 3.5, plan)],
        ...              [Connector("S", "stairs", ["A", "B"], Point(1.5, 1.5)),
        ...               Connector("E", "elevator", ["A", "B"], Point(2.5, 2.5))])
        >>> b.traversal_metres("S", "A", "B"), round(b.traversal_metres("E", "A", "B"), 2)
        (14.0, 30.55)
        """
        c = self.connector(connector_id)
        fa, fb = self.floor(floor_a), self.floor(floor_b)
        if c.cost is not None:
            served = sorted((self._floor[f] for f in c.floors if f in self._floor),
                            key=lambda f: (f.level, f.elevation))
            ids = [f.id for f in served]
            steps = abs(ids.index(fa.id) - ids.index(fb.id))
            unit = self.walking_speed if c.cost_unit == "s" else 1.0
            return c.cost * steps * unit
        dz = abs(fa.elevation - fb.elevation)
        if c.kind == "stairs":
            return STAIRS_FACTOR * dz
        if c.kind == "ramp":
            return RAMP_FACTOR * dz
        return (ELEVATOR_WAIT + dz / ELEVATOR_SPEED) * self.walking_speed


# ---------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------


def _read_spec(path):
    p = Path(path).expanduser()
    if not p.is_file():
        raise InputFileError(f"building file {str(p)!r} does not exist; give the path of a .yaml or "
                             ".json building file")
    if p.suffix.lower() in (".yaml", ".yml"):
        spec = read_yaml(p, what="building file")
    elif p.suffix.lower() == ".json":
        spec = parse_json_file(p)
    else:
        raise FormatError(f"{p}: a building file must end in .yaml, .yml or .json")
    if not isinstance(spec, dict):
        raise FormatError(f"{p}: the building file must be a mapping with 'floors' and 'connectors'")
    return p, spec


def _number(value, key, where, *, integer=False):
    """A finite number of the building file (text such as ``"3.0"`` accepted), else FormatError."""
    if isinstance(value, str):
        try:
            value = int(value) if integer and value.strip().lstrip("+-").isdigit() else float(value)
        except ValueError:
            pass
    return finite_number(value, key, where, integer=integer)


def _floors_list(value):
    """Floor ids from a list, ``"F1,F2"``, ``"F1;F2"`` or list-like text (``'["F1", "F2"]'``)."""
    if isinstance(value, str):
        parts = value.strip().strip("[](){}").replace(";", ",").split(",")
        return [s.strip().strip("'\"").strip() for s in parts if s.strip().strip("'\"").strip()]
    if isinstance(value, (list, tuple, np.ndarray)):
        return [str(v) for v in value]
    if value is None:
        return []
    return [str(value)]


def _bool(value, where):
    if value is None or isinstance(value, bool):
        return value
    if isinstance(value, (int, np.integer)) and value in (0, 1):
        return bool(value)
    if isinstance(value, str) and value.strip().lower() in ("true", "yes", "1", "false", "no", "0"):
        return value.strip().lower() in ("true", "yes", "1")
    raise FormatError(f"{where}: step_free must be true or false, got {value!r}")


def _records_to_connectors(records, where):
    """Group feature records (props, geometry) by id into Connectors."""
    groups = {}
    for i, (props, geom) in enumerate(records):
        cid = props.get("id")
        if cid is None or str(cid).strip() == "":
            raise FormatError(f"{where}: feature {i + 1} has no 'id'")
        groups.setdefault(str(cid), []).append((props, geom))
    out = []
    for cid, items in groups.items():
        merged = {}
        for pr, _ in items:
            for k, v in pr.items():
                if v is not None and k not in merged:
                    merged[k] = v
        props = merged
        geometry, per_floor = None, {}
        for pr, g in items:
            if g is None or g.is_empty:
                raise FormatError(f"{where}: connector {cid!r} has a feature without geometry")
            if g.geom_type == "MultiPoint" and len(g.geoms) == 1:
                g = g.geoms[0]
            if g.geom_type == "MultiPolygon" and len(g.geoms) == 1:
                g = g.geoms[0]
            if g.geom_type not in ("Point", "Polygon"):
                raise FormatError(f"{where}: connector {cid!r} is a {g.geom_type}; use a point or a polygon")
            fl = pr.get("floor")
            if fl is None or str(fl) == "":
                if geometry is not None:
                    raise FormatError(f"{where}: connector {cid!r} has several features without a "
                                      "'floor'; give each feature the floor it is drawn on")
                geometry = g
            else:
                per_floor[str(fl)] = g
        cost = props.get("cost")
        cost = None if cost is None or cost == "" else _number(cost, "cost", f"{where}: connector {cid!r}")
        unit = str(props.get("cost_unit") or "m").strip().lower()
        unit = {"metres": "m", "meters": "m", "seconds": "s", "sec": "s"}.get(unit, unit)
        try:
            out.append(Connector(
                id=cid, kind=str(props.get("kind", "")).strip().lower(),
                floors=_floors_list(props.get("floors")), geometry=geometry, cost=cost,
                cost_unit=unit, step_free=_bool(props.get("step_free"), f"{where}: connector {cid!r}"),
                per_floor=per_floor))
        except ArgumentError as exc:
            raise FormatError(f"{where}: {exc}") from None
    return out


def read_connectors(path):
    """Connectors from a vector file (GeoJSON read directly; other formats through geopandas).

    Returns
    -------
    list of Connector
    """
    p = Path(path).expanduser()
    if not p.is_file():
        raise InputFileError(f"connector layer {str(p)!r} does not exist")
    records = []
    if p.suffix.lower() in (".geojson", ".json"):
        data = parse_json_file(p, kind="GeoJSON")
        feats = data.get("features") if isinstance(data, dict) else None
        if feats is None:
            raise FormatError(f"{p}: expected a GeoJSON FeatureCollection")
        for f in feats:
            g = f.get("geometry")
            records.append((dict(f.get("properties") or {}), shape(g) if g else None))
    else:
        import geopandas as gpd
        try:
            gdf = gpd.read_file(p)
        except Exception as exc:
            raise FormatError(f"cannot read connector layer {p}: {exc}") from None
        return connectors_from_frame(gdf, where=str(p))
    return _records_to_connectors(records, str(p))


def connectors_from_frame(frame, *, where="connector layer"):
    """Connectors from a GeoDataFrame (columns as in a connector file; ``floors`` comma text or list).

    Returns
    -------
    list of Connector
    """
    gname = frame.geometry.name
    cols = [c for c in frame.columns if c != gname]
    records = []
    for _, row in frame.iterrows():
        props = {}
        for c in cols:
            v = row[c]
            if isinstance(v, float) and math.isnan(v):
                v = None
            props[c] = v
        records.append((props, row[gname]))
    return _records_to_connectors(records, where)


def _inline_connectors(items, where):
    records = []
    for i, it in enumerate(items):
        if not isinstance(it, dict):
            raise FormatError(f"{where}: connector {i + 1} must be a mapping")
        name = f"{where}: connector {short_repr(it.get('id', i + 1))}"
        if "polygon" in it:
            ring = it["polygon"]
            if not isinstance(ring, list) or not all(isinstance(v, list) and len(v) == 2 for v in ring):
                raise FormatError(f"{name}: 'polygon' must be a list of [x, y] pairs, got {short_repr(ring)}")
            g = Polygon([(_number(x, "polygon x", name), _number(y, "polygon y", name)) for x, y in ring])
        elif "x" in it and "y" in it:
            g = Point(_number(it["x"], "x", name), _number(it["y"], "y", name))
        else:
            raise FormatError(f"{name} needs x and y, or polygon")
        records.append(({k: v for k, v in it.items() if k not in ("x", "y", "polygon")}, g))
    return _records_to_connectors(records, where)


_READ_KEYS = ("band", "free_threshold", "invert", "pixel_size")


def _floor_crs(plan, value, opts):
    """``plan`` with the CRS of a floor's ``crs`` key (FormatError if it cannot have it)."""
    from rasterio.crs import CRS
    from rasterio.errors import CRSError
    key = f"'crs: {value}'"
    wkt = None
    if isinstance(value, (str, int)) and not isinstance(value, bool) and str(value).strip():
        try:
            wkt = CRS.from_user_input(value).to_wkt() or None
        except (CRSError, TypeError, ValueError):
            wkt = None
    if wkt is None:
        raise FormatError(f"{key} is not a coordinate reference system; give 'EPSG:nnnn' or WKT")
    name = _crs_name(wkt)
    if plan.crs is not None:
        if _same_crs(plan.crs, wkt):
            return plan
        raise FormatError(f"{key} contradicts the raster's own CRS, {_crs_name(plan.crs)}; remove the "
                          "key (a floor in another CRS than the first floor's is reprojected onto its grid) "
                          "or fix the raster's CRS")
    if "pixel_size" in opts:
        raise FormatError(f"{key} cannot be combined with pixel_size: pixel_size gives a local frame with "
                          f"its origin at (0, 0), not map coordinates in {name}; georeference the raster with "
                          "a world file instead")
    if plan.transform.is_identity:
        raise FormatError(f"{key}: the raster has no georeferencing (pixel units), so it has no map "
                          f"coordinates in {name}; add a world file beside it (or georeference it, e.g. with "
                          "the QGIS Georeferencer)")
    return Floorplan(plan.free, plan.transform, wkt, f"{plan.source}, crs {name} from the building file")


def _parse(path):
    """(Building or None, problems); raises only when the file itself is unreadable."""
    p, spec = _read_spec(path)
    base = p.parent
    problems = []
    floors_spec = spec.get("floors")
    if not isinstance(floors_spec, list) or not floors_spec:
        raise FormatError(f"{p}: 'floors' must be a non-empty list of floors (id, level, elevation, raster)")
    floors = []
    for i, fs in enumerate(floors_spec):
        if not isinstance(fs, dict):
            raise FormatError(f"{p}: floor {i + 1} must be a mapping with id and raster")
        fid = str(fs.get("id", f"F{i}"))
        where = f"floor {fid}"
        raster = fs.get("raster")
        if not raster:
            problems.append(Problem("error", where, "has no 'raster'"))
            continue
        rp = Path(str(raster)).expanduser()
        rp = rp if rp.is_absolute() else base / rp
        if not rp.exists():
            problems.append(Problem("error", where, f"raster {str(rp)!r} does not exist; fix the path "
                                    "(relative paths are relative to the building file)"))
            continue
        opts = {k: fs[k] for k in _READ_KEYS if fs.get(k) is not None}
        try:
            plan = _read_floorplan(rp, band=opts.get("band"), free_threshold=opts.get("free_threshold"),
                                   invert=opts.get("invert", False), pixel_size=opts.get("pixel_size"),
                                   geographic_ok=True)
        except Exception as exc:  # every reading error becomes a problem
            problems.append(Problem("error", where, f"cannot read {rp}: {exc}"))
            continue
        if fs.get("crs") is not None:
            try:
                plan = _floor_crs(plan, fs["crs"], opts)
            except FormatError as exc:
                problems.append(Problem("error", where, f"raster {rp.name}: {exc}"))
                continue
        geographic = None if floors else _geographic_problem(plan, f"raster {rp}")
        if geographic:  # the first floor sets the building's grid; later ones are reprojected onto it
            problems.append(Problem("error", where, f"{geographic} (the first floor sets the building's "
                                    "grid; later floors in another CRS are reprojected onto it)"))
            continue
        try:
            level = _number(fs.get("level", i), "level", f"{p}: floor {fid}", integer=True)
            elev = fs.get("elevation")
            elev = DEFAULT_STOREY * level if elev is None else _number(elev, "elevation", f"{p}: floor {fid}")
            floors.append(Floor(fid, level, float(elev), plan))
        except (ArgumentError, FormatError, TypeError, ValueError) as exc:
            problems.append(Problem("error", where, str(exc)))
    ids = [str(fs.get("id", f"F{i}")) for i, fs in enumerate(floors_spec) if isinstance(fs, dict)]
    for d in sorted({x for x in ids if ids.count(x) > 1}):
        problems.append(Problem("error", f"floor {d}", "the id is used twice; floor ids must be unique"))
    conn_spec = spec.get("connectors", [])
    connectors = []
    try:
        if isinstance(conn_spec, str):
            cp = Path(conn_spec).expanduser()
            cp = cp if cp.is_absolute() else base / cp
            connectors = read_connectors(cp)
        elif isinstance(conn_spec, list):
            connectors = _inline_connectors(conn_spec, str(p))
        elif conn_spec is not None:
            raise FormatError(f"{p}: 'connectors' must be a file path or a list")
    except (FormatError, InputFileError) as exc:
        problems.append(Problem("error", "connectors", str(exc)))
    building = None
    if floors and not any(pr.where.startswith("floor") and pr.severity == "error" and "twice" in pr.message
                          for pr in problems):
        try:
            building = Building(floors, connectors, name=spec.get("name", p.stem),
                                walking_speed=_number(spec.get("walking_speed", DEFAULT_WALKING_SPEED),
                                                      "walking_speed", str(p)),
                                source=str(p))
            problems.extend(Problem("info", f"floor {f.id}", f.reprojected)
                            for f in building.floors if f.reprojected)
            # a floor left out for its own error (missing raster...) is not "unknown" to
            # the connectors that serve it: that error is already listed
            skipped = set(ids) - {f.id for f in floors}
            problems.extend(pr for pr in building.problems()
                            if not any(pr.message.startswith(f"serves floor {f!r}, which is not")
                                       for f in skipped))
        except (ArgumentError, FloorplanError, FormatError) as exc:
            problems.append(Problem("error", "building", str(exc)))
    return building, problems


def validate_building(path):
    """Check a building file; list of :class:`Problem` (empty when all is well).

    Reports missing or unreadable rasters, floors that cannot be aligned,
    malformed connectors, connectors in a wall, serving unknown floors or
    drawn on a floor they do not serve, and floors no connector reaches.
    Floors reprojected onto the first floor's grid are listed as ``info``
    (and as a warning if some of their walkable area was cut off).

    Raises
    ------
    InputFileError, FormatError
        Only when the building file itself is missing or unreadable.
    """
    return _parse(path)[1]


def load_building(path):
    """Read a building file (see the module docstring).

    Returns
    -------
    Building

    Raises
    ------
    FormatError
        The file has errors (all are listed; ``indoortopo building validate``
        shows them too).  Warnings (a floor without connectors) and info (a
        floor reprojected) do not raise.
    """
    building, problems = _parse(path)
    errors = [pr for pr in problems if pr.severity == "error"]
    if errors or building is None:
        raise FormatError(f"building file {path} has {len(errors)} error(s):\n  "
                          + "\n  ".join(str(e) for e in errors))
    return building


# ---------------------------------------------------------------------------
# Rooms
# ---------------------------------------------------------------------------


def _map_units_per_metre(plan):
    m = plan.metres_per_pixel
    if not m:
        return 1.0
    w, h = plan.pixel_size
    return 0.5 * (w + h) / m


def connector_layer(building):
    """Connector access points, one per connector and served floor.

    Columns: connector, kind, floor, level, elevation, floors (comma text),
    step_free, cost, cost_unit, row, col.  The geometry is the access
    pixel's centre (the node routes use), for a polygon connector too.
    """
    cols = {k: [] for k in ("connector", "kind", "floor", "level", "elevation", "floors", "step_free",
                            "cost", "cost_unit", "row", "col")}
    geoms = []
    for c in building.connectors:
        for f in c.floors:
            rc = building.access(c.id, f)
            if rc is None:
                continue
            fl = building.floor(f)
            cols["connector"].append(c.id)
            cols["kind"].append(c.kind)
            cols["floor"].append(f)
            cols["level"].append(int(fl.level))
            cols["elevation"].append(float(fl.elevation))
            cols["floors"].append(",".join(c.floors))
            cols["step_free"].append(int(bool(c.step_free)))
            cols["cost"].append(float("nan") if c.cost is None else c.cost)
            cols["cost_unit"].append(c.cost_unit)
            cols["row"].append(int(rc[0]))
            cols["col"].append(int(rc[1]))
            geoms.append(Point(building.access_xy(c.id, f)))
    for k in ("level", "step_free", "row", "col"):
        cols[k] = np.array(cols[k], dtype=np.int64)
    f0 = building.floors[0].plan
    return layer_frame(cols, geoms, building.crs, f0.transform)


@dataclass(frozen=True, eq=False)
class BuildingRooms:
    """Result of :func:`building_rooms`.

    Attributes
    ----------
    building : Building
    floors : dict
        Floor id -> :class:`~indoortopo.jobs.RoomsResult`.
    vertical : list of dict
        Vertical adjacency edges: connector, kind, floor_a, room_a, floor_b,
        room_b, metres (walking equivalent), step_free.
    layers : dict of GeoDataFrame
        ``rooms``, ``doors``, ``adjacency`` (door and connector edges),
        ``connectors``; each with a ``floor`` column.
    """

    building: Building
    floors: dict
    vertical: list
    layers: dict = field(repr=False)


def _sorted_served(building, c):
    fl = [building.floor(f) for f in c.floors if f in building.floor_ids]
    return [f.id for f in sorted(fl, key=lambda f: (f.level, f.elevation))]


def building_rooms(building, *, method="merge", progress=None):
    """Rooms, doors and the building's room graph with vertical adjacency.

    Parameters
    ----------
    building : Building
    method : str
        Room method, as for :func:`indoortopo.jobs.rooms_job`.
    progress : callable, optional

    Returns
    -------
    BuildingRooms

    Notes
    -----
    A connector adds one vertical edge between the rooms of its access
    pixels on each pair of *consecutive* served floors (by level).  Room ids
    are per floor; ``room_key`` (``"F0:12"``) is unique in the building.
    """
    import pandas as pd

    from .jobs import rooms_job  # lazy: jobs loads the rooms stage's numba kernels; only rooms need it
    if not isinstance(building, Building):
        raise ArgumentError(f"building must be an indoortopo.building.Building, got {type(building).__name__}")
    prog = _validate.Progress(progress)
    results = {}
    n = len(building.floors)
    for i, fl in enumerate(building.floors):
        prog(i / (n + 1), f"floor {fl.id}: rooms")
        results[fl.id] = rooms_job(fl.plan, method=method, progress=prog.sub(i / (n + 1), (i + 1) / (n + 1)))
    prog(n / (n + 1), "vertical adjacency")
    parts = {"rooms": [], "doors": [], "adjacency": []}
    for fl in building.floors:
        lay = results[fl.id].layers
        for key in parts:
            g = lay[key].copy()
            g.insert(0, "floor", fl.id)
            g.insert(1, "level", int(fl.level))
            g.insert(2, "elevation", float(fl.elevation))
            if key == "rooms":
                g.insert(3, "room_key", [f"{fl.id}:{r}" for r in g["room_id"]])
            if key == "adjacency":
                g.insert(3, "kind", "door")
                g["floor_a"] = fl.id
                g["floor_b"] = fl.id
                g["connector"] = ""
                g["metres"] = np.nan
                g["step_free"] = 1
            parts[key].append(g)
    vertical, vgeoms = [], []
    for c in building.connectors:
        served = [f for f in _sorted_served(building, c) if building.access(c.id, f) is not None]
        for fa, fb in zip(served[:-1], served[1:]):
            ra, rb = building.access(c.id, fa), building.access(c.id, fb)
            la, lb = results[fa].rooms, results[fb].rooms
            room_a, room_b = int(la.labels[ra]), int(lb.labels[rb])
            ta, tb = building.floor(fa).plan.transform, building.floor(fb).plan.transform
            pts = []
            if room_a > 0:
                pts.append(pixel_to_map(ta, la.rep[room_a - 1][None, :] + 0.5)[0])
            pts.append(np.array(building.access_xy(c.id, fa)))
            pts.append(np.array(building.access_xy(c.id, fb)))
            if room_b > 0:
                pts.append(pixel_to_map(tb, lb.rep[room_b - 1][None, :] + 0.5)[0])
            vertical.append({"connector": c.id, "kind": c.kind, "floor_a": fa, "room_a": room_a,
                             "floor_b": fb, "room_b": room_b,
                             "metres": building.traversal_metres(c.id, fa, fb),
                             "step_free": int(bool(c.step_free))})
            vgeoms.append(LineString(pts))
    f0 = building.floors[0]
    crs_out = local_crs(building.crs, f0.plan.transform)
    layers = {k: pd.concat(v, ignore_index=True) for k, v in parts.items()}
    import geopandas as gpd
    layers = {k: gpd.GeoDataFrame(v, geometry="geometry", crs=crs_out) for k, v in layers.items()}
    if vertical:
        fa_level = {f.id: (int(f.level), float(f.elevation)) for f in building.floors}
        vt = gpd.GeoDataFrame({
            "floor": [v["floor_a"] for v in vertical],
            "level": np.array([fa_level[v["floor_a"]][0] for v in vertical], dtype=np.int64),
            "elevation": [fa_level[v["floor_a"]][1] for v in vertical],
            "kind": [v["kind"] for v in vertical],
            "door_id": np.full(len(vertical), -1, dtype=np.int64),
            "room_a": np.array([v["room_a"] for v in vertical], dtype=np.int64),
            "room_b": np.array([v["room_b"] for v in vertical], dtype=np.int64),
            "floor_a": [v["floor_a"] for v in vertical], "floor_b": [v["floor_b"] for v in vertical],
            "connector": [v["connector"] for v in vertical],
            "metres": [v["metres"] for v in vertical],
            "step_free": np.array([v["step_free"] for v in vertical], dtype=np.int64),
        }, geometry=vgeoms, crs=crs_out)
        adj = layers["adjacency"]
        layers["adjacency"] = gpd.GeoDataFrame(pd.concat([adj, vt[list(adj.columns)]], ignore_index=True),
                                               geometry="geometry", crs=crs_out)
    layers["adjacency"]["step_free"] = layers["adjacency"]["step_free"].astype(np.int64)
    layers["connectors"] = connector_layer(building)
    prog(1.0, f"{sum(r.rooms.count for r in results.values())} rooms on {n} floors, "
              f"{len(vertical)} vertical edges")
    return BuildingRooms(building=building, floors=results, vertical=vertical, layers=layers)


# ---------------------------------------------------------------------------
# Routing
# ---------------------------------------------------------------------------


def _node_point(value, name):
    try:
        x, y, f = value
        x, y = float(x), float(y)
    except (TypeError, ValueError):
        raise ArgumentError(f"{name} must be (x, y, floor), got {value!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ArgumentError(f"{name} must have finite coordinates, got ({x}, {y})")
    return x, y, str(f)


class BuildingRouter:
    """Routes through a building; one :class:`~indoortopo.routing.Router` per floor.

    Parameters
    ----------
    building : Building
    weighting, blend, corner_cutting, snap_tolerance
        As for :class:`~indoortopo.routing.Router`, on every floor.
    step_free : bool
        Use only step-free connectors (elevators, ramps, and stairs marked
        step_free).
    prefer_elevators : bool
        Add ``stairs_penalty`` walking-equivalent metres to every use of
        stairs or a ramp, so that an elevator is taken unless it is a detour
        of more than that.
    stairs_penalty : float
        Metres; default :data:`STAIRS_PENALTY`.

    Notes
    -----
    The route is exact: the graph has a node per connector and served floor
    plus start and goal; its edges are the floor routers' shortest-path
    costs between nodes on one floor (single-source searches from every
    connector's access pixel, cached per floor) and the connector costs
    between floors.  A small Dijkstra on this graph picks the connectors;
    the legs are then routed by the floor routers.
    """

    def __init__(self, building, *, weighting="height", blend=0.5, corner_cutting=False,
                 snap_tolerance=None, step_free=False, prefer_elevators=False,
                 stairs_penalty=STAIRS_PENALTY):
        if not isinstance(building, Building):
            raise ArgumentError(f"building must be an indoortopo.building.Building, got {type(building).__name__}")
        _validate.choice(weighting, WEIGHTINGS, "weighting")
        for name, v in (("step_free", step_free), ("prefer_elevators", prefer_elevators)):
            if not isinstance(v, (bool, np.bool_)):
                raise ArgumentError(f"{name} must be True or False, got {v!r}")
        if isinstance(stairs_penalty, bool) or not isinstance(stairs_penalty, (int, float)) \
                or not math.isfinite(stairs_penalty) or stairs_penalty < 0:
            raise ArgumentError(f"stairs_penalty must be a number of metres >= 0, got {stairs_penalty!r}")
        self.building = building
        self.weighting = weighting
        self.step_free = bool(step_free)
        self.prefer_elevators = bool(prefer_elevators)
        self.stairs_penalty = float(stairs_penalty)
        self._opts = dict(weighting=weighting, blend=blend, corner_cutting=corner_cutting,
                          snap_tolerance=snap_tolerance)
        self._routers = {}
        self._matrix = {}
        self._blend = float(blend) if isinstance(blend, (int, float)) and not isinstance(blend, bool) else 0.5

    def router(self, floor_id):
        """The floor's :class:`~indoortopo.routing.Router` (built on first use)."""
        fl = self.building.floor(floor_id)
        if fl.id not in self._routers:
            self._routers[fl.id] = Router(fl.plan, **self._opts)
        return self._routers[fl.id]

    def _connector_distances(self, floor_id):
        """{(a, b): cost} between the access pixels of all connectors on the floor."""
        if floor_id not in self._matrix:
            r = self.router(floor_id)
            ids = self.building.connectors_on(floor_id)
            m = {}
            for a in ids:
                dist = r.distances_from(self.building.access(a, floor_id))
                for b in ids:
                    m[(a, b)] = _at(dist, self.building.access(b, floor_id))
            self._matrix[floor_id] = m
        return self._matrix[floor_id]

    def transfer_cost(self, connector_id, floor_a, floor_b):
        """(metres, cost) of a connector traversal under this router's options."""
        b = self.building
        c = b.connector(connector_id)
        metres = b.traversal_metres(connector_id, floor_a, floor_b)
        extra = self.stairs_penalty if (self.prefer_elevators and c.kind != "elevator") else 0.0
        upm = _map_units_per_metre(b.floor(floor_a).plan)
        if self.weighting == "plain":
            factor = 1.0
        else:
            ra, rb = b.access(connector_id, floor_a), b.access(connector_id, floor_b)
            hs = float(self.router(floor_a).pyramid.height[ra] + self.router(floor_b).pyramid.height[rb])
            factor = 1.0 / hs if self.weighting == "height" else (1.0 - self._blend) + 2.0 * self._blend / hs
        return metres, (metres + extra) * upm * factor

    def _usable(self, cid):
        return self.building.connector(cid).step_free or not self.step_free

    def route(self, start, goal, *, via=()):
        """Shortest route from ``start`` through ``via`` (in order) to ``goal``.

        Parameters
        ----------
        start, goal : (x, y, floor)
            Map coordinates in the floors' CRS and a floor id.
        via : sequence of (x, y, floor)
            Waypoints, visited in order (as ``via`` of
            :meth:`indoortopo.routing.Router.route`, with a floor each).

        Returns
        -------
        BuildingRoute
            The shortest routes between consecutive points, joined: its
            cost is the sum of theirs.  The two legs that meet at a waypoint
            are one leg (a floor visit) through it, so a leg may pass
            waypoints (``Leg.waypoints``).

        Raises
        ------
        ArgumentError
            Unknown floor, a point off the walkable floor, or no route: the
            floor of the goal (or of a waypoint) has no (step-free)
            connector, or none is reachable.

        Examples
        --------
        >>> import numpy as np
        >>> from indoortopo.io import floorplan_from_array
        >>> free = np.zeros((6, 12), bool); free[1:5, 1:11] = True
        >>> plan = floorplan_from_array(free, pixel_size=1.0)
        >>> b = Building([Floor("F0", 0, 0.0, plan), Floor("F1", 1, 3.0, plan)],
        ...              [Connector("S1", "stairs", ["F0", "F1"], Point(9.5, 2.5), cost=5.0)])
        >>> br = BuildingRouter(b, weighting="plain")
        >>> r = br.route((1.5, 2.5, "F0"), (1.5, 2.5, "F0"), via=[(5.5, 2.5, "F1")])
        >>> [leg.floor for leg in r.legs], r.legs[1].waypoints, r.length, r.cost
        (['F0', 'F1', 'F0'], (1,), 24.0, 34.0)
        >>> r.instructions[2]
        'on floor F1, walk 8.0 m via waypoint 1 to the stairs S1'
        """
        try:
            via = list(via)
        except TypeError:
            raise ArgumentError(f"via must be a sequence of (x, y, floor) waypoints, got {via!r}") from None
        names = ["start"] + [f"via point {i + 1}" for i in range(len(via))] + ["goal"]
        points = self._points([start, *via, goal], names)
        stops = []
        for i in range(1, len(points)):
            prep = self._prepare(points[i - 1], points[i], names[i - 1], names[i])
            part = self._stops(self._path(prep), points[i - 1], points[i],
                               i - 1 if i > 1 else 0, i if i < len(points) - 1 else 0)
            stops.extend(part if i == 1 else part[1:])
        return self._assemble(stops, points[0], points[-1], tuple(points[1:-1]))

    def alternatives(self, start, goal, *, k=3, method="penalty-topology", distinct="rooms",
                     max_stretch=1.25, max_sharing=MAX_SHARING, max_cost_ratio=None, progress=None):
        """Up to ``k`` distinct routes from ``start`` to ``goal``, ranked by cost.

        See :func:`building_alternatives` (the same, with this router's
        options; its floor routers and connector distances are reused).

        Returns
        -------
        BuildingAlternatives
        """
        return alternatives_for(self, start, goal, k=k, method=method, distinct=distinct,
                                max_stretch=max_stretch, max_sharing=max_sharing,
                                max_cost_ratio=max_cost_ratio, progress=progress)

    def _points(self, values, names):
        """(x, y, floor id) of every point, each snapped once to check it (ArgumentError)."""
        out = []
        for v, n in zip(values, names):
            x, y, f = _node_point(v, n)
            f = self.building.floor(f).id
            self.router(f).snap((x, y), n)
            out.append((x, y, f))
        return out

    def _prepare(self, a, z, name_a="start", name_z="goal"):
        """The searches of one query from point ``a`` to point ``z`` (floor checks first)."""
        b = self.building
        xs, ys, fs = a
        xg, yg, fg = z
        rs, rg = self.router(fs), self.router(fg)
        ps, pg = rs.snap((xs, ys), name_a), rg.snap((xg, yg), name_z)
        sf = " step-free" if self.step_free else ""
        if fs != fg:
            for f, other, name in ((fg, fs, name_z), (fs, fg, name_a)):
                if not any(self._usable(c) for c in b.connectors_on(f)):
                    who = f" ({name} is on it)" if name.startswith("via") else ""
                    raise ArgumentError(
                        f"floor {f!r} has no{sf} connector to any other floor, so it is unreachable "
                        f"from floor {other!r}{who}; add{sf} stairs, an elevator or a ramp serving "
                        f"{f!r} to the building file"
                        + ("" if not self.step_free else ", or route without step_free")
                        + (f", or move {name} to a floor with a{sf} connector" if who else ""))
        return dict(a=a, z=z, names=(name_a, name_z), fs=fs, fg=fg, ps=ps, pg=pg,
                    d_s=rs.distances_from(ps), d_g=rg.distances_from(pg))

    def _path(self, prep):
        """Nodes ("S", (connector, floor) ..., "G") of the cheapest route of a prepared query."""
        fs, fg, ps, pg, d_s, d_g = (prep[k] for k in ("fs", "fg", "ps", "pg", "d_s", "d_g"))
        # Dijkstra over S, G and (connector, floor) nodes
        best = {"S": 0.0}
        prev = {}
        heap = [(0.0, 0, "S")]
        count = 1
        done = set()
        while heap:
            d, _, u = heapq.heappop(heap)
            if u in done:
                continue
            done.add(u)
            if u == "G":
                break
            for v, w in self._edges(u, fs, fg, ps, pg, d_s, d_g):
                nd = d + w
                if nd < best.get(v, math.inf):
                    best[v] = nd
                    prev[v] = u
                    heapq.heappush(heap, (nd, count, v))
                    count += 1
        if "G" not in done:
            (xs, ys, _), (xg, yg, _) = prep["a"], prep["z"]
            name_a, name_z = prep["names"]
            the = {"start": "the start", "goal": "the goal"}
            sf = " step-free" if self.step_free else ""
            where = "on the same floor" if fs == fg else f"from floor {fs!r} to floor {fg!r}"
            raise ArgumentError(
                f"no{sf} route from {name_a} ({xs:.10g}, {ys:.10g}) to {name_z} ({xg:.10g}, {yg:.10g}) "
                f"{where}: the walkable space {the.get(name_z, name_z)} is in is not reached from "
                f"{the.get(name_a, name_a)}'s through any{sf} connector; check the plans for closed "
                "doors and the connectors' floors")
        path = ["G"]
        while path[-1] != "S":
            path.append(prev[path[-1]])
        path.reverse()
        return path

    def _edges(self, u, fs, fg, ps, pg, d_s, d_g):
        b = self.building
        if u == "S":
            if fs == fg:
                w = _at(d_s, pg)
                if math.isfinite(w):
                    yield "G", w
            for c in b.connectors_on(fs):
                if self._usable(c):
                    w = _at(d_s, b.access(c, fs))
                    if math.isfinite(w):
                        yield (c, fs), w
            return
        c, f = u
        # ride the connector to another served floor
        for f2 in b.connector(c).floors:
            if f2 != f and b.access(c, f2) is not None:
                yield (c, f2), self.transfer_cost(c, f, f2)[1]
        # walk to another connector on this floor, or to the goal
        m = self._connector_distances(f)
        for c2 in b.connectors_on(f):
            if c2 != c and self._usable(c2):
                w = m[(c, c2)]
                if math.isfinite(w):
                    yield (c2, f), w
        if f == fg:
            w = _at(d_g, b.access(c, f))
            if math.isfinite(w):
                yield "G", w

    def _stops(self, path, a, z, tag_a=0, tag_z=0):
        """(floor, (x, y), connector or "", waypoint number or 0) for every node of ``path``."""
        b = self.building
        stops = []
        for node in path:
            if node == "S":
                stops.append((a[2], a[:2], "", tag_a))
            elif node == "G":
                stops.append((z[2], z[:2], "", tag_z))
            else:
                c, f = node
                stops.append((f, b.access_xy(c, f), c, 0))
        return stops

    def _assemble(self, stops, start, goal, via=()):
        b = self.building
        legs, transfers = [], []
        seg = [stops[0]]
        for cur, nxt in zip(stops[:-1], stops[1:]):
            if cur[0] != nxt[0]:  # a floor change on connector cur[2] == nxt[2]
                legs.append(self._leg(seg))
                metres, cost = self.transfer_cost(cur[2], cur[0], nxt[0])
                transfers.append(Transfer(cur[2], b.connector(cur[2]).kind, cur[0], nxt[0], metres, cost))
                seg = [nxt]
            else:
                seg.append(nxt)
        legs.append(self._leg(seg))
        return self._route_from(legs, transfers, start, goal, via)

    def _route_from(self, legs, transfers, start, goal, via=()):
        length = float(sum(lg.length for lg in legs))
        walk = float(sum(lg.cost for lg in legs))
        conn = float(sum(t.cost for t in transfers))
        return BuildingRoute(legs=tuple(legs), transfers=tuple(transfers), length=length, walk_cost=walk,
                             connector_cost=conn, cost=walk + conn, weighting=self.weighting,
                             step_free=self.step_free, prefer_elevators=self.prefer_elevators,
                             start=start, goal=goal, instructions=tuple(self._instructions(legs, transfers)),
                             router=self, via=tuple(via))

    def _leg(self, seg):
        """The leg through the stops ``seg`` on one floor (its waypoints in between are visited)."""
        a, z = seg[0], seg[-1]
        mids = [s for s in seg[1:-1] if s[3]]
        floor = a[0]
        r = self.router(floor)
        snapped = {r.snap(s[1], "leg point") for s in [a, *mids, z]}
        tags = tuple(s[3] for s in mids)
        if len(snapped) == 1:
            xy = pixel_to_map(r.transform, np.array([snapped.pop()], float) + 0.5)[0]
            return Leg(floor, LineString([xy, xy]), 0.0, 0.0, a[2], z[2], None, tags)
        route = r.route(a[1], z[1], via=[s[1] for s in mids])
        return Leg(floor, route.geometry, route.length, route.cost, a[2], z[2], route, tags)

    def _instructions(self, legs, transfers):
        b = self.building
        out = []
        for i, leg in enumerate(legs):
            target = "the goal" if i == len(legs) - 1 else \
                f"the {b.connector(transfers[i].connector).kind} {transfers[i].connector}"
            unit = "m" if b.floor(leg.floor).plan.metres_per_pixel else "map units"
            via = "" if not leg.waypoints else \
                f" via waypoint{'s' * (len(leg.waypoints) > 1)} {', '.join(map(str, leg.waypoints))}"
            out.append(f"on floor {leg.floor}, walk {leg.length:.1f} {unit}{via} to {target}")
            if i < len(transfers):
                t = transfers[i]
                fa, fb = b.floor(t.from_floor), b.floor(t.to_floor)
                way = "up" if (fb.level, fb.elevation) > (fa.level, fa.elevation) else "down"
                verb = {"stairs": "take the stairs", "elevator": "take the elevator",
                        "ramp": "take the ramp"}[t.kind]
                out.append(f"{verb} {t.connector} {way} to level {fb.level} (floor {fb.id})")
        return out


def building_route(building, start, goal, *, via=(), **options):
    """One route through a building: ``BuildingRouter(building, **options).route(start, goal, via=via)``.

    Examples
    --------
    >>> import numpy as np
    >>> from indoortopo.io import floorplan_from_array
    >>> free = np.zeros((6, 12), bool); free[1:5, 1:11] = True
    >>> plan = floorplan_from_array(free, pixel_size=1.0)
    >>> b = Building([Floor("F0", 0, 0.0, plan), Floor("F1", 1, 3.0, plan)],
    ...              [Connector("S1", "stairs", ["F0", "F1"], Point(9.5, 2.5), cost=5.0)])
    >>> r = building_route(b, (1.5, 2.5, "F0"), (1.5, 2.5, "F1"), weighting="plain")
    >>> [leg.floor for leg in r.legs], r.length, r.cost
    (['F0', 'F1'], 16.0, 21.0)
    >>> r.instructions[1]
    'take the stairs S1 up to level 1 (floor F1)'
    """
    return BuildingRouter(building, **options).route(start, goal, via=via)


def building_alternatives(building, start, goal, *, k=3, method="penalty-topology", distinct="rooms",
                          max_stretch=_MAX_STRETCH, max_sharing=MAX_SHARING, max_cost_ratio=None,
                          progress=None, **options):
    """Up to ``k`` distinct routes through a building, ranked by cost.

    Parameters
    ----------
    building : Building
    start, goal : (x, y, floor)
        Map coordinates in the floors' CRS and floor ids.
    k : int
        Routes wanted, the shortest one included.
    method : {"penalty-topology", "penalty", "plateau", "plateau-height", "connectors"}
        ``"connectors"``: only routes through other connectors; otherwise
        also floor legs replaced by single-floor alternatives found with
        this method of :func:`indoortopo.alternatives.alternatives`.
    distinct : str
        Single-floor selection rule of the floor legs (``"rooms"``,
        ``"components:TAU"``, ...; see :func:`~indoortopo.alternatives.alternatives`).
    max_stretch : float or None
        Largest length of a replaced leg / the leg's optimal length (the
        single-floor default, 1.25).
    max_sharing : float
        Threshold of the distinct rule, in [0, 1] (default
        :data:`MAX_SHARING`); also passed to the single-floor alternatives.
    max_cost_ratio : float or None
        Drop routes dearer than this many times the shortest route (>= 1);
        None (default): keep them.
    progress : callable, optional
        ``progress(fraction, message)``; return False to cancel.
    **options
        For :class:`BuildingRouter`: weighting, blend, corner_cutting,
        snap_tolerance, step_free, prefer_elevators, stairs_penalty.

    Returns
    -------
    BuildingAlternatives

    Raises
    ------
    ArgumentError
        A bad option, a point that cannot be routed, or no route at all
        (as :meth:`BuildingRouter.route`).

    Notes
    -----
    Candidates are, first, the shortest route of every *connector sequence*
    (the ordered rides ``(connector, from floor, to floor)``), enumerated
    exactly in order of cost; a sequence rides each connector at most once
    and does not return to a floor it has left unless the shortest route
    does.  Then, unless ``method="connectors"``, those
    routes with one floor leg replaced by a single-floor alternative
    between the leg's ends.  Two routes are *distinct* when their connector
    sequences differ, or when, with the same sequence, some floor leg of the
    one shares at most ``max_sharing`` of its length with the same leg of
    the other.  Candidates are kept greedily by cost when distinct from
    every kept route.  So ``routes[0]`` is the shortest route, and with a
    staircase at one end and an elevator at the other both appear, ranked
    by cost; with ``step_free=True`` no route takes stairs.  Costs are in
    the router's weighting, as for :meth:`BuildingRouter.route`.  Waypoints
    are not supported here; route each part separately.

    Examples
    --------
    >>> import numpy as np
    >>> from shapely.geometry import Point
    >>> from indoortopo.io import floorplan_from_array
    >>> from indoortopo.building import Building, Connector, Floor
    >>> free = np.zeros((6, 12), bool); free[1:5, 1:11] = True
    >>> plan = floorplan_from_array(free, pixel_size=1.0)
    >>> b = Building([Floor("F0", 0, 0.0, plan), Floor("F1", 1, 3.0, plan)],
    ...              [Connector("S1", "stairs", ["F0", "F1"], Point(9.5, 2.5), cost=5.0),
    ...               Connector("E1", "elevator", ["F0", "F1"], Point(2.5, 2.5), cost=10.0)])
    >>> alts = building_alternatives(b, (1.5, 2.5, "F0"), (1.5, 2.5, "F1"), method="connectors",
    ...                              weighting="plain")
    >>> [(a.rank, a.connectors, a.cost) for a in alts.routes]
    [(1, ('E1',), 12.0), (2, ('S1',), 21.0)]
    >>> building_alternatives(b, (1.5, 2.5, "F0"), (1.5, 2.5, "F1"), method="connectors",
    ...                       weighting="plain", step_free=True).count
    1
    """
    return alternatives_for(BuildingRouter(building, **options), start, goal, k=k, method=method,
                            distinct=distinct, max_stretch=max_stretch, max_sharing=max_sharing,
                            max_cost_ratio=max_cost_ratio, progress=progress)


def guide_building(broute, *, max_instructions=5, router=None):
    """Turn-by-turn instructions for a route through a building.

    Parameters
    ----------
    broute : BuildingRoute
        From :meth:`~indoortopo.building.BuildingRouter.route`.
    max_instructions : int
        Walking budget N >= 1 (default 5), shared by the floor legs; floor
        changes come on top (module docstring: at most ``max(N, W) + R``
        instructions for ``W`` walking legs and ``R`` rides).
    router : BuildingRouter, optional
        The router that found the route (default: ``broute.router``).

    Returns
    -------
    BuildingGuidance

    Examples
    --------
    >>> import numpy as np
    >>> from shapely.geometry import Point
    >>> from indoortopo.io import floorplan_from_array
    >>> from indoortopo.building import Building, Connector, Floor, building_route
    >>> free = np.zeros((6, 12), bool); free[1:5, 1:11] = True
    >>> plan = floorplan_from_array(free, pixel_size=1.0)
    >>> b = Building([Floor("F0", 0, 0.0, plan), Floor("F1", 1, 3.0, plan)],
    ...              [Connector("S1", "stairs", ["F0", "F1"], Point(9.5, 2.5), cost=5.0)])
    >>> r = building_route(b, (1.5, 2.5, "F0"), (1.5, 2.5, "F1"), weighting="plain")
    >>> print(guide_building(r).text, end="")
    1. Go to the stairs S1 (8 m).
    2. Take the stairs S1 up to level 1.
    3. Go to the destination (8 m); you have arrived.
    """
    if not isinstance(broute, BuildingRoute):
        raise ArgumentError(f"broute must be an indoortopo.building.BuildingRoute, got {type(broute).__name__}")
    if isinstance(max_instructions, (bool, np.bool_)) or \
            not isinstance(max_instructions, (int, np.integer)) or max_instructions < 1:
        raise ArgumentError(f"max_instructions must be an integer >= 1, got {max_instructions!r}; "
                            "5 suits most people (floor changes come on top)")
    router = broute.router if router is None else router
    if not isinstance(router, BuildingRouter):
        raise ArgumentError("guide_building needs the BuildingRouter that found the route: pass "
                            "router=..., or use a route from BuildingRouter.route")
    return guide_route(broute, router, int(max_instructions))


# ---------------------------------------------------------------------------
# Statistics
# ---------------------------------------------------------------------------


def building_room_graph(brooms, *, vertical=True):
    """The building's rooms renumbered 1..n, and their adjacency as room pairs.

    Parameters
    ----------
    brooms : BuildingRooms
    vertical : bool
        Include the vertical (connector) edges.

    Returns
    -------
    rooms : geopandas.GeoDataFrame
        The ``rooms`` layer with ``room_id`` = building-wide number 1..n and
        ``floor_room`` = the room's id on its floor.
    adjacency : pandas.DataFrame
        ``room_a``, ``room_b`` (building numbers), ``kind``.
    """
    import pandas as pd
    rooms = brooms.layers["rooms"].copy()
    rooms.insert(4, "floor_room", rooms["room_id"].to_numpy())
    rooms["room_id"] = np.arange(1, len(rooms) + 1, dtype=np.int64)
    uid = {(f, int(r)): int(u) for f, r, u in zip(rooms["floor"], rooms["floor_room"], rooms["room_id"])}
    adj = brooms.layers["adjacency"]
    a, b, kind = [], [], []
    for fa, ra, fb, rb, k in zip(adj["floor_a"], adj["room_a"], adj["floor_b"], adj["room_b"], adj["kind"]):
        if k != "door" and not vertical:
            continue
        ua, ub = uid.get((fa, int(ra))), uid.get((fb, int(rb)))
        if ua is None or ub is None:
            continue
        a.append(ua)
        b.append(ub)
        kind.append(k)
    return rooms, pd.DataFrame({"room_a": np.array(a, dtype=np.int64), "room_b": np.array(b, dtype=np.int64),
                                "kind": kind})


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
    import dataclasses

    from shapely import affinity

    from . import stats  # lazy: stats loads pandas, geopandas and scipy.spatial; only hot spots need it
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
    result = stats.hotspots(shifted, ev, field=field, weights=weights, adjacency=adj, **options)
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
    import pandas as pd
    lay = result.layer
    rows = []
    for f, g in list(lay.groupby("floor", sort=False)) + [("building", lay)]:
        rows.append({"floor": f, "rooms": int(len(g)), "hot": int((g["gi_bin"] >= 2).sum()),
                     "cold": int((g["gi_bin"] <= -2).sum()), "mean_value": float(g["value"].mean())})
    return pd.DataFrame(rows)
