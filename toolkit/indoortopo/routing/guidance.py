"""Turn-by-turn guidance with few instructions, and schematic route maps.

People remember about five instructions, so :func:`guide` describes a route
with at most ``max_instructions`` steps whatever its length.  It builds on
:meth:`indoortopo.routing.Router.segments` (the route cut into room,
corridor and door pieces) and on the contraction pyramid:

1. **Fine description.**  Every room, corridor or hall piece of the route is
   one *stretch*; a door piece is appended to the stretch before it ("...
   and go through the door").  Corridor and hall stretches are also split at
   *turns* (see below).  The first stretch is ``"leave"`` when the route
   leaves the start room through a door, the last is ``"arrive"``.
2. **Cut levels from the pyramid.**  Each cut between two stretches gets the
   height (layers) of the route there: for a door, its clearance (the lowest
   height in the door piece); for a turn or a change of room without a
   bottleneck, the height at the cut.  At layer ``tau`` of the pyramid the
   route splits at exactly the points of height <= ``tau``, so the
   description at level ``tau`` keeps the cuts of level <= ``tau``: low
   levels are narrow doors (strong splits), higher ones wide openings and
   turns.  Raising ``tau`` splits the route into more pieces.
3. **Choice.**  The finest description with at most ``max_instructions``
   steps: cuts are taken in order of level (ties: the cut separating the
   longer stretches first) until the budget is used.  Merged stretches get
   one compound sentence.  With ``max_instructions=1`` the whole route is a
   single ``"go"`` step ("Go to the destination ...").

Kinds of instructions (:data:`KINDS`): ``"leave"`` (leave the start room),
``"door"`` (a short stretch that is mostly a door), ``"corridor"`` (follow
the corridor), ``"hall"`` (cross an open hall), ``"room"`` (walk through an
intermediate room), ``"turn"`` (a turn inside a corridor or hall),
``"arrive"`` (the last stretch) and ``"go"`` (the single step of
``max_instructions=1``).

Thresholds, all derived from the plan:

* **door**: a bottleneck of the height profile where the route passes from
  one room into another, with ``theta`` = 1.25 times the median door
  clearance (:func:`indoortopo.routing.default_theta`);
* **corridor**: a room whose area is at least
  :data:`indoortopo.routing.router.CORRIDOR_RATIO` (4) squares of its widest width
  ``2 * max_height`` (longer than 4 widths);
* **hall**: a room that is not a corridor and whose largest height is at
  least :data:`HALL_FACTOR` (1.5) times the median largest height of the
  plan's rooms (clearly more open than a typical room);
* **turn**: the heading change over a window of ``2 * h`` pixels before and
  after a point (``h`` = the route's height there, at least
  :data:`MIN_WINDOW` pixels), which ignores the pixel staircase of the
  route; candidate points are the vertices of the route simplified with a
  tolerance of the stretch's median height (Douglas-Peucker), a turn needs
  at least :data:`TURN_ANGLE` (45) degrees, and of turns closer than one
  window the sharpest is kept.  Directions: ``"straight"`` below
  :data:`STRAIGHT_ANGLE` (30) degrees, else ``"left"`` / ``"right"``.

Distances are in metres when the plan's units are known
(:attr:`indoortopo.io.Floorplan.metres_per_pixel`), else in map units.
"""

import io as _io
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from shapely.geometry import LineString

from .. import _validate
from ..errors import ArgumentError, OutputPathError
from ..io import Floorplan, check_output_path, write_bytes_atomic
from .router import CORRIDOR_RATIO, Route, Router, _job_router, route_layer
from ..topology.vector import local_crs

__all__ = ["Instruction", "Guidance", "GuidanceResult", "KINDS", "DIRECTIONS", "guide",
           "guidance_job", "guidance_layer", "guidance_text", "guidance_dict", "render_map",
           "write_map", "TURN_ANGLE", "STRAIGHT_ANGLE", "HALL_FACTOR", "MIN_WINDOW"]

KINDS = ("leave", "door", "corridor", "hall", "room", "turn", "arrive", "go")
"""Kinds of instructions."""

DIRECTIONS = ("", "straight", "left", "right")
"""Directions of an instruction at its start ("" for the first step)."""

#: Smallest heading change (degrees) that makes a turn inside a corridor or hall.
TURN_ANGLE = 45.0
#: Heading changes below this (degrees) are "straight".
STRAIGHT_ANGLE = 30.0
#: A room is a hall when its largest height is at least this times the plan's median.
HALL_FACTOR = 1.5
#: Smallest half-window (pixels) for headings.
MIN_WINDOW = 3
#: Shortest instruction (metres; on plans without metres, 4 x theta pixels): shorter ones are merged.
MIN_LENGTH = 2.0

_ORDINALS = ("first", "second", "third", "fourth", "fifth", "sixth", "seventh", "eighth", "ninth",
             "tenth")


# ---------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Instruction:
    """One step of the guidance.

    Attributes
    ----------
    step : int
        1-based step number.
    kind : str
        One of :data:`KINDS` (the kind of the step's first stretch).
    direction : str
        Turn at the start of the step: ``"left"``, ``"right"``,
        ``"straight"``, or ``""`` for the first step.
    angle : float
        Signed heading change at the start in degrees (left positive), 0
        for the first step.
    length : float
        Distance walked in this step, in ``unit``.
    dist_from, dist_to : float
        Distance along the route (``unit``) where the step starts and ends.
    start, stop : int
        First and last route vertex index of the step.
    doors, turns : int
        Doors passed and turns made in this step.
    level : int
        Pyramid level (layers) of the cut that starts this step, -1 for the first.
    text : str
        The sentence.
    room_id : int
        Room (id of the rooms layer) where the step ends.
    regions : tuple of str
        Region (``"corridor"``, ``"hall"``, ``"room"``) of the step's first
        and last stretch: two consecutive steps without a turn or a door
        between them never continue the same region.
    """

    step: int
    kind: str
    direction: str
    angle: float
    length: float
    dist_from: float
    dist_to: float
    start: int
    stop: int
    doors: int
    turns: int
    level: int
    text: str
    room_id: int = 0
    regions: tuple = ()


