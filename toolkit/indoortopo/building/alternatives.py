"""Alternative routes through a building (re-exported by :mod:`indoortopo.building`).

A building offers two kinds of real alternatives: other *connectors* (the
stairs at the west end, the elevator at the east end, or a change of
elevator on an intermediate floor), and on one floor other *corridors*
(the single-floor alternatives of :mod:`indoortopo.routing.alternatives`).
:func:`indoortopo.building.building_alternatives` combines both.

Candidates
----------
1. **Connector sequences.**  The routes through the building in order of
   cost, each the shortest route for its *connector sequence*: the ordered
   rides ``(connector, from floor, to floor)``.  They are enumerated exactly
   by a best-first search over the small graph of :class:`BuildingRouter`
   (start, goal and one node per connector and served floor, walking and
   riding alternating), with the exact cost to the goal as its heuristic, so
   they come out cheapest first.  A route rides every connector at most
   once (no down-and-up-again on the same stairs), and does not come back
   to a floor it has left (up the stairs and down the elevator to a room on
   the start floor is a detour, not an alternative) -- unless the shortest
   route itself has to (a corridor closed on the start floor): then floors
   may be visited again.  The shortest route of the building is the first.
2. **Floor legs** (unless ``method="connectors"``).  For the route of each
   of the (at most ``k``) cheapest connector sequences, every floor leg is
   replaced in turn by each single-floor alternative between the leg's ends
   (:func:`indoortopo.routing.alternatives.alternatives` on that floor's router,
   with ``method``, ``distinct``, ``max_stretch`` and ``max_sharing``); one
   leg is varied at a time.

Distinct
--------
Two building routes are *distinct* when

* their connector sequences differ (stairs instead of the elevator, another
  stairwell, or changing connectors on another floor), or
* their connector sequences are equal and at least one floor leg of the
  candidate shares at most ``max_sharing`` of its length with the same leg
  of the other route, and is not the same pixel path.  ``max_sharing``
  defaults to :data:`MAX_SHARING`, the single-floor default (0.8, Abraham et
  al.'s admissibility threshold); the shared length is counted in pixel
  steps, as in :mod:`indoortopo.routing.alternatives`.

Candidates are taken greedily by cost: a candidate is kept when it is
distinct from every route kept so far, until ``k`` routes are kept.
``max_cost_ratio`` optionally drops candidates dearer than that many times
the shortest route (by default none is dropped: an elevator at the far end
of the building is a real option for someone who cannot take the stairs,
however long the walk).
"""

import heapq
import inspect
import math
from dataclasses import dataclass, field

import numpy as np

from .. import _validate
from .route import _at, Leg, route_legs_layer
from ..routing.alternatives import alternatives, METHODS as FLOOR_METHODS, parse_distinct
from ..errors import ArgumentError

__all__ = ["BuildingAlternative", "BuildingAlternatives", "ALTERNATIVE_METHODS", "MAX_SHARING",
           "alternatives_for", "building_alternatives_layer"]

ALTERNATIVE_METHODS = ("connectors",) + tuple(FLOOR_METHODS)
"""``"connectors"`` (connector sequences only) or a single-floor method for the floor legs too."""

_FLOOR_DEFAULTS = inspect.signature(alternatives).parameters

MAX_SHARING = float(_FLOOR_DEFAULTS["max_sharing"].default)
"""Default largest share of a floor leg's length shared with the same leg of a kept route (0.8,
the default ``max_sharing`` of :func:`indoortopo.routing.alternatives.alternatives`)."""

_MAX_STRETCH = _FLOOR_DEFAULTS["max_stretch"].default
_MAX_EXPANSIONS = 20000  # partial paths the connector-sequence search pops at most
_TIE = 1e-9


@dataclass(frozen=True, eq=False)
class BuildingAlternative:
    """One selected route through the building and how it differs.

    Attributes
    ----------
    route : BuildingRoute
    rank : int
        1 for the shortest route, then by increasing cost.
    sequence : tuple of (str, str, str)
        The rides ``(connector, from_floor, to_floor)``, in order.
    leg : int
        Index into ``route.legs`` of the leg taken from a single-floor
        alternative; -1 when the route is the shortest one for its
        connector sequence.
    leg_rank : int
        Rank of that single-floor alternative (its
        :attr:`~indoortopo.routing.alternatives.Alternative.rank`, >= 2); 0 when
        ``leg`` is -1.
    cost_ratio : float
        Cost / cost of the shortest route.
    sharing : float
        Walking length shared with the shortest route / own walking length
        (1.0 for rank 1 and for a route without walking).
    max_sharing : float
        Largest such share with any other selected route (0.0 when alone).
    """

    route: object
    rank: int
    sequence: tuple
    leg: int
    leg_rank: int
    cost_ratio: float
    sharing: float
    max_sharing: float

    @property
    def connectors(self):
        """tuple of str: the connectors ridden, in order."""
        return tuple(s[0] for s in self.sequence)

    @property
    def cost(self):
        return self.route.cost


