"""Alternative routes: penalty and plateau methods, made topology-aware.

In a building there are countless near-identical routes that share no pixel
(shift a route by one pixel and it is "different"), so the road-network
notion of an alternative fails.  The contraction pyramid gives a notion of
*really* different: through other rooms, corridors or doors.  This module
generates candidate routes with four methods and keeps a small set that is
distinct in that sense.

Methods (``method=``):

``"penalty"``
    Repeat the shortest-path search; after every search multiply the weights
    of the pixels the route used by ``penalty`` (a step's weight is scaled by
    the mean factor of its two pixels).  The classic penalty method; on a
    grid the next route often just moves over by a pixel.
``"penalty-topology"``
    Also multiply the weights of *every* pixel of the threshold-connected
    components (layer ``tau``) that the route crosses, except the components
    of the start and the goal (every route crosses those), so that the next
    candidate avoids whole corridors and rooms.
``"plateau"``
    One forward tree from the start and one backward tree from the goal
    (plain weighting, pruned at ``bound`` times the optimal cost); a
    *plateau* is a maximal path shared by both trees, and each plateau gives
    one candidate, the via path through it.  Candidates are ranked by
    plateau length (longest first).
``"plateau-height"``
    The same on the height weighting ``w / (h_i + h_j)``: both trees are
    pulled to high (central) pixels, so plateaus form along the middle of
    corridors and through doors.

Selection (``distinct=``): two candidates are equivalent when they cross the
same regions, by the set of rooms (``"rooms"``), the set or the sequence of
threshold-component labels at ``tau`` (``"components"``, ``"sequence"``);
the shortest (lowest cost) candidate of each class is kept.  With
``"jaccard"`` a candidate is kept when the Jaccard similarity of its
component set at ``tau`` to every kept route is at most ``jaccard``.

Measures (Abraham et al. 2013), for every kept route: *stretch* = length /
length of the optimal route; *sharing* = length shared with another route /
own length; *local optimality* = Abraham's T-test: over a window of cost
``T = local_t`` times the optimal cost, centred on the middle of the
route's longest section not shared with the optimal route (the "via"
part), the ratio of the shortest-path cost between the window's ends to the
route's cost between them (1.0: the window is a shortest path, the route
passes the T-test).  The filters ``max_stretch``,
``max_sharing`` (against every kept route) and ``min_local_opt`` apply
before a candidate is kept; the paper's typical admissibility thresholds are
stretch <= 1.25, sharing <= 0.8 and T = 0.25.

References
----------
.. [1] I. Abraham, D. Delling, A. V. Goldberg, R. F. Werneck, "Alternative
   routes in road networks", ACM J. Exp. Algorithmics 18, 2013.
   :doi:`10.1145/2444016.2444019`
"""

import math
import threading
import weakref
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from . import _alternatives_kernels as _ak
from . import _kernels as _rk
from .. import _validate
from ..errors import ArgumentError
from ..io import Floorplan
from .router import Route, Router, _job_router
from ..topology.vector import layer_frame

__all__ = ["METHODS", "DISTINCT", "Alternative", "Alternatives", "AlternativesResult",
           "alternatives", "alternatives_job", "alternatives_layer", "parse_distinct"]

METHODS = ("penalty", "penalty-topology", "plateau", "plateau-height")
"""Names of the candidate-generation methods."""

DISTINCT = ("rooms+homotopy", "homotopy", "rooms", "components", "sequence", "jaccard")
"""Names of the candidate-selection rules."""

_TIE = 1e-9  # relative tolerance of the local-optimality test


# ---------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Alternative:
    """One selected route and its measures.

    Attributes
    ----------
    route : Route
        The route (cost under the router's weighting).
    rank : int
        1 for the optimal route, then by increasing cost.
    method : str
    iteration : int
        Penalty: the search that found it (1 = the optimal route); plateau:
        the rank of its plateau by length (0 = the optimal route).
    stretch : float
        Cost / cost of the optimal route (>= 1; what ``max_stretch`` limits).
    len_ratio : float
        Length / length of route #1 (may be below 1: the optimal route in
        cost keeps off the walls and can be longer than a detour).
    sharing : float
        Length shared with the optimal route / own length (1.0 for rank 1).
    max_sharing : float
        Largest sharing with any other selected route (0.0 when alone).
    local_opt : float
        T-test ratio in (0, 1] (1.0: passes); see the module docstring.
    components : tuple of int
        Threshold-component labels (layer ``tau``) crossed, in route order
        (runs merged).  A free pixel outside every component (height <=
        ``tau``: wall margins, doors) counts as part of the nearest one.
    rooms : tuple of int
        Room labels crossed, in route order (empty when rooms were not used).
    h_signature : tuple of int
        Signed crossings of the ray of every obstacle counted (see
        :func:`h_signature`, :attr:`Alternatives.obstacles`).
    """

    route: Route
    rank: int
    method: str
    iteration: int
    stretch: float
    len_ratio: float
    sharing: float
    max_sharing: float
    local_opt: float
    components: tuple
    rooms: tuple
    h_signature: tuple = ()

    @property
    def length(self):
        return self.route.length


