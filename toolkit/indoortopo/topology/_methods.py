"""Room methods that group kernels into rooms (behind :data:`indoortopo.topology.rooms.METHODS`).

Every method is ``f(pyramid, tree, **options) -> room index of every kernel``;
:func:`indoortopo.topology.rooms.rooms_from_basins` turns that into rooms and doors.
The paper's method makes every kernel a room.  On real plans many kernels are
not rooms: the chessboard height of a slanted room has a staircase of
one-layer ridges, a corridor has a kernel at every widening, and furniture
(chairs, pillars, tables) cuts a room into pockets.  :func:`merge_kernels`
merges such kernels into their neighbours; every threshold is a ratio of
heights (half-widths) of the plan, so the result does not depend on the
pixel size.
"""

import heapq

import numpy as np

from . import clean
from ..errors import ArgumentError
from .pyramid import contraction_pyramid
from .tree import component_tree

__all__ = []

# Defaults of merge_kernels, measured on the IPA room-segmentation maps
# (benchmarks/segmentation.py); the same for every plan.
PERSISTENCE = 1
SADDLE_LOW = 0.82
SADDLE_HIGH = 0.7
POCKET = 0.17
SPECKS_M2 = 0.25


def _ratio(value, name, *, allow_none=True, upper=None):
    if value is None and allow_none:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ArgumentError(f"{name} must be a number >= 0 (a ratio of heights) or None, got {value!r}")
    value = float(value)
    if not value >= 0 or (upper is not None and value > upper):
        rng = f"in [0, {upper:g}]" if upper is not None else ">= 0"
        raise ArgumentError(f"{name} must be {rng}, got {value!r}")
    return value


def _layers(value, name):
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ArgumentError(f"{name} must be an integer number of layers >= 0, got {value!r}")
    return int(value)


def _edges(tree, k):
    """Touching kernel pairs (0-based) and their pass heights (layers)."""
    e = tree.edges
    return e[:, 0] - 1, e[:, 1] - 1, e[:, 2]


def _contacts(tree, k):
    """Per touching pair: boundary length (pixels, mean of both sides); per kernel: perimeter."""
    a, b, _, p, q, _ = tree._pairs
    a = a.astype(np.int64) - 1
    b = b.astype(np.int64) - 1
    pair = a * k + b
    side_pair = np.r_[pair, pair]
    side_pix = np.r_[p, q]
    o = np.lexsort((side_pix, side_pair))
    sp, sx = side_pair[o], side_pix[o]
    keep = np.r_[True, (sp[1:] != sp[:-1]) | (sx[1:] != sx[:-1])] if sp.size else np.zeros(0, bool)
    pairs, count = np.unique(sp[keep], return_counts=True)
    lab, pix = np.r_[a, b], np.r_[p, q]
    o = np.lexsort((pix, lab))
    lab, pix = lab[o], pix[o]
    keep = np.r_[True, (lab[1:] != lab[:-1]) | (pix[1:] != pix[:-1])] if lab.size else np.zeros(0, bool)
    inner = np.bincount(lab[keep], minlength=k)
    return pairs, count / 2.0, inner