@dataclass(frozen=True, eq=False)
class BuildingAlternatives:
    """Result of :func:`building_alternatives`.

    Attributes
    ----------
    routes : tuple of BuildingAlternative
        Up to ``k`` distinct routes ranked by cost; ``routes[0].route`` is
        the shortest route (that of :meth:`BuildingRouter.route`).
    k : int
    method : str
    distinct : str
        The single-floor selection rule of the floor legs.
    max_sharing : float
        The threshold of the distinct rule (see the module docstring).
    sequences : int
        Connector sequences enumerated.
    candidates : int
        Candidate routes judged (connector sequences and leg variants).
    sharing : ndarray of float64, shape (m, m)
        ``sharing[i, j]``: walking length of route i shared with route j /
        walking length of route i.
    """

    routes: tuple
    k: int
    method: str
    distinct: str
    max_sharing: float
    sequences: int
    candidates: int
    sharing: np.ndarray = field(repr=False)

    @property
    def count(self):
        return len(self.routes)

    @property
    def shortest(self):
        """The shortest BuildingRoute."""
        return self.routes[0].route


# ---------------------------------------------------------------------------
# Connector sequences
# ---------------------------------------------------------------------------


def _graph(br, prep):
    """Alternating graph: "S", "G", ("w", c, f) (walked to c on f), ("r", c, f) (rode c to f)."""
    b = br.building
    fs, fg, pg, d_s, d_g = (prep[k] for k in ("fs", "fg", "pg", "d_s", "d_g"))
    rs, rg = br.router(fs), br.router(fg)
    adj = {"S": [], "G": []}
    if fs == fg:
        w = _at(d_s, pg)
        if math.isfinite(w):
            adj["S"].append(("G", w))
    for c in b.connectors_on(fs):
        if br._usable(c):
            w = _at(d_s, b.access(c, fs))
            if math.isfinite(w):
                adj["S"].append((("w", c, fs), w))
    for conn in b.connectors:
        c = conn.id
        if not br._usable(c):
            continue
        served = [f for f in conn.floors if b.access(c, f) is not None]
        for f in served:
            adj[("w", c, f)] = [(("r", c, f2), br.transfer_cost(c, f, f2)[1]) for f2 in served if f2 != f]
            out = []
            m = br._connector_distances(f)
            for c2 in b.connectors_on(f):
                if c2 != c and br._usable(c2) and math.isfinite(m[(c, c2)]):
                    out.append((("w", c2, f), m[(c, c2)]))
            if f == fg:
                w = _at(d_g, b.access(c, f))
                if math.isfinite(w):
                    out.append(("G", w))
            adj[("r", c, f)] = out
    return adj


def _to_goal(adj):
    """Exact cheapest cost from every node to "G" (Dijkstra on the reversed graph)."""
    radj = {}
    for u, edges in adj.items():
        for v, w in edges:
            radj.setdefault(v, []).append((u, w))
    h = {"G": 0.0}
    heap = [(0.0, 0, "G")]
    count, done = 1, set()
    while heap:
        d, _, u = heapq.heappop(heap)
        if u in done:
            continue
        done.add(u)
        for v, w in radj.get(u, ()):
            if d + w < h.get(v, math.inf):
                h[v] = d + w
                heapq.heappush(heap, (d + w, count, v))
                count += 1
    return h


def _sequences(adj, n, start_floor, h, *, revisits):
    """Up to ``n`` cheapest node paths S -> G, cheapest first.

    Every connector is used at most once; without ``revisits`` no floor is
    entered again after it was left.
    """
    if not math.isfinite(h.get("S", math.inf)):
        return []
    heap = [(h["S"], 0, 0.0, ("S",), frozenset(), frozenset([start_floor]))]
    count, pops, found = 1, 0, []
    while heap and len(found) < n and pops < _MAX_EXPANSIONS:
        _, _, g, path, used, floors = heapq.heappop(heap)
        pops += 1
        u = path[-1]
        if u == "G":
            found.append((g, path))
            continue
        for v, w in adj.get(u, ()):
            hv = h.get(v, math.inf)
            if not math.isfinite(hv):
                continue
            nused, nfloors = used, floors
            if v != "G" and v[0] == "w":
                if v[1] in used:
                    continue
                nused = used | {v[1]}
            elif v != "G":  # a ride to floor v[2]
                if not revisits and v[2] in floors:
                    continue
                nfloors = floors | {v[2]}
            heapq.heappush(heap, (g + w + hv, count, g + w, path + (v,), nused, nfloors))
            count += 1
    return found


