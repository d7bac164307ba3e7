"""Routing across floors: :class:`BuildingRouter` (floor routers joined by connectors), :func:`building_route`, :func:`building_alternatives`, :func:`guide_building`."""

import heapq
import math

import numpy as np
from shapely.geometry import LineString

from .. import _validate
from .alternatives import _MAX_STRETCH, alternatives_for, MAX_SHARING
from .route import _at, BuildingRoute, Leg, Transfer
from .guidance import guide_route
from ..errors import ArgumentError
from ..routing.router import Router, WEIGHTINGS
from ..topology.vector import pixel_to_map
from .model import Building, STAIRS_PENALTY
from .rooms import _map_units_per_metre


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
        >>> from shapely.geometry import Point
        >>> from indoortopo.io import floorplan_from_array
        >>> from indoortopo.building import Building, Connector, Floor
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
    >>> from shapely.geometry import Point
    >>> from indoortopo.io import floorplan_from_array
    >>> from indoortopo.building import Building, Connector, Floor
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
        this method of :func:`indoortopo.routing.alternatives.alternatives`.
    distinct : str
        Single-floor selection rule of the floor legs (``"rooms"``,
        ``"components:TAU"``, ...; see :func:`~indoortopo.routing.alternatives.alternatives`).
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
