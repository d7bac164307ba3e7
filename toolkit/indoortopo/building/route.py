"""Building routes: what building routing, its alternatives and its guidance share (re-exported by :mod:`indoortopo.building`).

The results of :class:`~indoortopo.building.BuildingRouter` (:class:`Leg`,
:class:`Transfer`, :class:`BuildingRoute`), their line layer
(:func:`route_legs_layer`) and the small helpers the router and
:mod:`indoortopo.building.alternatives` both use.  It sits below
``building.router``, ``building.alternatives`` and ``building.guidance``,
which import from it and never the other way round.
"""

import math
from dataclasses import dataclass, field

import numpy as np
from shapely.geometry import LineString

from ..topology.vector import layer_frame

__all__ = ["Leg", "Transfer", "BuildingRoute", "route_legs_layer"]


@dataclass(frozen=True, eq=False)
class Leg:
    """The part of a building route on one floor.

    Attributes
    ----------
    floor : str
    geometry : LineString
        Through pixel centres on that floor (two equal points if the leg is
        a single pixel).
    length, cost : float
        Map units / summed edge weights of the leg.
    from_connector, to_connector : str
        Connector id at each end ("" at the route's start / goal).
    route : Route or None
        The floor router's route (None for a one-pixel leg); through the
        leg's waypoints (its ``via``) when it has some.
    waypoints : tuple of int
        1-based numbers of the route's waypoints (``BuildingRoute.via``)
        the leg passes, in order (empty for most legs).
    """

    floor: str
    geometry: LineString
    length: float
    cost: float
    from_connector: str
    to_connector: str
    route: object = None
    waypoints: tuple = ()


@dataclass(frozen=True)
class Transfer:
    """A floor change: connector, kind, from_floor, to_floor, metres (walking equivalent), cost."""

    connector: str
    kind: str
    from_floor: str
    to_floor: str
    metres: float
    cost: float


@dataclass(frozen=True, eq=False)
class BuildingRoute:
    """A route through a building.

    Attributes
    ----------
    legs : tuple of Leg
        One per floor visit, in order.
    transfers : tuple of Transfer
        ``transfers[i]`` joins ``legs[i]`` and ``legs[i + 1]``.
    length : float
        Sum of the legs' lengths (horizontal walking, map units).
    walk_cost, connector_cost, cost : float
        Legs' costs, connector costs (in the weighting's units), their sum.
    weighting : str
    step_free, prefer_elevators : bool
    start, goal : (x, y, floor)
    instructions : tuple of str
        Walk and floor-change instructions ("take the stairs S1 up to level 1 (floor F1)");
        :func:`guide_building` gives turn-by-turn guidance.
    router : BuildingRouter or None
        The router that found the route (its floor routers serve
        :func:`guide_building`).
    via : tuple of (x, y, floor)
        The waypoints visited between ``start`` and ``goal``, in order.
    """

    legs: tuple
    transfers: tuple
    length: float
    walk_cost: float
    connector_cost: float
    cost: float
    weighting: str
    step_free: bool
    prefer_elevators: bool
    start: tuple
    goal: tuple
    instructions: tuple
    router: object = field(default=None, repr=False)
    via: tuple = ()


def _at(dist, rc):
    """Cost at pixel ``rc`` of :meth:`Router.distances_from` costs (inf where unreached)."""
    v = dist[rc[0], rc[1]]
    return math.inf if np.isnan(v) else float(v)


def route_legs_layer(broute, building):
    """Line layer of a building route: one feature per floor leg.

    Columns: leg, floor, level, elevation, length, cost, from_conn, to_conn,
    via_kind (kind of the connector taken at the leg's end), instruction,
    total_len, total_cost, weighting, step_free.
    """
    n = len(broute.legs)
    fl = [building.floor(lg.floor) for lg in broute.legs]
    kinds = [t.kind for t in broute.transfers] + [""]
    instr = []
    for i in range(n):
        s = broute.instructions[2 * i]
        if i < len(broute.transfers):
            s += "; then " + broute.instructions[2 * i + 1]
        instr.append(s)
    return layer_frame({
        "leg": np.arange(1, n + 1, dtype=np.int64),
        "floor": [lg.floor for lg in broute.legs],
        "level": np.array([f.level for f in fl], dtype=np.int64),
        "elevation": [float(f.elevation) for f in fl],
        "length": [lg.length for lg in broute.legs],
        "cost": [lg.cost for lg in broute.legs],
        "from_conn": [lg.from_connector for lg in broute.legs],
        "to_conn": [lg.to_connector for lg in broute.legs],
        "via_kind": kinds,
        "instruction": instr,
        "total_len": [broute.length] * n,
        "total_cost": [broute.cost] * n,
        "weighting": [broute.weighting] * n,
        "step_free": np.full(n, int(broute.step_free), dtype=np.int64),
    }, [lg.geometry for lg in broute.legs], building.crs, building.floors[0].plan.transform)