def _connector_paths(adj, n, start_floor):
    """The sequences of the module docstring: floor revisits only if the shortest route has one."""
    h = _to_goal(adj)
    first = _sequences(adj, 1, start_floor, h, revisits=True)
    if not first:
        return []
    floors = [start_floor] + [u[2] for u in first[0][1] if u not in ("S", "G") and u[0] == "r"]
    revisits = len(set(floors)) < len(floors)
    return _sequences(adj, n, start_floor, h, revisits=revisits)


def _nodes(path):
    """Alternating-graph path -> the node path of BuildingRouter ("S", (c, f) ..., "G")."""
    return [u if u in ("S", "G") else (u[1], u[2]) for u in path]


# ---------------------------------------------------------------------------
# Sharing
# ---------------------------------------------------------------------------


class _Cand:
    __slots__ = ("route", "sequence", "leg", "leg_rank", "edges", "order")

    def __init__(self, br, route, leg, leg_rank, order):
        self.route = route
        self.sequence = tuple((t.connector, t.from_floor, t.to_floor) for t in route.transfers)
        self.leg = leg
        self.leg_rank = leg_rank
        self.order = order
        self.edges = [_leg_edges(br, lg) for lg in route.legs]


def _leg_edges(br, leg):
    """(edge keys, step lengths, pixels) of a leg's pixel steps (keys as in indoortopo.routing.alternatives)."""
    if leg.route is None:
        return np.empty(0, np.int64), np.empty(0, np.float64), None
    r = br.router(leg.floor)
    n = r.padded_heights.shape[0]
    px = leg.route.pixels
    flat = r.flat_index(px)
    a, z = flat[:-1], flat[1:]
    return np.minimum(a, z) * n + np.maximum(a, z), np.diff(leg.route.distance), px


def _leg_sharing(ea, eb):
    """Share of leg a's length on steps of leg b, both on one floor (1.0 for a leg without length)."""
    keys, elen, _ = ea
    total = float(elen.sum())
    if total <= 0:
        return 1.0
    return float(elen[np.isin(keys, eb[0])].sum()) / total


def _same_leg(ea, eb):
    pa, pb = ea[2], eb[2]
    if pa is None or pb is None:
        return pa is None and pb is None
    return pa.shape == pb.shape and bool(np.array_equal(pa, pb))


def _distinct(c, o, max_sharing):
    """The rule of the module docstring: is candidate ``c`` distinct from kept route ``o``?"""
    if c.sequence != o.sequence:
        return True
    return any(not _same_leg(ea, eb) and _leg_sharing(ea, eb) <= max_sharing * (1 + _TIE)
               for ea, eb in zip(c.edges, o.edges))


def _route_sharing(c, o):
    """Walking length of c on steps of o (legs on the same floor) / walking length of c."""
    total = float(sum(float(e[1].sum()) for e in c.edges))
    if total <= 0:
        return 1.0
    shared = 0.0
    for lg, ea in zip(c.route.legs, c.edges):
        keys = [eb[0] for lo, eb in zip(o.route.legs, o.edges) if lo.floor == lg.floor]
        if keys and ea[0].size:
            shared += float(ea[1][np.isin(ea[0], np.concatenate(keys))].sum())
    return min(shared / total, 1.0)


# ---------------------------------------------------------------------------
# The query
# ---------------------------------------------------------------------------


def _leg_variants(br, base, cache, opts, k):
    """Routes equal to ``base`` but for one leg, taken from that floor's alternatives."""
    out = []
    for i, leg in enumerate(base.legs):
        if leg.route is None or leg.waypoints:
            continue
        r = br.router(leg.floor)
        a, z = leg.route.points[0], leg.route.points[-1]
        key = (leg.floor, r.snap(a, "leg start"), r.snap(z, "leg end"))
        if key not in cache:
            cache[key] = alternatives(r, a, z, k=k, **opts)
        for alt in cache[key].routes[1:]:
            ar = alt.route
            new = Leg(leg.floor, ar.geometry, ar.length, ar.cost, leg.from_connector,
                      leg.to_connector, ar, ())
            legs = list(base.legs)
            legs[i] = new
            out.append((br._route_from(legs, list(base.transfers), base.start, base.goal), i, alt.rank))
    return out


def _select(pool, k, max_sharing, max_cost_ratio):
    first = pool[0]
    kept = [first]
    for c in sorted(pool[1:], key=lambda c: (c.route.cost, c.order)):
        if len(kept) >= k:
            break
        if max_cost_ratio is not None and c.route.cost > max_cost_ratio * first.route.cost * (1 + _TIE):
            continue
        if all(_distinct(c, o, max_sharing) for o in kept):
            kept.append(c)
    return kept