def group_kernels(pyramid, tree, *, persistence=PERSISTENCE, saddle_low=SADDLE_LOW,
                  saddle_high=SADDLE_HIGH, pocket=POCKET, contact=None):
    """Greedy region merging of the kernels' basins (see :func:`merge_kernels`)."""
    k = tree.n_kernels
    if k == 0:
        return np.zeros(0, dtype=np.int64)
    peak = tree.peak[tree.kernels].astype(np.int64)
    ea, eb, passes = _edges(tree, k)
    adj = [dict() for _ in range(k)]  # region -> {neighbour: [pass, contact]}
    for x, y, ps in zip(ea.tolist(), eb.tolist(), passes.tolist()):
        adj[x][y] = adj[y][x] = [ps, 0.0]
    perim = None
    if contact is not None:
        pairs, length, inner = _contacts(tree, k)
        wall = np.bincount(tree.basins[pyramid.height == 1].astype(np.int64) - 1, minlength=k)
        perim = (wall + inner).astype(np.float64)
        for key, c in zip(pairs.tolist(), length.tolist()):
            x, y = divmod(key, k)
            adj[x][y][1] = c
    peak = peak.tolist()

    def score(x, y):
        ps, c = adj[x][y]
        lo, hi = min(peak[x], peak[y]), max(peak[x], peak[y])
        best = None
        if lo - ps <= persistence:
            best = 4.0 - (lo - ps) / max(lo, 1)
        if pocket is not None and lo <= pocket * hi:
            best = max(best or 0.0, 3.0 - lo / hi)
        if saddle_low is not None and ps >= saddle_low * lo and ps >= (saddle_high or 0.0) * hi:
            best = max(best or 0.0, 1.0 + ps / hi)
        if contact is not None:
            share = c / max(min(perim[x], perim[y]), 1.0)
            if share >= contact:
                best = max(best or 0.0, share)
        return best

    parent = list(range(k))
    version = [0] * k
    heap = []
    for x in range(k):
        for y in adj[x]:
            if x < y:
                s = score(x, y)
                if s is not None:
                    heap.append((-s, x, y, 0, 0))
    heapq.heapify(heap)
    while heap:
        _, x, y, vx, vy = heapq.heappop(heap)
        if parent[x] != x or parent[y] != y or version[x] != vx or version[y] != vy:
            continue
        if len(adj[x]) < len(adj[y]):
            x, y = y, x
        shared = adj[x].pop(y)[1]
        del adj[y][x]
        for z, (ps, c) in adj[y].items():
            del adj[z][y]
            e = adj[x].get(z)
            if e is None:
                adj[x][z] = adj[z][x] = [ps, c]
            else:
                e[0] = max(e[0], ps)
                e[1] += c
        adj[y] = {}
        parent[y] = x
        peak[x] = max(peak[x], peak[y])
        if perim is not None:
            perim[x] = perim[x] + perim[y] - 2.0 * shared
        version[x] += 1
        for z in adj[x]:
            s = score(x, z)
            if s is not None:
                heapq.heappush(heap, (-s, x, z, version[x], version[z]))
    root = np.asarray(parent, dtype=np.int64)
    while True:
        up = root[root]
        if (up == root).all():
            return root
        root = up