@dataclass(frozen=True, eq=False)
class Guidance:
    """Turn-by-turn guidance for one route.

    Attributes
    ----------
    instructions : tuple of Instruction
    max_instructions : int
    level : int
        Pyramid level of the chosen description: the highest cut level used
        (-1: no cut, a single step).
    fine_count : int
        Number of stretches of the finest description.
    counts : tuple of (int, int)
        ``(level, number of instructions)`` of the description at every
        distinct cut level, coarse to fine (before the budget).
    unit : str
        ``"m"``, ``"map units"`` or ``"px"``.
    scale : float
        Units of ``unit`` per map unit (metres per map unit, or 1).
    length : float
        Route length in ``unit``.
    thresholds : dict
        ``theta`` (door, layers), ``hall_height`` (layers),
        ``corridor_ratio``, ``turn_angle``, ``straight_angle``.
    """

    instructions: tuple
    max_instructions: int
    level: int
    fine_count: int
    counts: tuple
    unit: str
    scale: float
    length: float
    thresholds: dict = field(repr=False)

    @property
    def count(self):
        return len(self.instructions)

    @property
    def text(self):
        """Plain text: one numbered line per instruction (see :func:`guidance_text`)."""
        return guidance_text(self)


@dataclass(frozen=True, eq=False)
class GuidanceResult:
    """Result of :func:`guidance_job`: plan, router, route, segments, guidance, layers."""

    plan: Floorplan
    router: Router
    route: Route
    segments: object
    guidance: Guidance
    layers: dict = field(repr=False)


# ---------------------------------------------------------------------------
# Geometry helpers
# ---------------------------------------------------------------------------