@dataclass(frozen=True, eq=False)
class Alternatives:
    """The alternatives between two points.

    Attributes
    ----------
    routes : tuple of Alternative
        Selected routes, ``routes[0]`` the optimal route.
    method, distinct : str
    tau : int
        Layer of the threshold components used.
    k : int
        Routes asked for (the optimal one included).
    iterations : int
        Penalty: searches run (the optimal one included); plateau: 1.
    searches : int
        Shortest-path searches run to generate candidates (penalty:
        ``iterations``; plateau: the optimal route plus the two trees).
    candidates : int
        Candidate paths generated (penalty: one per search; plateau: the
        plateaus within the bound).
    evaluated : int
        Candidates traced and tested.
    checks : int
        Searches of the local-optimality test.
    settled : int
        Pixels settled by all searches.
    sharing : ndarray of float64, shape (m, m)
        ``sharing[i, j]``: length of route i shared with route j / length of i.
    obstacles : int
        Obstacles counted by the homotopy rule (blocked pieces surrounded by
        walkable space of at least ``min_obstacle``).
    band : int
        Penalty methods: half-width of the penalty band in pixels (-1: each
        route pixel's clearance, capped).
    """

    routes: tuple
    method: str
    distinct: str
    tau: int
    k: int
    iterations: int
    searches: int
    candidates: int
    evaluated: int
    checks: int
    settled: int
    sharing: np.ndarray = field(repr=False)
    obstacles: int = 0
    band: int = 0

    @property
    def count(self):
        return len(self.routes)

    @property
    def searches_per_route(self):
        """Shortest-path searches per alternative found (beyond route #1); inf when none."""
        return self.searches / (self.count - 1) if self.count > 1 else math.inf

    @property
    def shortest(self):
        return self.routes[0].route


# ---------------------------------------------------------------------------
# Arguments
# ---------------------------------------------------------------------------


def parse_distinct(text):
    """Split a CLI selection rule ``rooms+homotopy | homotopy | rooms | components:TAU | sequence:TAU | jaccard:J``.

    Returns
    -------
    (str, int or float or None)

    Examples
    --------
    >>> parse_distinct("components:3"), parse_distinct("rooms"), parse_distinct("jaccard:0.5")
    (('components', 3), ('rooms', None), ('jaccard', 0.5))
    """
    if not isinstance(text, str):
        raise ArgumentError(f"distinct must be a string such as 'rooms' or 'components:3', got {text!r}")
    name, _, value = text.partition(":")
    name = name.strip().lower()
    _validate.choice(name, DISTINCT, "distinct")
    value = value.strip()
    if name in ("rooms", "homotopy", "rooms+homotopy"):
        if value:
            raise ArgumentError(f"distinct {name!r} takes no value, got {text!r}")
        return name, None
    if name == "jaccard":
        if not value:
            return name, None
        try:
            j = float(value)
        except ValueError:
            raise ArgumentError(f"distinct {text!r}: {value!r} is not a number in [0, 1]") from None
        if not 0 <= j <= 1:
            raise ArgumentError(f"distinct {text!r}: the Jaccard threshold must be in [0, 1]")
        return name, j
    if not value:
        return name, None
    try:
        tau = int(value)
    except ValueError:
        raise ArgumentError(f"distinct {text!r}: {value!r} is not a layer number (integer >= 0)") from None
    return name, _validate.level(tau, "tau")


# ---------------------------------------------------------------------------
# Workspace (per router, reused between queries)
# ---------------------------------------------------------------------------


