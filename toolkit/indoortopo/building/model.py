"""The building model: :class:`Floor`, :class:`Connector`, :class:`Building` (floors aligned on one grid), problems and connector cost constants."""

import math
from dataclasses import dataclass, field

import numpy as np
from shapely.geometry import Point, Polygon

from . import _align
from ..errors import ArgumentError, FloorplanError
from ..io import Floorplan
from ..topology.vector import pixel_to_map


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