def _dp(points, tol):
    """Indices of the Douglas-Peucker simplification of ``points`` (m, 2)."""
    keep = np.zeros(points.shape[0], dtype=bool)
    keep[[0, -1]] = True
    stack = [(0, points.shape[0] - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        p, q = points[a], points[b]
        seg = q - p
        mid = points[a + 1:b] - p
        norm = math.hypot(*seg)
        if norm == 0:
            d = np.hypot(mid[:, 0], mid[:, 1])
        else:
            d = np.abs(seg[0] * mid[:, 1] - seg[1] * mid[:, 0]) / norm
        i = int(np.argmax(d))
        if d[i] > tol:
            k = a + 1 + i
            keep[k] = True
            stack += [(a, k), (k, b)]
    return np.flatnonzero(keep)


class _Geometry:
    """Headings along a route in a right-handed, y-up frame (left turns positive)."""

    def __init__(self, router, route):
        xy = np.asarray(route.geometry.coords, dtype=np.float64)
        if router.transform.determinant > 0:  # y-down frame (pixel units): mirror to y-up
            xy = xy * np.array([1.0, -1.0])
        self.xy = xy
        self.d = route.distance
        self.h = route.heights
        self.ps = router.pixel_size
        self.length = route.length

    def at(self, s):
        s = min(max(s, 0.0), self.length)
        return np.array([np.interp(s, self.d, self.xy[:, 0]), np.interp(s, self.d, self.xy[:, 1])])

    def window(self, i):
        return max(MIN_WINDOW, 2 * int(self.h[i])) * self.ps

    def angle(self, i):
        """Signed heading change (degrees, left positive) at vertex ``i``."""
        s, w = self.d[i], self.window(i)
        a, b, c = self.at(s - w), self.at(s), self.at(s + w)
        u, v = b - a, c - b
        if not (np.any(u) and np.any(v)):
            return 0.0
        return math.degrees(math.atan2(u[0] * v[1] - u[1] * v[0], u[0] * v[0] + u[1] * v[1]))


def _direction(angle):
    if abs(angle) < STRAIGHT_ANGLE:
        return "straight"
    return "left" if angle > 0 else "right"


def _turns(geo, a, b):
    """Vertex indices strictly inside (a, b) where the route turns by >= TURN_ANGLE."""
    if b - a < 2:
        return []
    tol = max(1.0, float(np.median(geo.h[a:b + 1]))) * geo.ps
    cand = a + _dp(geo.xy[a:b + 1], tol)[1:-1]
    found = []
    for i in cand:
        ang = geo.angle(int(i))
        if abs(ang) >= TURN_ANGLE:
            found.append((int(i), ang))
    # of turns closer than one window, keep the sharpest
    out = []
    for i, ang in found:
        if out and geo.d[i] - geo.d[out[-1][0]] < geo.window(i):
            if abs(ang) > abs(out[-1][1]):
                out[-1] = (i, ang)
            continue
        out.append((i, ang))
    # a turn needs room on both sides (not at the very ends of the stretch)
    return [i for i, _ in out if geo.d[i] - geo.d[a] >= 0.5 * geo.window(i)
            and geo.d[b] - geo.d[i] >= 0.5 * geo.window(i)]


# ---------------------------------------------------------------------------
# Fine description
# ---------------------------------------------------------------------------


@dataclass
class _Stretch:
    start: int
    stop: int
    region: str          # corridor / hall / room
    door: bool = False   # ends with a door
    turn: bool = False   # starts at a turn inside the region
    kind: str = ""
    angle: float = 0.0
    level: int = -1      # level of the cut at the start
    door_start: int = -1  # vertex where the door begins (if door)
    via: int = 0         # waypoint number at the start (1-based), 0: none
    end: bool = False    # a corridor stretch that runs to the corridor's end
    opening: str = ""    # first stretch: "the door on your left" (leave) or "turn left" (facing)


def _split_at_waypoints(router, route, fine):
    """Cut the stretches at the route's waypoints; the stretch after waypoint k gets ``via = k``."""
    idx = [int(i) for i in route.waypoint_index[1:-1]]
    if not idx:
        return fine
    geo = _Geometry(router, route)
    out = list(fine)
    for k, w in enumerate(idx, start=1):
        for j, st in enumerate(out):
            if st.start < w < st.stop:
                door_first = st.door and st.door_start < w
                head_kind = st.region if st.kind in ("arrive", "door") else st.kind
                if st.kind == "door" and door_first:
                    head_kind = "door"
                tail_kind = "arrive" if st.kind == "arrive" else st.region
                if st.kind == "door" and st.door and not door_first:
                    tail_kind = "door"
                head = replace(st, stop=w, door=door_first, kind=head_kind, end=False)
                tail = replace(st, start=w, door=st.door and not door_first, turn=False, opening="",
                               kind=tail_kind,
                               angle=geo.angle(w), level=-1, via=k,
                               door_start=st.door_start if not door_first else -1)
                out[j:j + 1] = [head, tail]
                break
            if st.start == w and j > 0:
                out[j] = replace(st, via=k)
                break
    return out


def _fine(router, route, segs, hall_height):
    geo = _Geometry(router, route)
    rooms = router.rooms if segs.by == "rooms" else None
    stretches = []
    pending_door = None  # a door piece at the very start
    for k in range(segs.count):
        a, b, kind = int(segs.start[k]), int(segs.stop[k]), str(segs.kind[k])
        if kind == "door":
            if stretches:
                st = stretches[-1]
                st.stop, st.door = b, True
                st.door_start = a
            else:
                pending_door = (a, b)
            continue
        region = kind
        if kind == "room" and rooms is not None and segs.room_id[k] > 0:
            if rooms.max_height[segs.room_id[k] - 1] >= hall_height:
                region = "hall"
        cuts = _turns(geo, a, b) if region in ("corridor", "hall") else []
        bounds = [a, *cuts, b]
        for j in range(len(bounds) - 1):
            stretches.append(_Stretch(bounds[j], bounds[j + 1], region, turn=j > 0))
        if pending_door is not None:
            stretches[0].start = pending_door[0]
            pending_door = None
    if not stretches:  # the route is one door piece
        a, b = pending_door
        stretches.append(_Stretch(a, b, "room"))
    n_doors = sum(s.door for s in stretches)
    for i, st in enumerate(stretches):
        if i == 0:
            st.kind = "leave" if n_doors and st.region in ("room", "hall") else st.region
        elif i == len(stretches) - 1:
            st.kind = "arrive"
        elif st.turn:
            st.kind = "turn"
        elif st.door and st.door_start >= 0 and \
                route.distance[st.door_start] - route.distance[st.start] < \
                2 * geo.window(st.door_start):
            st.kind = "door"
        else:
            st.kind = st.region
        if i > 0:
            st.angle = geo.angle(st.start)
            prev = stretches[i - 1]
            if prev.door:
                st.level = int(route.heights[prev.door_start:prev.stop + 1].min())
            else:
                st.level = int(route.heights[st.start])
    for i, st in enumerate(stretches[:-1]):
        if st.region == "corridor":
            st.end = _corridor_end(router, route, st)
    return stretches


def _corridor_end(router, route, st):
    """True when corridor stretch ``st`` runs to the end of its corridor.

    The stretch's axis runs from its first vertex to the vertex where it
    ends (for a stretch that ends with a door: where the route turns into
    the door, ``max_height`` vertices before it).  A ray from that vertex
    along the axis, through free pixels of the corridor's room, meets the
    end wall (or the corridor's mouth) within twice the corridor's largest
    height plus two pixels: the corridor ends there.  A door taken to one
    side (more than half the corridor's height off the axis) is no end: it
    is counted by :func:`_door_landmark` instead.
    """
    rc = route.pixels
    a = st.start
    e = st.door_start if st.door and st.door_start >= 0 else st.stop
    if e - a < 4:
        return False
    hmax = float(route.heights[a:e + 1].max())
    cut = max(a + 2, e - int(hmax)) if st.door else e
    labels = router.rooms.labels
    cid = int(labels[rc[(a + cut) // 2, 0], rc[(a + cut) // 2, 1]])
    if cid <= 0:
        return False
    p0 = rc[a].astype(np.float64) + 0.5
    p = rc[cut].astype(np.float64) + 0.5
    u = p - p0
    norm = math.hypot(*u)
    if norm < 2:
        return False
    u /= norm
    if st.door:  # the door must be ahead, not to one side
        entry = rc[min(e + 1, rc.shape[0] - 1)].astype(np.float64) + 0.5
        rel = entry - p
        if abs(u[0] * rel[1] - u[1] * rel[0]) >= 0.5 * hmax:
            return False
    free = router.pyramid.free
    rows, cols = labels.shape
    limit = int(2 * hmax + 2)
    for t in range(1, limit + 1):
        r, c = int(p[0] + t * u[0]), int(p[1] + t * u[1])
        if not (0 <= r < rows and 0 <= c < cols) or not free[r, c] or labels[r, c] != cid:
            return True
    return False


def _merge(fine, d, min_len):
    """Merge stretches shorter than ``min_len`` into a neighbour, and repeats of one action.

    A short stretch joins the one before it, or the one after it when the
    one before ends with a door (the door stays an action of its own); the
    first joins the next.  A stretch that continues the region of the one
    before it without a turn or a door between them joins it too, and so do
    the last steps into the goal's room.  A stretch that starts at a
    waypoint always starts a step.  Distances add up as before.
    """
    out = []
    pending = None  # a short stretch after a door, carried into the next one
    for i, st in enumerate(fine):
        if pending is not None:
            st.start, st.angle, st.level, st.turn = pending.start, pending.angle, pending.level, pending.turn
            pending = None
        if out and not st.via:
            prev = out[-1]
            short = d[st.stop] - d[st.start] < min_len
            same = (st.region == prev.region and not prev.door
                    and _direction(st.angle) == "straight")
            if st.kind == "arrive" and (short or same):  # the last few steps, or more of the same
                prev.stop, prev.end = st.stop, st.end
                if prev.kind != "leave":
                    prev.kind = "arrive"
                continue
            if same or (short and not prev.door):
                prev.stop, prev.door, prev.end = st.stop, st.door, st.end
                if st.door:
                    prev.door_start = st.door_start
                continue
            if short and i + 1 < len(fine) and not fine[i + 1].via and not st.door:
                pending = st
                continue
            if short and not st.door:  # a few steps past the door to a waypoint
                prev.stop, prev.end = st.stop, st.end
                continue
        out.append(st)
    if len(out) > 1 and d[out[0].stop] - d[out[0].start] < min_len and not out[1].via:
        nxt = out[1]
        nxt.start, nxt.angle, nxt.level = out[0].start, 0.0, -1
        if out[0].kind == "leave":
            nxt.kind = "leave" if nxt.kind != "arrive" else nxt.kind
        if out[0].kind != "leave" or nxt.kind == "leave":
            nxt.opening = out[0].opening
        out = out[1:]
    return out


def _door_landmark(router, route, st):
    """(ordinal, side) of the door that ends corridor stretch ``st`` among its doors on that side.

    A corridor stretch is straight (stretches are cut at turns): its axis
    runs from the stretch's first vertex towards the vertex where the
    route turns into the door it takes (``max_height`` vertices before the
    door piece).  The doors of the corridor's room are placed along the
    axis by projection and sided by their signed distance from it (left or
    right of a walker); a door farther from the axis than twice the
    corridor's largest height plus four pixels is not seen.  None when the
    stretch does not end at a door of its room, or when that door is ahead
    (less than half the corridor's height to one side: the end of the
    corridor).
    """
    rooms = router.rooms
    rc = route.pixels
    a, ds = st.start, st.door_start
    if not st.door or ds < 0 or ds - a < 4:
        return None
    cid = int(rooms.labels[rc[ds - 1, 0], rc[ds - 1, 1]])
    doors = rooms.doors
    if cid <= 0 or doors.count == 0:
        return None
    mine = np.flatnonzero((doors.room_a == cid) | (doors.room_b == cid))
    if mine.size == 0:
        return None
    hmax = float(route.heights[a:ds].max())
    cut = max(a + 2, ds - int(hmax))
    p0 = rc[a].astype(np.float64) + 0.5
    u = rc[cut].astype(np.float64) + 0.5 - p0
    norm = math.hypot(*u)
    if norm == 0:
        return None
    u /= norm
    rel = doors.center[mine] - p0
    along = rel @ u
    # (row, col) with y down: left of the heading has a positive (col, -row) cross product
    lateral = u[1] * -rel[:, 0] - (-u[0]) * rel[:, 1]
    entry = rc[ds].astype(np.float64) + 0.5
    goal = int(np.argmin(np.hypot(*(doors.center[mine] - entry).T)))
    side = lateral[goal]
    if abs(side) < 0.5 * hmax:
        return None
    seen = (np.abs(lateral) <= 2 * hmax + 4) & (along >= 0) & (along <= along[goal])
    rank = int(np.count_nonzero(seen & (lateral * side > 0) & (np.arange(mine.size) != goal))) + 1
    return rank, ("left" if side > 0 else "right")


def _side(angle, behind="behind you"):
    """Where a heading ``angle`` (degrees, left positive) off the facing lies."""
    if abs(angle) <= 45:
        return "ahead"
    if abs(angle) >= 135:
        return behind
    return "on your left" if angle > 0 else "on your right"


def _opening(router, route, st, facing, segs):
    """How the first stretch starts from where the person is.

    For a stretch that leaves the start room through a door: ``"the door
    ahead"`` / ``"the door on your left"`` / ``"the door behind you"`` when
    ``facing`` (compass bearing in degrees, clockwise from the map's north,
    the image's top on plans without georeferencing) is known, else
    ``"the nearest door"`` / ``"the second-nearest door"`` when the start
    room has several doors, else ``""`` (just "the door").  For any other
    first stretch, with ``facing`` known: ``"turn left"``, ``"turn
    right"``, ``"turn around"`` or ``""`` (ahead).  The door is the route's
    first door piece of ``segs``.
    """
    geo = _Geometry(router, route)
    p0 = geo.xy[0]
    if st.kind == "leave":
        doors_at = np.flatnonzero(np.asarray(segs.kind) == "door")
        if doors_at.size == 0:
            return ""
        mid = (int(segs.start[doors_at[0]]) + int(segs.stop[doors_at[0]])) // 2
        if facing is not None:
            return "the door " + _side(_bearing_angle(facing, geo.xy[mid] - p0))
        rooms, rc = router.rooms, route.pixels
        rid = int(rooms.labels[rc[0, 0], rc[0, 1]])
        doors = rooms.doors
        if rid <= 0 or doors.count < 2:
            return ""
        mine = np.flatnonzero((doors.room_a == rid) | (doors.room_b == rid))
        if mine.size < 2:
            return ""
        centres = doors.center[mine]
        taken = int(np.argmin(np.hypot(*(centres - (rc[mid] + 0.5)).T)))
        far = np.hypot(*(centres - (rc[0] + 0.5)).T)
        rank = int(np.count_nonzero(far < far[taken]))
        return "the nearest door" if rank == 0 else f"the {_ordinal(rank + 1)}-nearest door"
    if facing is None:
        return ""
    ahead = geo.at(geo.window(0)) - p0
    if not np.any(ahead):
        return ""
    side = _side(_bearing_angle(facing, ahead), behind="around")
    return {"ahead": "", "around": "turn around"}.get(side, side.replace("on your ", "turn "))


def _bearing_angle(facing, v):
    """Signed angle (degrees, left positive) from compass bearing ``facing`` to vector ``v`` (y up)."""
    b = math.radians(facing)
    f = (math.sin(b), math.cos(b))
    return math.degrees(math.atan2(f[0] * v[1] - f[1] * v[0], f[0] * v[0] + f[1] * v[1]))


def _ordinal(n):
    return _ORDINALS[n - 1] if 1 <= n <= len(_ORDINALS) else f"{n}th"


# ---------------------------------------------------------------------------
# Text
# ---------------------------------------------------------------------------


def _dist(value, unit):
    if unit == "m":
        if value < 10:
            v = max(0.5, round(value * 2) / 2)
            return f"{v:g} m"
        return f"{int(round(value))} m"
    return f"{value:.3g} {unit}"


_WHERE = {"corridor": "the corridor", "hall": "the hall", "room": "the room"}


def _clause(st, *, first, last, dist):
    """Clause of one stretch; ``dist`` is a distance string or None (merged step)."""
    turn = "" if first or _direction(st.angle) == "straight" else f"turn {_direction(st.angle)}"
    if first and st.kind != "leave":
        turn = st.opening
    if st.kind == "leave":
        main = "leave the room"
        if st.door:
            main += f" through {st.opening or 'the door'}"
        if dist:
            main += f" ({dist})"
        return main
    if st.kind == "arrive" or (last and not first):
        walk = f"walk {dist}" if dist else "walk"
        if st.region == "corridor" and dist:
            walk = f"follow the corridor for {dist}"
        elif st.region == "hall" and dist:
            walk = f"cross the hall ({dist})"
        walk += (" and go through the door" if st.door else "") + " to the destination"
        return ", ".join(p for p in (turn, walk) if p)
    if st.kind == "door":
        main = "go through the door"
        parts = [turn, main]
        return " and ".join(p for p in parts if p) + (f" ({dist})" if dist else "")
    verb = {"corridor": "follow the corridor", "hall": "cross the hall",
            "room": "walk through the room"}[st.region]
    if st.end:
        verb = "follow the corridor to its end"
    elif st.kind == "turn" and not dist and turn:  # inside a merged step: the turn says enough
        verb = ""
    if dist:
        verb += f" for {dist}" if st.region == "corridor" and not st.end else f" ({dist})"
    parts = [p for p in (turn, verb) if p]
    if st.door and not last:
        parts.append("go through the door")
    if len(parts) == 1:
        return parts[0]
    return ", ".join(parts[:-1]) + " and " + parts[-1]


def _sentence(members, *, first, last, length, unit):
    n = len(members)
    dist = _dist(length, unit)
    if n == 1:
        text = _clause(members[0], first=first, last=last, dist=dist)
    else:
        clauses = [_clause(m, first=first and j == 0, last=last and j == n - 1, dist=None)
                   for j, m in enumerate(members)]
        if n > 3:
            inner = members[1:-1]
            doors = sum(m.door for m in inner)  # the first clause names its own door
            dirs = [_direction(m.angle) for m in inner if _direction(m.angle) != "straight"]
            bits = []
            if dirs:  # every turn with its direction
                bits.append("turn " + ", then ".join(dirs))
            if doors:
                bits.append(f"go through {doors} door{'s' * (doors > 1)}")
            middle = " and ".join(bits) if bits else "go on"
            clauses = [clauses[0], middle, clauses[-1]]
        text = ", ".join(clauses[:-1]) + ", then " + clauses[-1] + f" ({dist} in all)"
    if last:
        text += "; you have arrived"
    return text[0].upper() + text[1:] + "."


# ---------------------------------------------------------------------------
# guide
# ---------------------------------------------------------------------------


def _check_facing(facing):
    if isinstance(facing, (bool, np.bool_)) or not isinstance(facing, (int, float, np.number)) \
            or not math.isfinite(facing):
        raise ArgumentError(f"facing must be a compass bearing in degrees (0 = north, 90 = east), "
                            f"got {facing!r}")
    return float(facing) % 360.0


def _units(router, metres_per_pixel):
    if metres_per_pixel is None:
        unit = "px" if router.transform.is_identity and router.crs is None else "map units"
        return unit, 1.0
    return "m", float(metres_per_pixel) / router.pixel_size


def guide(router, route, *, max_instructions=5, segments=None, metres_per_pixel=None,
          facing=None):
    """Turn-by-turn instructions for ``route``, at most ``max_instructions`` of them.

    Parameters
    ----------
    router : Router
        The router that found ``route`` (its pyramid, rooms and transform).
    route : Route
    max_instructions : int
        Budget N >= 1 (default 5).
    segments : Segments, optional
        ``router.segments(route)`` if already computed (rooms mode).
    metres_per_pixel : float, optional
        Metres per pixel side (e.g. ``plan.metres_per_pixel``); without it
        distances are in map units (``"px"`` on plans in pixel units).
    facing : float, optional
        The direction the person faces at the start, as a compass bearing
        in degrees (0 = the map's north, 90 = east; on plans without
        georeferencing 0 is the image's top).  The first instruction then
        starts from there: "Leave the room through the door on your left",
        "Turn around and follow the corridor ...".  Without it the exit
        door of a room with several doors is named by distance ("the
        nearest door").

    Returns
    -------
    Guidance

    Notes
    -----
    See the module docstring for the kinds, the thresholds and how the
    pyramid level chooses the description.  The step lengths add up to the
    route length (consecutive steps share their end vertex).

    Examples
    --------
    >>> import numpy as np
    >>> from indoortopo.routing import Router
    >>> free = np.zeros((7, 33), bool); free[1:6, 1:16] = free[1:6, 17:32] = True; free[3, 16] = True
    >>> r = Router(free)
    >>> g = guide(r, r.route((1.5, 3.5), (31.5, 3.5)), metres_per_pixel=0.5)
    >>> [i.kind for i in g.instructions]
    ['leave', 'arrive']
    >>> print(g.text, end="")
    1. Leave the room through the door (8.5 m).
    2. Walk 6.5 m to the destination; you have arrived.
    """
    if not isinstance(router, Router):
        raise ArgumentError(f"router must be an indoortopo.routing.Router, got {type(router).__name__}")
    if not isinstance(route, Route):
        raise ArgumentError(f"route must be an indoortopo.routing.Route, got {type(route).__name__}")
    if isinstance(max_instructions, (bool, np.bool_)) or \
            not isinstance(max_instructions, (int, np.integer)) or max_instructions < 1:
        raise ArgumentError(
            f"max_instructions must be an integer >= 1, got {max_instructions!r}; "
            "5 suits most people")
    if metres_per_pixel is not None:
        if isinstance(metres_per_pixel, bool) or not isinstance(metres_per_pixel, (int, float, np.number)) \
                or not math.isfinite(metres_per_pixel) or metres_per_pixel <= 0:
            raise ArgumentError(f"metres_per_pixel must be a number > 0, got {metres_per_pixel!r}")
    if facing is not None:
        facing = _check_facing(facing)
    n_max = int(max_instructions)
    segs = router.segments(route) if segments is None else segments
    rooms = router.rooms
    hall_height = HALL_FACTOR * float(np.median(rooms.max_height)) if rooms.count else math.inf
    fine = _fine(router, route, segs, hall_height)
    unit, scale = _units(router, metres_per_pixel)
    d = route.distance * scale
    theta = router.default_theta
    min_len = MIN_LENGTH if unit == "m" else 4.0 * theta * router.pixel_size * scale
    # the landmark of the destination: the n-th door on the left / right of the last corridor
    landmark = None
    if len(fine) >= 2 and fine[-2].region == "corridor":
        landmark = _door_landmark(router, route, fine[-2])
        if landmark is not None:
            landmark = landmark + (fine[-2].door_start,)
    fine[0].opening = _opening(router, route, fine[0], facing, segs)
    fine = _merge(_split_at_waypoints(router, route, fine), d, min_len)
    # order the cuts: by level, then the cut between the longer stretches first
    lengths = [d[s.stop] - d[s.start] for s in fine]
    # the cuts at waypoints first (a waypoint ends a step), then by level
    cut_order = sorted(range(1, len(fine)),
                       key=lambda i: (not fine[i].via, fine[i].level, -min(lengths[i - 1], lengths[i]), i))
    budget = max(n_max, 1 + sum(1 for s in fine if s.via))  # one step per leg at least
    levels = sorted({fine[i].level for i in range(1, len(fine))})
    counts = tuple((lv, 1 + sum(fine[i].level <= lv for i in range(1, len(fine)))) for lv in levels)
    chosen = sorted(cut_order[:budget - 1])
    level = max((fine[i].level for i in chosen), default=-1)
    bounds = [0, *chosen, len(fine)]
    out = []
    for k in range(len(bounds) - 1):
        members = fine[bounds[k]:bounds[k + 1]]
        a, b = members[0].start, members[-1].stop
        first, last = k == 0, k == len(bounds) - 2
        length = float(d[b] - d[a])
        if first and last:  # a single step
            doors = sum(m.door for m in members)
            kind = "go" if len(members) > 1 or n_max == 1 else members[0].kind
            if kind == "go":
                via = f" through {doors} door{'s' * (doors != 1)}" if doors else ""
                text = f"Go to the destination ({_dist(length, unit)}{via}); you have arrived."
            else:
                text = _sentence(members, first=True, last=True, length=length, unit=unit)
        else:
            kind = members[0].kind
            text = _sentence(members, first=first, last=last, length=length, unit=unit)
        nxt = bounds[k + 1]
        if nxt < len(fine) and fine[nxt].via:  # the step ends at a waypoint
            text = text[:-1] + f" to waypoint {fine[nxt].via}."
        ang = 0.0 if first else float(members[0].angle)
        out.append(Instruction(
            step=k + 1, kind=kind, direction="" if first else _direction(ang), angle=ang,
            length=length, dist_from=float(d[a]), dist_to=float(d[b]), start=int(a), stop=int(b),
            doors=int(sum(m.door for m in members)),
            turns=int(sum(m.turn for m in members[1:]) + (members[0].turn and not first)),
            level=int(members[0].level) if not first else -1, text=text,
            room_id=int(rooms.labels[tuple(route.pixels[b])]),
            regions=(members[0].region, members[-1].region)))
    where = None if landmark is None else next(
        (j for j, x in enumerate(out) if x.start < landmark[2] <= x.stop), len(out) - 1)
    if where is not None and where < len(out) - 1 and " go through the door" in out[where].text:
        # the step that takes the door: "... and go through the third door on your right."
        x = out[where]
        door = f" go through the {_ordinal(landmark[0])} door on your {landmark[1]}"
        head, _, tail = x.text.rpartition(" go through the door")
        out[where] = replace(x, text=head + door + tail)
    elif landmark is not None and out:
        last_ins = out[-1]
        phrase = f"the destination is the {_ordinal(landmark[0])} door on your {landmark[1]}"
        text = last_ins.text.rstrip(".").replace("; you have arrived", "")
        if last_ins.kind == "go":  # "Go to the destination (30 m through 2 doors); it is the ..."
            phrase = phrase.replace("the destination is", "it is")
        else:
            text = text.replace(" and go through the door to", " to")
            text = text.replace("walk to the destination", "walk on").replace(" to the destination", "")
        out[-1] = replace(last_ins, text=f"{text}; {phrase}; you have arrived.")
    thresholds = {"theta": int(router.default_theta) if segs.by == "rooms" else None,
                  "hall_height": float(hall_height), "corridor_ratio": float(CORRIDOR_RATIO),
                  "turn_angle": TURN_ANGLE, "straight_angle": STRAIGHT_ANGLE}
    return Guidance(instructions=tuple(out), max_instructions=n_max, level=int(level),
                    fine_count=len(fine), counts=counts, unit=unit, scale=scale,
                    length=float(d[-1]), thresholds=thresholds)


# ---------------------------------------------------------------------------
# Outputs
# ---------------------------------------------------------------------------


def guidance_text(guidance):
    """Numbered lines, one per instruction, ending with a newline.

    Examples
    --------
    >>> i = Instruction(1, "go", "", 0.0, 12.0, 0.0, 12.0, 0, 9, 1, 0, -1,
    ...                 "Go to the destination (12 m through 1 door); you have arrived.")
    >>> g = Guidance((i,), 1, -1, 3, (), "m", 1.0, 12.0, {})
    >>> print(guidance_text(g), end="")
    1. Go to the destination (12 m through 1 door); you have arrived.
    """
    return "".join(f"{i.step}. {i.text}\n" for i in guidance.instructions)


def guidance_dict(guidance):
    """The guidance as a JSON-ready dict (instructions, unit, length, level, thresholds)."""
    return {
        "max_instructions": guidance.max_instructions,
        "count": guidance.count,
        "unit": guidance.unit,
        "length": guidance.length,
        "level": guidance.level,
        "fine_count": guidance.fine_count,
        "counts": [{"level": lv, "count": c} for lv, c in guidance.counts],
        "thresholds": dict(guidance.thresholds),
        "instructions": [
            {"step": i.step, "kind": i.kind, "direction": i.direction, "angle": round(i.angle, 3),
             "length": i.length, "dist_from": i.dist_from, "dist_to": i.dist_to,
             "doors": i.doors, "turns": i.turns, "level": i.level, "text": i.text}
            for i in guidance.instructions],
        "text": guidance_text(guidance),
    }


def guidance_layer(guidance, route, *, transform, crs):
    """Line layer of the steps in order: step, kind, direction, length, unit, ..., text.

    ``length`` is in the guidance's unit (metres when known); the geometry
    is the part of the route walked in the step, in map coordinates.
    """
    import geopandas as gpd

    xy = np.asarray(route.geometry.coords)
    ins = guidance.instructions
    geoms = [LineString(xy[i.start:i.stop + 1]) for i in ins]
    cols = {
        "step": np.array([i.step for i in ins], dtype=np.int64),
        "kind": [i.kind for i in ins],
        "direction": [i.direction for i in ins],
        "angle": np.array([i.angle for i in ins], dtype=np.float64),
        "length": np.array([i.length for i in ins], dtype=np.float64),
        "unit": [guidance.unit] * len(ins),
        "dist_from": np.array([i.dist_from for i in ins], dtype=np.float64),
        "dist_to": np.array([i.dist_to for i in ins], dtype=np.float64),
        "doors": np.array([i.doors for i in ins], dtype=np.int64),
        "turns": np.array([i.turns for i in ins], dtype=np.int64),
        "level": np.array([i.level for i in ins], dtype=np.int64),
        "text": [i.text for i in ins],
    }
    return gpd.GeoDataFrame(cols, geometry=geoms, crs=local_crs(crs, transform))


# ---------------------------------------------------------------------------
# Schematic map
# ---------------------------------------------------------------------------

_PALETTE = np.array([(166, 206, 227), (178, 223, 138), (251, 154, 153), (253, 191, 111),
                     (202, 178, 214), (255, 255, 153), (141, 211, 199), (190, 186, 218)],
                    dtype=np.uint8)
_MAP_FORMATS = {".png": "png", ".svg": "svg"}
_MAX_MAP_PIXELS = 1600


def map_format(path):
    p = Path(path).expanduser()
    fmt = _MAP_FORMATS.get(p.suffix.lower())
    if fmt is None:
        raise OutputPathError(f"map output {p} must end in .png or .svg")
    check_output_path(p, fmt)
    return p, fmt


def render_map(router, route, guidance, *, fmt="png", title=None, dpi=120):
    """The schematic map as PNG or SVG bytes.

    The plan is drawn faded, the rooms the route crosses in colour, the
    route in dark blue and the steps numbered at their start points (a flag
    at the destination); the instructions are listed below the map.  Uses
    matplotlib's object API (no pyplot state).

    Parameters
    ----------
    router : Router
    route : Route
    guidance : Guidance
    fmt : {"png", "svg"}
    title : str, optional
    dpi : int

    Returns
    -------
    bytes
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    _validate.choice(fmt, ("png", "svg"), "fmt")
    free = router.pyramid.free
    rows, cols = free.shape
    stride = max(1, int(math.ceil(max(rows, cols) / _MAX_MAP_PIXELS)))
    labels = router.rooms.labels
    rc = route.pixels
    crossed = np.unique(labels[rc[:, 0], rc[:, 1]])
    crossed = crossed[crossed > 0]
    lab = labels[::stride, ::stride]
    fr = free[::stride, ::stride]
    img = np.empty(lab.shape + (3,), dtype=np.uint8)
    img[...] = (120, 120, 120)              # walls, faded dark grey
    img[fr] = (238, 238, 238)               # other free space, faded
    for k, room in enumerate(crossed):
        img[lab == room] = _PALETTE[k % len(_PALETTE)]
    n = guidance.count
    lines = [f"{i.step}. {i.text}" for i in guidance.instructions]
    aspect = rows / cols
    width = 8.0
    text_h = 0.17 * sum(1 + len(t) // 100 for t in lines) + 0.35
    fig = Figure(figsize=(width, width * aspect + text_h), dpi=dpi)
    FigureCanvasAgg(fig)
    map_frac = (width * aspect) / (width * aspect + text_h)
    ax = fig.add_axes([0.02, 1 - map_frac + 0.01, 0.96, map_frac - 0.05])
    ax.imshow(img, extent=(0, cols, rows, 0), interpolation="nearest")
    x, y = rc[:, 1] + 0.5, rc[:, 0] + 0.5
    ax.plot(x, y, color="#08306b", lw=2.2, solid_capstyle="round", zorder=3)
    size = max(rows, cols)
    for i in guidance.instructions:
        px, py = x[i.start], y[i.start]
        ax.plot([px], [py], "o", ms=14, color="white", mec="#08306b", mew=1.8, zorder=4)
        ax.text(px, py, str(i.step), ha="center", va="center", fontsize=8, fontweight="bold",
                color="#08306b", zorder=5)
    ax.plot([x[-1]], [y[-1]], marker="*", ms=16, color="#e31a1c", mec="white", zorder=5)
    ax.set_xlim(0, cols)
    ax.set_ylim(rows, 0)
    ax.set_aspect("equal")
    ax.set_axis_off()
    del size
    ax.set_title(title or f"Route guidance: {n} step{'s' * (n != 1)}, "
                          f"{_dist(guidance.length, guidance.unit)}", fontsize=11)
    import textwrap
    wrapped = "\n".join(textwrap.fill(t, 100, subsequent_indent="    ") for t in lines)
    fig.text(0.03, 1 - map_frac - 0.01, wrapped, ha="left", va="top", fontsize=8.5,
             family="sans-serif")
    buf = _io.BytesIO()
    fig.savefig(buf, format=fmt)
    return buf.getvalue()


def write_map(path, router, route, guidance, *, title=None, dpi=120):
    """Write the schematic map to ``.png`` or ``.svg`` (by suffix), atomically.

    Returns
    -------
    pathlib.Path
    """
    p, fmt = map_format(path)
    data = render_map(router, route, guidance, fmt=fmt, title=title, dpi=dpi)
    return write_bytes_atomic(p, data, kind=fmt)


# ---------------------------------------------------------------------------
# Job
# ---------------------------------------------------------------------------


def guidance_job(plan, start, goal, *, via=(), max_instructions=5, weighting="height", blend=0.5,
                 corner_cutting=False, snap_tolerance=None, rooms=None, room_options=None,
                 facing=None, progress=None):
    """Route, instructions and layers on a plan, as the CLI and QGIS run it.

    Parameters
    ----------
    plan : Floorplan
    start, goal : (float, float)
        Map coordinates in the plan's CRS.
    via : sequence of (float, float)
    max_instructions : int
    weighting, blend, corner_cutting, snap_tolerance, rooms, room_options
        As for :class:`~indoortopo.routing.Router`.
    facing : float, optional
        Compass bearing (degrees) the person faces at the start, see :func:`guide`.
    progress : callable, optional
        ``progress(fraction, message)``; return False to cancel.

    Returns
    -------
    GuidanceResult
        ``layers`` has ``"steps"`` (the instruction segments) and ``"route"``.

    Examples
    --------
    >>> import numpy as np
    >>> from indoortopo.io import floorplan_from_array
    >>> free = np.zeros((7, 13), bool); free[1:6, 1:6] = free[1:6, 7:12] = True; free[3, 6] = True
    >>> r = guidance_job(floorplan_from_array(free, pixel_size=0.5), (1.0, 1.75), (5.5, 1.75),
    ...                  max_instructions=1)
    >>> print(r.guidance.text, end="")
    1. Go to the destination (4.5 m through 1 door); you have arrived.
    """
    if facing is not None:  # checked before the plan is segmented
        _check_facing(facing)
    router, prog = _job_router(plan, progress, weighting=weighting, blend=blend,
                               corner_cutting=corner_cutting, snap_tolerance=snap_tolerance,
                               rooms=rooms, room_options=room_options)
    prog(0.3, "searching the route")
    route = router.route(start, goal, via=via)
    prog(0.5, "segmenting rooms and doors")
    segs = router.segments(route)
    prog(0.8, "instructions")
    g = guide(router, route, max_instructions=max_instructions, segments=segs,
              metres_per_pixel=plan.metres_per_pixel, facing=facing)
    layers = {"steps": guidance_layer(g, route, transform=plan.transform, crs=plan.crs),
              "route": route_layer(route, transform=plan.transform, crs=plan.crs)}
    prog(1.0, f"{g.count} instructions for a route of {_dist(g.length, g.unit)}")
    return GuidanceResult(plan=plan, router=router, route=route, segments=segs, guidance=g,
                          layers=layers)