def alternatives_for(br, start, goal, *, k=3, method="penalty-topology", distinct="rooms",
                     max_stretch=_MAX_STRETCH, max_sharing=MAX_SHARING, max_cost_ratio=None,
                     progress=None):
    """:meth:`BuildingRouter.alternatives` (see :func:`building_alternatives`)."""
    k = _validate.count(k, "k")
    _validate.choice(method, ALTERNATIVE_METHODS, "method")
    name, value = parse_distinct(distinct)
    max_sharing = _validate.number(max_sharing, "max_sharing", high=1.0, allow_none=False)
    max_stretch = _validate.number(max_stretch, "max_stretch", low=1.0)
    max_cost_ratio = _validate.number(max_cost_ratio, "max_cost_ratio", low=1.0)
    prog = _validate.Progress(progress)
    prog(0.0, "searches from the start and the goal")
    a, z = br._points([start, goal], ["start", "goal"])
    if a[2] == z[2] and br.router(a[2]).snap(a[:2], "start") == br.router(z[2]).snap(z[:2], "goal"):
        raise ArgumentError(
            f"start ({a[0]:.10g}, {a[1]:.10g}) and goal ({z[0]:.10g}, {z[1]:.10g}) snap to the same "
            f"pixel on floor {a[2]!r}; there is nothing to route")
    prep = br._prepare(a, z)
    prog(0.2, "connector sequences")
    adj = _graph(br, prep)
    # none: no route at all, and BuildingRouter's search raises its "no route" error
    paths = [_nodes(path) for _, path in _connector_paths(adj, k, a[2])] or [br._path(prep)]
    pool = []
    for path in paths:
        route = br._assemble(br._stops(path, a, z), a, z)
        pool.append(_Cand(br, route, -1, 0, len(pool)))
    pool.sort(key=lambda c: (c.route.cost, c.order))
    n_seq = len(pool)
    if method != "connectors":
        opts = dict(method=method, distinct=name, max_stretch=max_stretch, max_sharing=max_sharing)
        if name == "jaccard" and value is not None:
            opts["jaccard"] = value
        elif value is not None:
            opts["tau"] = value
        cache = {}
        bases = list(pool)
        for j, base in enumerate(bases):
            prog(0.3 + 0.6 * j / len(bases), f"floor alternatives of route {j + 1}")
            kept = _select(pool, k, max_sharing, max_cost_ratio)
            if len(kept) >= k and kept[-1].route.cost <= base.route.cost:
                break  # every variant of this base (and of the dearer ones) costs more
            for route, leg, rank in _leg_variants(br, base.route, cache, opts, k):
                pool.append(_Cand(br, route, leg, rank, len(pool)))
    prog(0.9, "selection")
    chosen = _select(pool, k, max_sharing, max_cost_ratio)
    m = len(chosen)
    share = np.ones((m, m))
    for i in range(m):
        for j in range(m):
            if i != j:
                share[i, j] = _route_sharing(chosen[i], chosen[j])
    best = chosen[0].route.cost
    routes = []
    for i, c in enumerate(chosen):
        others = np.delete(share[i], i)
        routes.append(BuildingAlternative(
            route=c.route, rank=i + 1, sequence=c.sequence, leg=c.leg, leg_rank=c.leg_rank,
            cost_ratio=c.route.cost / best if best > 0 else 1.0, sharing=float(share[i, 0]),
            max_sharing=float(others.max()) if others.size else 0.0))
    prog(1.0, f"{m} of {k} routes")
    return BuildingAlternatives(routes=tuple(routes), k=k, method=method, distinct=name,
                                max_sharing=max_sharing, sequences=n_seq, candidates=len(pool),
                                sharing=share)


def building_alternatives_layer(alts, building):
    """Line layer of all routes: one feature per floor leg of every route.

    The columns of :func:`~indoortopo.building.route_legs_layer`, after
    ``route`` (the rank, 1 = shortest) and before ``connectors`` (the
    connectors ridden, comma-separated), ``alt_leg`` (1-based leg taken
    from a single-floor alternative, 0 for none), ``cost_ratio`` and
    ``sharing`` (with the shortest route).
    """
    import geopandas as gpd
    import pandas as pd

    parts = []
    for a in alts.routes:
        lay = route_legs_layer(a.route, building)
        lay.insert(0, "route", np.full(len(lay), a.rank, dtype=np.int64))
        lay["connectors"] = ",".join(a.connectors)
        lay["alt_leg"] = np.full(len(lay), a.leg + 1, dtype=np.int64)
        lay["cost_ratio"] = float(a.cost_ratio)
        lay["sharing"] = float(a.sharing)
        parts.append(lay)
    crs = parts[0].crs
    return gpd.GeoDataFrame(pd.concat(parts, ignore_index=True), geometry="geometry", crs=crs)