def merge_kernels(pyramid, tree, *, persistence=PERSISTENCE, saddle_low=SADDLE_LOW,
                  saddle_high=SADDLE_HIGH, pocket=POCKET, contact=None, pixel_size=None,
                  specks_m2=SPECKS_M2, _specks=None):
    """Rooms as groups of kernels: merge kernels that are not rooms of their own.

    Parameters
    ----------
    pyramid : Pyramid
    tree : ComponentTree
        The pyramid's component tree.
    persistence : int, default 1
        Merge two touching regions when the lower peak is at most this many
        layers above the pass between them.  One layer is the staircase of the
        chessboard distance along slanted walls (a discretisation step, the
        same at every pixel size); 0 turns the rule off.
    saddle_low, saddle_high : float or None, default 0.82 and 0.7
        Merge when the pass height is at least ``saddle_low`` times the lower
        and ``saddle_high`` times the higher of the two peaks: the opening is
        nearly as wide as both regions, as between two halves of a corridor
        or of an L-shaped room.  A door is much narrower than the rooms it
        joins.  ``None`` turns the rule off.
    pocket : float or None, default 0.17
        Merge a region whose peak (half-width) is at most ``pocket`` times
        its neighbour's: alcoves, the gaps beside furniture and the tails of
        corridors are too narrow to be rooms next to the room they open
        into.  ``None`` turns the rule off.
    contact : float or None, default None
        Also merge when the shared boundary is at least this share of the
        smaller region's perimeter (0.15-0.3 merges clutter-cut pieces of one
        room; off by default as the rules above do better on the benchmark).
    pixel_size : float or None, default None
        Side of a pixel in metres; needed for ``specks_m2``.  Without it
        specks are not filled.
    specks_m2 : float or None, default 0.25
        Before grouping, treat blocked specks as free: blocked components of
        at most this many square metres that do not touch the image edge
        (chairs, pillars, sensor speckle; see
        :func:`indoortopo.topology.clean.remove_specks`).  The room labels stay on the
        plan's free pixels.  ``None`` or 0 turns it off.
    _specks : ndarray of bool, shape (rows, cols), optional
        Those specks, when the caller has them already (see
        :func:`cut_specks`); private.

    Returns
    -------
    ndarray of int64, shape (k,)
        Room index of every kernel (not consecutive).

    Notes
    -----
    Regions start as the kernels' basins.  Every touching pair that meets a
    rule is put in a priority queue (persistence first, then pockets, then
    saddles, strongest first); the best pair is merged, the merged region
    takes the higher peak, the higher pass to each neighbour and the summed
    boundary, and its pairs are scored again, until no pair meets a rule.
    The passes come from ``tree.edges``, so the cost is O(e log e) for e
    touching pairs, besides the specks, which cost a linear scan of the
    blocked pixels and, when there are specks, a second pyramid and tree of
    the plan with the specks filled.  Each kernel then joins the room of the
    filled plan at its representative pixel (inside the kernel).
    """
    persistence = _layers(persistence, "persistence")
    saddle_low = _ratio(saddle_low, "saddle_low", upper=1.0)
    saddle_high = _ratio(saddle_high, "saddle_high", upper=1.0)
    pocket = _ratio(pocket, "pocket", upper=1.0)
    contact = _ratio(contact, "contact", upper=1.0)
    specks = None
    if pixel_size is not None and specks_m2:
        specks = _specks if _specks is not None else clean._blocked_specks(
            pyramid.free, pixel_size=pixel_size, max_area_m2=specks_m2)
    opts = dict(persistence=persistence, saddle_low=saddle_low, saddle_high=saddle_high,
                pocket=pocket, contact=contact)
    if specks is not None and specks.any():
        pyr2 = contraction_pyramid(pyramid.free | specks)
        tree2 = component_tree(pyr2)
        return _transfer(tree, tree2, group_kernels(pyr2, tree2, **opts))
    return group_kernels(pyramid, tree, **opts)


def _transfer(tree, tree2, room2):
    """Room of every kernel of ``tree``: the room of ``tree2`` at the kernel's representative pixel."""
    rep = tree.rep[tree.kernels]
    lut = np.zeros(tree2.n_kernels + 1, dtype=np.int64)
    lut[1:] = room2 + 1
    return lut[tree2.basins[rep[:, 0], rep[:, 1]]] - 1


def cut_specks(blocked, rr, cc, *, pixel_size=None, specks_m2=SPECKS_M2, **_):
    """The blocked specks :func:`merge_kernels` fills on a plan cut by virtual walls, from the plan's.

    Parameters
    ----------
    blocked : indoortopo.topology._runs.Components
        The blocked components of the plan before the cut.
    rr, cc : ndarray of int64, shape (m,)
        The virtual wall pixels: free in the plan, blocked in the cut plan.
    pixel_size, specks_m2
        As for :func:`merge_kernels` (other options are ignored).

    Returns
    -------
    ndarray of bool, shape (rows, cols), or None
        None when specks are not filled (no ``pixel_size`` or no ``specks_m2``);
        an empty array, shape (0, 0), when the plan has none (no raster to paint and scan).

    Notes
    -----
    Each piece of virtual wall touches the wall at an end of its chord (see
    :mod:`indoortopo.topology._openings`), so in the cut plan it belongs to a wall, and
    a speck of the plan that it touches joins that wall.  Every other
    component is the same in both plans.  So the specks of the cut plan are
    those of the plan less the ones next to a virtual wall pixel, and the
    blocked pixels need not be searched again.
    """
    if pixel_size is None or not specks_m2:
        return None
    limit = clean._limit(clean._speck_pixels(pixel_size, specks_m2), blocked.shape)
    exclude = blocked.touching(rr, cc)
    if not blocked.any_small(limit, keep_edge=True, exclude=exclude):
        return np.zeros((0, 0), dtype=bool)
    return blocked.small(limit, keep_edge=True, exclude=exclude)