class _Workspace:
    """Search arrays and lookup tables of one router."""

    def __init__(self, router):
        self.router = router
        self.lock = threading.Lock()
        hp = router.padded_heights
        n = hp.shape[0]
        self.n = n
        n_free = int(np.count_nonzero(hp))
        itype = router.index_dtype
        self.itype = itype
        self.pool = 2 * n_free + 1024
        self.trees = []  # [(dist, parent, pool_node, pool_next)] grown on demand
        self.head = np.full(router.n_buckets, -1, dtype=itype)
        self.pm = None
        self.range0 = (0, -1)
        self.allow = None
        self.no_allow = np.empty(0, np.uint8)
        self.no_lab = np.empty(0, np.int32)
        self.labels = {}
        self.rooms = None
        self.obstacles_cache = {}
        self.mark = None
        self.stamp = 0
        self.band_allow = None

    def next_stamp(self):
        """A fresh stamp for the band kernel's visit marks."""
        if self.mark is None:
            self.mark = np.zeros(self.n, np.int32)
        self.stamp += 2  # band_pixels uses two stamps
        if self.stamp >= 2 ** 31 - 3:
            self.mark[:] = 0
            self.stamp = 1
        return self.stamp

    def band(self, path, radius, cap=0):
        """Flat indices of the band of ``radius`` pixels around ``path`` (-1: clearance up to ``cap``)."""
        r = self.router
        return _ak.band_pixels(r.padded_heights, r.padded_width, path, radius, cap, self.mark,
                               self.next_stamp())

    def obstacles(self, min_px):
        """(row, col) of the ray start of every obstacle of at least ``min_px`` blocked pixels.

        Obstacles are the connected blocked pieces that the walkable space
        surrounds (not touching the plan's border, where every wall
        attached to the outer wall belongs).  The ray of an obstacle runs
        up the column line ``x = col`` (pixel edge) from its topmost,
        leftmost pixel's top-left corner at ``y = row``.
        """
        if min_px not in self.obstacles_cache:
            pyr = self.router.pyramid
            blocked = np.ones((pyr.shape[0] + 2, pyr.shape[1] + 2), bool)
            blocked[1:-1, 1:-1] = ~pyr.free
            # without corner cutting, diagonally touching blocked pixels close the gap between them
            structure = None if self.router.corner_cutting else np.ones((3, 3), bool)
            lab, count = ndimage.label(blocked, structure=structure)
            outer = lab[0, 0]
            area = np.bincount(lab.ravel(), minlength=count + 1)
            keep = np.flatnonzero(area >= max(min_px, 1))
            keep = keep[(keep != outer) & (keep != 0)]
            if keep.size:
                flat = np.arange(lab.size, dtype=np.int64).reshape(lab.shape)
                first = np.asarray(ndimage.minimum(flat, lab, keep), dtype=np.int64).reshape(-1)
                w = lab.shape[1]
                rays = np.stack([first // w - 1, first % w - 1], axis=1)
            else:
                rays = np.zeros((0, 2), np.int64)
            self.obstacles_cache[min_px] = (rays, area[keep].astype(np.int64))
        return self.obstacles_cache[min_px]

    def tree(self, i):
        while len(self.trees) <= i:
            hp = self.router.padded_heights
            self.trees.append([np.where(hp > 0, np.inf, -np.inf), np.zeros(self.n, np.uint8),
                               np.empty(self.pool, self.itype), np.empty(self.pool, self.itype)])
        return self.trees[i]

    def flat_labels(self, tau):
        """Threshold-component labels of layer ``tau`` on the padded flat grid, and their count."""
        if tau not in self.labels:
            comps = self.router.pyramid.components(tau)
            rows, cols = self.router.pyramid.shape
            inner = comps.labels.astype(np.int32)
            if comps.count:
                # free pixels of height <= tau (walls' margins, doors) belong to the nearest
                # component, so a route hugging a wall still counts as crossing the corridor
                gap = (inner == 0) & self.router.pyramid.free
                if gap.any():
                    _, (ri, ci) = ndimage.distance_transform_edt(inner == 0, return_indices=True)
                    inner[gap] = inner[ri[gap], ci[gap]]
            lab = np.zeros((rows + 2, cols + 2), np.int32)
            lab[1:-1, 1:-1] = inner
            self.labels[tau] = (lab.reshape(-1), int(comps.count))
        return self.labels[tau]

    def room_labels(self):
        """Room labels on the padded flat grid."""
        if self.rooms is None:
            rows, cols = self.router.pyramid.shape
            lab = np.zeros((rows + 2, cols + 2), np.int32)
            lab[1:-1, 1:-1] = self.router.rooms.labels
            self.rooms = lab.reshape(-1)
        return self.rooms

    def run(self, tree, wtab, delta, src, dst, *, factor=0.0, bound=math.inf, max_factor=1.0,
            pm=None, lab=None, cm=None, allow=None, other=None, other_default=math.inf,
            hsrc=-1, hstep=None, keep=False):
        """One search; returns (found, lo, hi, settled, goal_dist). ``keep``: leave dist/parent set."""
        r = self.router
        empty_f = np.empty(0, np.float64)
        empty_i = np.empty(0, np.int32)
        nbuckets = int(float(wtab[:, 2:].max()) * max_factor / delta) + 2
        if self.head.shape[0] < nbuckets:
            self.head = np.full(nbuckets, -1, dtype=self.itype)
        t = self.tree(tree)
        while True:
            try:
                found, lo, hi, settled, gd = _ak.search(
                    r.padded_heights, wtab, r.padded_width, src, dst, factor, bound, 1.0 / delta, nbuckets,
                    r.corner_cutting, empty_f if pm is None else pm,
                    empty_i if lab is None else lab, empty_f if cm is None else cm,
                    self.no_allow if allow is None else allow,
                    empty_f if other is None else other, other_default,
                    int(hsrc), empty_f if hstep is None else hstep,
                    t[0], t[1], self.head, t[2], t[3])
            except BaseException:  # pragma: no cover - e.g. KeyboardInterrupt
                _rk.reset(t[0], self.head, 0, t[0].shape[0] - 1)
                raise
            if settled >= 0:
                break
            _rk.reset(t[0], self.head, lo, hi)
            size = 2 * t[2].shape[0]
            t[2] = np.empty(size, self.itype)
            t[3] = np.empty(size, self.itype)
            self.pool = max(self.pool, size)
        _rk.reset(t[0][:0], self.head, 0, -1)  # empty the bucket ring
        if not keep:
            _rk.reset(t[0], self.head, lo, hi)
        return bool(found), int(lo), int(hi), int(settled), float(gd)

    def release(self, tree, lo, hi):
        _rk.reset(self.tree(tree)[0], self.head, lo, hi)


_WORKSPACES = weakref.WeakKeyDictionary()
_WS_LOCK = threading.Lock()


def _workspace(router):
    with _WS_LOCK:
        ws = _WORKSPACES.get(router)
        if ws is None:
            ws = _WORKSPACES[router] = _Workspace(router)
        return ws


# ---------------------------------------------------------------------------
# Candidates
# ---------------------------------------------------------------------------


class _Candidate:
    __slots__ = ("path", "cost", "cum", "length", "edges", "elen", "comps", "rooms", "key",
                 "iteration", "local_opt", "index", "hsig", "major")

    def __init__(self, path, iteration):
        self.path = path
        self.iteration = iteration
        self.local_opt = None


class _Query:
    """State of one alternatives query."""

    def __init__(self, router, ws, src, dst, tau, distinct, use_rooms, min_px, sliver):
        self.r = router
        self.ws = ws
        self.src, self.dst = src, dst
        self.tau = tau
        self.distinct = distinct
        self.lab, _ = ws.flat_labels(tau)
        self.room_flat = ws.room_labels() if use_rooms else None
        self.rays, _ = ws.obstacles(min_px)
        self.sliver = sliver
        self.checks = 0
        self.settled = 0
        w = router.padded_width
        off = np.array([-w, -w + 1, 1, w + 1, w, w - 1, -1, -w - 1])
        order = np.argsort(off)
        self.off_sorted, self.off_code = off[order], order

    def make(self, path, iteration):
        r = self.r
        c = _Candidate(path, iteration)
        c.cum = _ak.path_cost(r.padded_heights, r.weights, r.padded_width, path)
        c.cost = float(c.cum[-1])
        d = np.diff(path)
        codes = self.off_code[np.searchsorted(self.off_sorted, d)]
        c.elen = r.step_length[codes]
        c.length = float(c.elen.sum())
        c.edges = np.minimum(path[:-1], path[1:]) * self.ws.n + np.maximum(path[:-1], path[1:])
        c.comps = _runs(self.lab[path])
        c.rooms = _runs(self.room_flat[path]) if self.room_flat is not None else ()
        c.hsig = tuple(int(v) for v in h_signature(r.pixels_of(path), self.rays))
        if self.room_flat is not None:
            # rooms the route really crosses: a sliver (a corner cut, a few pixels) does not count
            ids, n = np.unique(self.room_flat[path], return_counts=True)
            c.major = frozenset(int(i) for i, m in zip(ids, n) if i > 0 and m >= self.sliver)
        else:
            c.major = frozenset()
        if self.distinct == "rooms":
            c.key = c.major
        elif self.distinct == "homotopy":
            c.key = c.hsig
        elif self.distinct == "rooms+homotopy":
            c.key = (c.hsig, c.major)
        elif self.distinct == "sequence":
            c.key = c.comps
        else:
            c.key = frozenset(c.comps)
        return c

    def local_opt(self, c, t_cost, ref):
        """Abraham's T-test: shortest cost / route cost over one window of cost ``t_cost``.

        The window is centred on the middle (by cost) of the longest section
        of ``c`` not shared with the route ``ref`` (the optimal route), where
        a detour is least likely to be locally optimal.
        """
        if c.local_opt is not None:
            return c.local_opt
        cum = c.cum
        own = ~np.isin(c.edges, ref.edges)
        runs = _edge_runs(own)
        if runs.shape[0] == 0:
            c.local_opt = 1.0
            return 1.0
        lengths = cum[runs[:, 1] + 1] - cum[runs[:, 0]]
        i0, i1 = runs[int(np.argmax(lengths))]
        mid = 0.5 * (cum[i0] + cum[i1 + 1])
        a = int(np.searchsorted(cum, mid - 0.5 * t_cost, side="right")) - 1
        b = int(np.searchsorted(cum, mid + 0.5 * t_cost, side="left"))
        a, b = max(a, 0), min(b, cum.shape[0] - 1)
        best = 1.0
        if b - a >= 2:
            sub = cum[b] - cum[a]
            r = self.r
            # tree 2: free whenever a selection runs (trees 0 and 1 may hold the search trees)
            found, _, _, settled, d = self.ws.run(2, *r.weight_table(), int(c.path[a]), int(c.path[b]))
            self.checks += 1
            self.settled += settled
            if found and d < sub * (1 - _TIE):
                best = d / sub
        c.local_opt = best
        return best


def h_signature(rc, rays):
    """Signed crossings of a pixel path with the ray of every obstacle (its H-signature).

    Parameters
    ----------
    rc : ndarray of int, shape (n, 2)
        (row, col) of the path's pixels; the path runs through their centres.
    rays : ndarray of int, shape (m, 2)
        (row, col) of each obstacle's ray start; the ray is the line
        ``x = col`` for ``y < row`` (pixel edges, y down).

    Returns
    -------
    ndarray of int64, shape (m,)
        +1 per crossing from left to right, -1 per crossing back.  Two routes
        with the same ends pass every obstacle on the same side exactly when
        their signatures are equal (their homology class in the plane minus
        the obstacles).

    References
    ----------
    .. [1] S. Bhattacharya, V. Kumar, M. Likhachev, "Search-based path
       planning with homotopy class constraints", AAAI 2010.
       :doi:`10.1609/aaai.v24i1.7735`

    Examples
    --------
    >>> rays = np.array([[2, 3]])  # an obstacle whose top-left pixel is (2, 3)
    >>> over = np.array([[3, 1], [2, 1], [1, 1], [1, 2], [1, 3], [1, 4], [2, 4], [3, 4]])
    >>> under = np.array([[3, 1], [4, 1], [5, 1], [5, 2], [5, 3], [5, 4], [4, 4], [3, 4]])
    >>> h_signature(over, rays).tolist(), h_signature(under, rays).tolist()
    ([1], [0])
    """
    rc = np.asarray(rc, dtype=np.int64)
    out = np.zeros(rays.shape[0], np.int64)
    if rays.shape[0] == 0 or rc.shape[0] < 2:
        return out
    c1, c2 = rc[:-1, 1], rc[1:, 1]
    moving = np.flatnonzero(c1 != c2)
    if moving.size == 0:
        return out
    x = np.maximum(c1[moving], c2[moving])       # the column line crossed
    sign = (c2[moving] - c1[moving])
    y2 = rc[moving, 0] + rc[moving + 1, 0] + 1   # twice the row where it is crossed
    order = np.argsort(rays[:, 1], kind="stable")
    cols = rays[order, 1]
    lo = np.searchsorted(cols, x, side="left")
    hi = np.searchsorted(cols, x, side="right")
    for i in np.flatnonzero(hi > lo):
        for j in range(lo[i], hi[i]):
            k = order[j]
            if y2[i] < 2 * rays[k, 0]:
                out[k] += sign[i]
    return out


def _edge_runs(mask):
    m = np.asarray(mask, dtype=np.int8)
    d = np.diff(np.r_[0, m, 0])
    return np.stack([np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1], axis=1)


def _runs(values):
    v = np.asarray(values)
    v = v[v > 0]
    if v.size == 0:
        return ()
    keep = np.r_[True, v[1:] != v[:-1]]
    return tuple(int(x) for x in v[keep])


def _shared(a, b):
    """Length of candidate a shared with candidate b."""
    return float(a.elen[np.isin(a.edges, b.edges)].sum())


def _jaccard(a, b):
    sa, sb = set(a.comps), set(b.comps)
    union = sa | sb
    return len(sa & sb) / len(union) if union else 1.0


def _select(q, pool, *, k, distinct, jaccard, max_stretch, max_sharing, min_local_opt, t_cost):
    """Choose up to k candidates: the shortest of each class, filtered, greedily by cost."""
    first = pool[0]
    ok = [first]
    rest = []
    for c in pool[1:]:
        if max_stretch is not None and c.cost > max_stretch * first.cost * (1 + _TIE):
            continue
        rest.append(c)
    if distinct != "jaccard":
        best = {first.key: first}
        for c in rest:
            if c.key not in best or c.cost < best[c.key].cost:
                if c.key != first.key:
                    best[c.key] = c
        rest = [c for key, c in best.items() if c is not first]
    rest.sort(key=lambda c: c.cost)
    for c in rest:
        if len(ok) >= k:
            break
        if any(c.path.shape == o.path.shape and np.array_equal(c.path, o.path) for o in ok):
            continue  # the same route found twice
        if distinct == "jaccard" and any(_jaccard(c, o) > jaccard for o in ok):
            continue
        if max_sharing is not None and any(_shared(c, o) > max_sharing * c.length for o in ok):
            continue
        if min_local_opt is not None and q.local_opt(c, t_cost, first) < min_local_opt:
            continue
        ok.append(c)
    return ok


# ---------------------------------------------------------------------------
# The query
# ---------------------------------------------------------------------------


def alternatives(router, start, goal, *, k=3, method="penalty-topology", distinct="rooms+homotopy",
                 tau=None, jaccard=0.5, max_stretch=1.25, max_sharing=0.8, min_local_opt=None,
                 local_t=0.25, penalty=1.5, band=None, min_obstacle=None, max_iterations=None,
                 patience=3, bound=1.3, max_candidates=200, progress=None):
    """Up to ``k`` really different routes from ``start`` to ``goal``.

    Parameters
    ----------
    router : Router
        The prepared plan (its weighting is the one routes are measured in).
    start, goal : (float, float)
        Map coordinates in the plan's CRS.
    k : int
        Routes wanted, the optimal one included.
    method : {"penalty", "penalty-topology", "plateau", "plateau-height"}
        Candidate generation; see the module docstring.
    distinct : {"rooms+homotopy", "homotopy", "rooms", "components", "sequence", "jaccard"} or str
        Selection rule; also the CLI forms ``"components:TAU"``,
        ``"sequence:TAU"``, ``"jaccard:J"``.  Default ``"rooms+homotopy"``:
        two routes are different when they pass a real obstacle on
        different sides (H-signature) or cross different rooms (rooms the
        route spends fewer than ``2 * tau`` pixels in are slivers and do
        not count).
    tau : int, optional
        Layer of the threshold components (selection and the
        topology-aware penalty).  Default: the router's ``default_theta``
        (1.25 times the median door clearance), at which doors separate
        components.
    jaccard : float
        Largest Jaccard similarity of component sets to a kept route
        (``distinct="jaccard"``).
    max_stretch : float or None
        Largest cost / optimal cost of a kept route (Abraham: 1.25).
    max_sharing : float or None
        Largest shared length / own length with any kept route (Abraham: 0.8).
    min_local_opt : float or None
        Smallest local-optimality ratio of a kept route (1.0: strict
        T-test); None: measured, not filtered.
    local_t : float
        Window of the local-optimality test as a share of the optimal cost
        (Abraham: T = 0.25).
    penalty : float
        Weight factor (> 1) of the penalty methods.
    band : float, optional
        Penalty methods: width (map units; metres on a plan in metres) of
        the band around each route whose pixels are penalised, so that the
        next search cannot run one pixel beside it.  Default: at every
        route pixel the band reaches as far as its clearance (wall to wall
        across a corridor), at most ``4 * tau`` pixels.
    min_obstacle : float, optional
        Smallest area (map units squared; m² on a plan in metres) of a
        blocked piece surrounded by walkable space that the homotopy rule
        counts: pillars and furniture below it do not make routes
        different.  Default ``(4 * tau)²`` pixels (about 5 m² with 0.9 m
        doors at 5 cm pixels).
    max_iterations : int, optional
        Penalty methods: most searches (default ``4 * k + 2``).
    patience : int
        Penalty methods: stop after this many searches in a row that added
        no route to the selection.
    bound : float
        Search space of all methods: only pixels on some path of cost at
        most ``bound`` times the optimal cost (in the weighting searched)
        are searched.  Penalised searches and both plateau trees run inside
        this ellipse, which is why they cost a fraction of a full query.
    max_candidates : int
        Plateau methods: trace at most this many plateaus (the longest).
    progress : callable, optional
        ``progress(fraction, message)``; return False to cancel.

    Returns
    -------
    Alternatives

    Raises
    ------
    ArgumentError
        Bad option, or a point the router cannot route (see :meth:`Router.route`).

    Examples
    --------
    >>> from indoortopo import synthetic
    >>> plan = synthetic.corridor_loop(n_corridors=2, door=2)
    >>> r = Router(plan.free)
    >>> alts = alternatives(r, (12.5, 17.5), (75.5, 17.5), k=3)
    >>> alts.count, alts.routes[0].route.length == r.route((12.5, 17.5), (75.5, 17.5)).length
    (2, True)
    """
    if not isinstance(router, Router):
        raise ArgumentError(f"router must be an indoortopo.routing.Router, got {type(router).__name__}")
    k = _validate.count(k, "k")
    _validate.choice(method, METHODS, "method")
    name, value = parse_distinct(distinct)
    if name == "jaccard" and value is not None:
        jaccard = value
    elif value is not None:
        tau = value
    jaccard = _validate.number(jaccard, "jaccard", high=1.0, allow_none=False)
    max_stretch = _validate.number(max_stretch, "max_stretch", low=1.0)
    max_sharing = _validate.number(max_sharing, "max_sharing", high=1.0)
    min_local_opt = _validate.number(min_local_opt, "min_local_opt", high=1.0)
    local_t = _validate.number(local_t, "local_t", high=1.0, allow_none=False)
    penalty = _validate.number(penalty, "penalty", low=1.0, allow_none=False)
    if penalty <= 1.0 and method.startswith("penalty"):
        raise ArgumentError(f"penalty must be > 1 for method {method!r}, got {penalty}")
    band = _validate.number(band, "band")
    min_obstacle = _validate.number(min_obstacle, "min_obstacle")
    max_iterations = 4 * k + 2 if max_iterations is None else _validate.count(max_iterations, "max_iterations")
    patience = _validate.count(patience, "patience", low=0)
    bound = _validate.number(bound, "bound", low=1.0, allow_none=False)
    max_candidates = _validate.count(max_candidates, "max_candidates")
    prog = _validate.Progress(progress)
    tau = router.default_theta if tau is None else _validate.level(tau, "tau")
    px_area = abs(router.transform.determinant)
    min_px = (4 * max(tau, 1)) ** 2 if min_obstacle is None else int(math.ceil(min_obstacle / px_area))
    radius = -1 if band is None else int(round(0.5 * band / router.pixel_size))

    prog(0.0, "optimal route")
    points, src, dst = _ends(router, start, goal)
    ws = _workspace(router)
    r = router
    with ws.lock:
        q = _Query(router, ws, src, dst, tau, name, use_rooms=True, min_px=min_px,
                   sliver=2 * max(tau, 1))
        if ws.allow is None:
            ws.allow = np.zeros(ws.n, np.uint8)
        # phase 1: the optimal route (forward search up to the goal, tree kept)
        _, flo, fhi, s1, d = ws.run(0, *r.weight_table(), src, dst, keep=True)
        ws.range0 = (flo, fhi)
        try:
            q.settled += s1
            path0 = _rk.trace(ws.tree(0)[1], r.padded_width, src, dst)
            first = q.make(path0, 1 if method.startswith("penalty") else 0)
            first.local_opt = 1.0  # an optimal route: every subpath is a shortest path
            shortest = router.route_from_path(path0, cost=first.cost, points=points,
                                              waypoint_index=np.array([0, path0.size - 1]), settled=s1)
            pool = [first]
            t_cost = local_t * first.cost
            sel = dict(k=k, distinct=name, jaccard=jaccard, max_stretch=max_stretch,
                       max_sharing=max_sharing, min_local_opt=min_local_opt, t_cost=t_cost)
            if method.startswith("penalty"):
                searches, candidates = _penalty(q, pool, (flo, fhi, d), topology=method == "penalty-topology",
                                                penalty=penalty, max_iterations=max_iterations,
                                                patience=patience, radius=radius, cap=4 * max(tau, 1),
                                                bound=bound, sel=sel, prog=prog)
                iterations, evaluated = searches, len(pool)
            else:
                weighting = "plain" if method == "plateau" else "height"
                candidates, evaluated, searches = _plateau(
                    q, pool, (flo, fhi, d), weighting=weighting, bound=bound,
                    max_candidates=max_candidates, sel=sel, prog=prog, radius=4 * max(tau, 1))
                iterations = 1
        finally:
            ws.release(0, *ws.range0)
        prog(0.9, "measures")
        chosen = _select(q, pool, **sel)
        m = len(chosen)
        share = np.ones((m, m))
        for i in range(m):
            for j in range(m):
                if i != j:
                    share[i, j] = _shared(chosen[i], chosen[j]) / chosen[i].length
        for c in chosen:
            q.local_opt(c, t_cost, first)
    routes = []
    for i, c in enumerate(chosen):
        route = shortest if i == 0 else router.route_from_path(
            c.path, cost=c.cost, points=points,
            waypoint_index=np.array([0, c.path.shape[0] - 1], np.int64))
        others = np.delete(share[i], i)
        routes.append(Alternative(
            route=route, rank=i + 1, method=method, iteration=c.iteration,
            stretch=c.cost / first.cost, len_ratio=c.length / first.length,
            sharing=float(share[i, 0]), max_sharing=float(others.max()) if others.size else 0.0,
            local_opt=float(c.local_opt), components=c.comps, rooms=c.rooms,
            h_signature=c.hsig))
    prog(1.0, f"{len(routes)} of {k} routes")
    return Alternatives(routes=tuple(routes), method=method, distinct=name, tau=int(tau), k=k,
                        iterations=int(iterations), searches=int(searches),
                        candidates=int(candidates), evaluated=int(evaluated),
                        checks=int(q.checks), settled=int(q.settled), sharing=share,
                        obstacles=int(q.rays.shape[0]), band=int(radius))


def _ends(router, start, goal):
    """Points, and flat indices of the snapped start and goal (the checks of Router.route)."""
    points, (a, b) = router.snap_points(start, goal)
    return points, router.flat_index(a), router.flat_index(b)


def _corridor(q, wtab, delta, phase1, bound):
    """Backward tree pruned by the forward one, and the mask of pixels on paths of cost <= bound * d.

    Leaves tree 1 (backward, exact on the mask) set; returns (lo, hi) of
    tree 1, the bound and the mask size.
    """
    ws = q.ws
    flo, fhi, d = phase1
    limit = bound * d * (1 + _TIE)
    _, blo, bhi, s2, _ = ws.run(1, wtab, delta, q.dst, -1, bound=limit, other=ws.tree(0)[0],
                                other_default=d, keep=True)
    q.settled += s2
    size = _ak.ellipse(ws.tree(0)[0], ws.tree(1)[0], blo, bhi, d, limit, ws.allow)
    return blo, bhi, limit, size


def _penalty(q, pool, phase1, *, topology, penalty, max_iterations, patience, radius, cap, bound,
             sel, prog):
    r, ws = q.r, q.ws
    if ws.pm is None:
        ws.pm = np.ones(ws.n, np.float64)
    ws.next_stamp()  # the visit marks exist
    pm, allow = ws.pm, ws.allow
    blo, bhi, _, _ = _corridor(q, *r.weight_table(), phase1, bound)
    db = ws.tree(1)[0]
    lab, count = ws.flat_labels(q.tau)
    cm = np.ones(count + 1, np.float64)
    fixed = {int(lab[q.src]), int(lab[q.dst]), 0}
    touched = []
    pmax = cmax = 1.0
    searches = 1
    try:
        c = pool[0]
        kept, idle = 1, 0
        while searches < max_iterations:
            now = len(_select(q, pool, **sel))
            if now >= sel["k"]:
                break
            idle = 0 if now > kept else idle + 1
            kept = now
            if idle > patience:
                break
            idx = ws.band(c.path, radius, cap)
            pm[idx] *= penalty
            touched.append(idx)
            pmax = max(pmax, float(pm[idx].max()) if idx.size else pmax)
            if topology:
                hit = [x for x in set(c.comps) if x not in fixed]
                if hit:
                    cm[hit] *= penalty
                    cmax = float(cm.max())
            prog(0.1 + 0.8 * searches / max_iterations, f"penalty search {searches + 1}")
            # prune with the exact unpenalised distance to the goal (a lower bound of the
            # penalised one) against the penalised cost of the best candidate so far
            lab_ = lab if topology else None
            ub = min(_ak.penalised_cost(r.padded_heights, r.weights, r.padded_width, x.path, pm,
                                        lab if topology else ws.no_lab, cm) for x in pool)
            found, lo, hi, settled, _ = ws.run(
                2, *r.weight_table(), q.src, q.dst, max_factor=pmax * cmax, pm=pm,
                lab=lab_, cm=cm if topology else None, allow=allow, other=db,
                bound=ub * (1 + _TIE), keep=True)
            searches += 1
            q.settled += settled
            if not found:  # pragma: no cover - the mask always holds the optimal route
                ws.release(2, lo, hi)
                break
            path = _rk.trace(ws.tree(2)[1], r.padded_width, q.src, q.dst)
            ws.release(2, lo, hi)
            c = q.make(path, searches)
            pool.append(c)
    finally:
        for idx in touched:
            pm[idx] = 1.0
        allow[blo:bhi + 1] = 0
        ws.release(1, blo, bhi)
    return searches, searches


def _refine(q, c, radius):
    """The best route of the router's weighting inside a band of ``radius`` pixels around ``c``.

    Returns (candidate or None, settled): None when the band holds no
    route or the route passes an obstacle on another side (a band can
    reach over a thin wall).
    """
    r, ws = q.r, q.ws
    if ws.band_allow is None:
        ws.band_allow = np.zeros(ws.n, np.uint8)
    allow = ws.band_allow
    ws.next_stamp()  # the visit marks exist
    idx = ws.band(c.path, radius)
    allow[idx] = 1
    try:
        found, lo, hi, settled, _ = ws.run(2, *r.weight_table(), q.src, q.dst, allow=allow, keep=True)
        path = _rk.trace(ws.tree(2)[1], r.padded_width, q.src, q.dst) if found else None
        ws.release(2, lo, hi)
    finally:
        allow[idx] = 0
    if path is None:
        return None, settled
    better = q.make(path, c.iteration)
    if better.hsig != c.hsig or better.cost >= c.cost:
        return None, settled
    return better, settled


def _plateau(q, pool, phase1, *, weighting, bound, max_candidates, sel, prog, radius):
    r, ws = q.r, q.ws
    wtab, delta = r.weight_table(weighting)
    searches = 1
    flo, fhi, d = phase1
    prog(0.2, "backward tree")
    if weighting != "plain" or r.weighting == "plain":
        if wtab is not r.weights:  # the trees need the optimal cost in their own weighting
            ws.release(0, flo, fhi)
            _, flo, fhi, s1, d = ws.run(0, wtab, delta, q.src, q.dst, keep=True)
            ws.range0 = (flo, fhi)
            q.settled += s1
            searches += 1
        blo, bhi, limit, _ = _corridor(q, wtab, delta, (flo, fhi, d), bound)
        fwd_prune = dict(allow=ws.allow)
    else:
        # plain weights: the backward tree is pruned by the octile distance to the start (a
        # lower bound of the plain forward distance) instead of a plain forward search to the
        # goal, and stops at bound x the start's distance (the plain optimal cost); the bound
        # until then is the plain cost of the optimal route
        ws.release(0, flo, fhi)
        ws.range0 = (0, -1)
        sl = r.step_length
        hstep = np.array([sl[0], sl[2], sl[1]], np.float64) * (1.0 - 1e-12)
        upper = float(_ak.path_cost(r.padded_heights, wtab, r.padded_width, pool[0].path)[-1])
        _, blo, bhi, s2, d = ws.run(1, wtab, delta, q.dst, q.src, factor=bound * (1 + _TIE),
                                    bound=bound * upper * (1 + _TIE), hsrc=q.src, hstep=hstep,
                                    keep=True)
        q.settled += s2
        limit = bound * d * (1 + _TIE)
        fwd_prune = dict(other=ws.tree(1)[0])  # the backward tree is exact where the forward one must be
    allow = ws.allow
    try:
        prog(0.4, "forward tree")
        ws.release(0, *ws.range0)
        ws.range0 = (0, -1)
        _, flo, fhi, s3, _ = ws.run(0, wtab, delta, q.src, -1, bound=limit, keep=True, **fwd_prune)
        ws.range0 = (flo, fhi)
        q.settled += s3
        searches += 2
        df, pf = ws.tree(0)[0], ws.tree(0)[1]
        db, pb = ws.tree(1)[0], ws.tree(1)[1]
        lo, hi = max(flo, blo), min(fhi, bhi)
        first, last, edges, pcost, vcost = _ak.plateaus(df, pf, db, pb, r.padded_width, lo, hi, limit,
                                                        q.src, q.dst)
        order = np.argsort(-pcost, kind="stable")[:max_candidates]
        prog(0.7, f"{first.shape[0]} plateaus")
        evaluated = 1
        seen = {pool[0].key}
        refined = 0
        for rank, i in enumerate(order, start=1):
            b = int(last[i])
            fwd = _rk.trace(pf, r.padded_width, q.src, b)
            back = _rk.trace(pb, r.padded_width, q.dst, b)[::-1]
            c = q.make(np.concatenate([fwd, back[1:]]), rank)
            limit_cost = (sel["max_stretch"] or math.inf) * pool[0].cost * (1 + _TIE)
            if wtab is not r.weights and c.key not in seen and c.cost > limit_cost \
                    and refined < sel["k"] - 1:
                # a plain-weighted via path hugs the walls: pull it to the middle of its
                # corridors by a search of the router's weighting in a band around it (only
                # when the stretch limit would drop it; at most k - 1 of them)
                better, n_settled = _refine(q, c, radius)
                searches += 1
                refined += 1
                q.settled += n_settled
                if better is not None:
                    c = better
            seen.add(c.key)
            pool.append(c)
            evaluated += 1
            if evaluated % 16 == 0 and len(_select(q, pool, **sel)) >= sel["k"]:
                break
    finally:
        ws.release(1, blo, bhi)
        allow[blo:bhi + 1] = 0
    return int(first.shape[0]), evaluated, searches


# ---------------------------------------------------------------------------
# Layers and job
# ---------------------------------------------------------------------------


def alternatives_layer(alts, *, transform, crs):
    """Line features of the selected routes, ranked.

    Columns: rank, length, cost, stretch (cost / optimal cost), len_ratio
    (length / length of #1), sharing (with the
    optimal route), max_share (with any other selected route), local_opt,
    method, distinct, tau, iteration, components and rooms (labels crossed,
    comma-separated in route order), h_sig (the H-signature, comma-separated).
    Field names fit shapefiles.
    """
    rs = alts.routes
    return layer_frame({
        "rank": np.array([a.rank for a in rs], dtype=np.int64),
        "length": [a.route.length for a in rs],
        "cost": [a.route.cost for a in rs],
        "stretch": [a.stretch for a in rs],
        "len_ratio": [a.len_ratio for a in rs],
        "sharing": [a.sharing for a in rs],
        "max_share": [a.max_sharing for a in rs],
        "local_opt": [a.local_opt for a in rs],
        "method": [a.method for a in rs],
        "distinct": [alts.distinct for _ in rs],
        "tau": np.array([alts.tau for _ in rs], dtype=np.int64),
        "iteration": np.array([a.iteration for a in rs], dtype=np.int64),
        "components": [",".join(map(str, a.components)) for a in rs],
        "rooms": [",".join(map(str, a.rooms)) for a in rs],
        "h_sig": [",".join(map(str, a.h_signature)) for a in rs],
    }, [a.route.geometry for a in rs], crs, transform)


@dataclass(frozen=True, eq=False)
class AlternativesResult:
    """Result of :func:`alternatives_job`: plan, router, alternatives and ``layers["alternatives"]``."""

    plan: Floorplan
    router: Router
    alternatives: Alternatives
    layers: dict = field(repr=False)


def alternatives_job(plan, start, goal, *, k=3, weighting="height", blend=0.5,
                     corner_cutting=False, snap_tolerance=None, rooms=None, room_options=None,
                     progress=None, **options):
    """Alternative routes on a plan as the CLI and QGIS run them.

    Parameters
    ----------
    plan : Floorplan
    start, goal : (float, float)
    k : int
    weighting, blend, corner_cutting, snap_tolerance, rooms, room_options
        As for :class:`~indoortopo.routing.Router`.
    progress : callable, optional
    **options
        Passed to :func:`alternatives` (method, distinct, tau, max_stretch, ...).

    Returns
    -------
    AlternativesResult
    """
    router, prog = _job_router(plan, progress, "alternatives", weighting=weighting, blend=blend,
                               corner_cutting=corner_cutting, snap_tolerance=snap_tolerance,
                               rooms=rooms, room_options=room_options)
    prog(0.2, "segmenting rooms and doors")
    router.rooms  # noqa: B018
    alts = alternatives(router, start, goal, k=k, progress=prog.sub(0.4, 0.95), **options)
    layers = {"alternatives": alternatives_layer(alts, transform=plan.transform, crs=plan.crs)}
    prog(1.0, f"{alts.count} routes")
    return AlternativesResult(plan=plan, router=router, alternatives=alts, layers=layers)
