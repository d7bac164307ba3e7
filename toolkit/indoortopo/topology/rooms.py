"""Rooms, doors and the room adjacency graph.

Rooms are kernels expanded over the free space until they meet the
topological borders, the pixels where components split: doors and other
bottlenecks.  A *method* decides which kernels make one room; everything
else (labels, doors, adjacency) is shared by all methods.
"""

import inspect
from dataclasses import dataclass, replace

import numba as nb
import numpy as np

from . import _bands, _doorways, _kernels, _methods, _openings, _scans
from .. import _validate
from ._furniture import assign_furniture, candidates_ahead
from .clean import _pixel_size
from .pyramid import Pyramid, contraction_pyramid
from .tree import ComponentTree, component_tree

__all__ = ["Rooms", "Doors", "METHODS", "segment_rooms", "rooms_from_basins"]


# Doors narrower than this (metres, wall to wall) are marked ``narrow`` in the
# doors layer; on a scan the rooms job reports how many (gaps in scanned walls).
NARROW_DOOR_M = 0.5


@dataclass(frozen=True, eq=False)
class Doors:
    """Doors: topological borders between two rooms, one entry per connected piece.

    Coordinates are continuous pixel coordinates (row, col) with (0, 0) the
    top-left corner of the image, so a pixel's centre is at (r + 0.5, c + 0.5).

    Attributes
    ----------
    room_a, room_b : ndarray of int32, shape (d,)
        The two rooms the door joins, ``room_a < room_b``.
    ends : ndarray of float64, shape (d, 2, 2)
        The door line across the opening, from wall to wall: two (row, col) points.
    center : ndarray of float64, shape (d, 2)
        Mean (row, col) of the door's pixels.
    n_pixels : ndarray of int64, shape (d,)
        Border pixels of the door (both sides of the boundary).
    clearance : ndarray of int32, shape (d,)
        Height at the door's saddle: the layers a path through it survives.
    pixels : ndarray of int64, shape (m, 2)
        (row, col) of every door pixel; ``pixel_door`` gives each one's door.
    pixel_door : ndarray of int64, shape (m,)
    """

    room_a: np.ndarray
    room_b: np.ndarray
    ends: np.ndarray
    center: np.ndarray
    n_pixels: np.ndarray
    clearance: np.ndarray
    pixels: np.ndarray
    pixel_door: np.ndarray

    @property
    def count(self):
        return int(self.room_a.shape[0])

    def length_pixels(self):
        """ndarray of float64, shape (d,): length of each door line in pixel units."""
        return np.hypot(*(self.ends[:, 1] - self.ends[:, 0]).T)

    def narrow(self, pixel_size, *, min_width_m=None):
        """ndarray of bool, shape (d,): doors whose line is narrower than ``min_width_m`` metres.

        ``pixel_size`` is the plan's metres per pixel; ``min_width_m``
        defaults to :data:`NARROW_DOOR_M` (0.5 m).  On a scan such a door is
        mostly a gap in a scanned wall or between clutter, not a door a
        person walks through: the doors layer marks it (field ``narrow``)
        and the rooms job reports the count.
        """
        limit = NARROW_DOOR_M if min_width_m is None else min_width_m
        return self.length_pixels() * float(pixel_size) < limit


@dataclass(frozen=True, eq=False)
class Rooms:
    """A room segmentation.

    Attributes
    ----------
    labels : ndarray of int32, shape (rows, cols)
        Room id 1..n of every free pixel, 0 on blocked pixels (except the
        furniture drawn into a room, ``furniture=True``).
    count : int
        Number of rooms ``n``.
    rep : ndarray of int64, shape (n, 2)
        (row, col) of a representative pixel of each room: the centre of its
        highest kernel, always inside the room.
    area : ndarray of int64, shape (n,)
        Pixels per room (its labelled pixels).
    walkable : ndarray of int64, shape (n,)
        Free pixels per room: ``area`` without the furniture drawn in.  They
        add up to the free pixels of the plan.
    max_height : ndarray of int32, shape (n,)
        Highest height in each room (layers).
    kernel_level : ndarray of int32, shape (n,)
        Top layer index of each room's highest kernel (``max_height - 1``).
    kernels : tuple of ndarray
        Per room, the kernel indices (tree kernels) that form it.
    doors : Doors
    method : str
    unassigned : int
        Free pixels left without a room (label 0): on a scan, the ray
        fragments (see ``segment_rooms(scan=...)``); 0 otherwise.
    notes : str
        How the plan was read as a map kind, e.g. ``"scan, walls 19.8
        degrees off the axes: segmented upright"``; empty for a plan.
    """

    labels: np.ndarray
    count: int
    rep: np.ndarray
    area: np.ndarray
    max_height: np.ndarray
    kernel_level: np.ndarray
    kernels: tuple
    doors: Doors
    method: str
    walkable: np.ndarray
    unassigned: int = 0
    notes: str = ""

    @property
    def adjacency(self):
        """ndarray of int64, shape (d, 3): ``room_a, room_b, door`` for every door."""
        d = self.doors
        return np.stack([d.room_a, d.room_b, np.arange(d.count)], axis=1).astype(np.int64)

    def door_count(self):
        """ndarray of int64, shape (n,): number of doors of each room."""
        d = self.doors
        return np.bincount(np.r_[d.room_a, d.room_b] - 1, minlength=self.count).astype(np.int64)


def _paper(pyramid, tree):
    """The published, parameter-free method: every kernel is a room."""
    return np.arange(tree.n_kernels, dtype=np.int64)


_ANGLES = 12  # door directions tried first (every 15 degrees), then refined to ~1 degree

METHODS = {"paper": _paper, "merge": _methods.merge_kernels}
"""Room methods by name: ``f(pyramid, tree, **options) -> room index (0..) of every kernel``."""


def segment_rooms(pyramid, *, tree=None, method="merge", openings=None, furniture=None, unknown=None,
                  scan=None, **options):
    """Segment the free space into rooms and find the doors between them.

    Parameters
    ----------
    pyramid : Pyramid or array_like of bool, shape (rows, cols)
        A contraction pyramid, or a free-space mask to build one from.
    tree : ComponentTree, optional
        The pyramid's component tree, if already built.
    method : {"merge", "paper"}, default "merge"
        ``"paper"``: every kernel expanded to its basin is a room
        (parameter-free, as published).  ``"merge"``: kernels that are not
        rooms of their own (slanted-wall staircases, corridor widenings,
        pockets beside furniture) join their neighbours, see
        :func:`indoortopo.topology._methods.merge_kernels`.
    openings : bool, optional
        Also cut wide openings between wall ends (open cubicles, rooms open
        along one side, doors as wide as the corridor) so that they become
        doors; needs the method option ``pixel_size``.  Default: on when
        ``pixel_size`` is given.  The plan is
        segmented with the openings narrowed by virtual wall pixels, which
        then join a neighbouring room; door lines are measured on the plan
        itself.  ``Rooms.kernels`` then refer to the tree of the cut plan.
        See :mod:`indoortopo.topology._openings` for the rules.
    furniture : bool, optional
        Draw each room to its walls over the furniture that stands in it or
        against its walls: blocked pieces that are short in every direction
        (at most 2 m along rows, columns and diagonals, at most 3 m across)
        and touch only this room get its label, so ``labels`` is then
        nonzero on those blocked pixels and ``area`` counts them.  Needs the
        method option ``pixel_size``; default: on when it is given, except
        on a scan (``scan``).  See
        :mod:`indoortopo.topology._furniture`.
    unknown : array_like of bool, shape (rows, cols), optional
        Unobserved space of an occupancy grid (``Floorplan.unknown``): it
        makes the plan a scan (see ``scan``) and tells ray fragments from
        rooms.
    scan : bool, optional
        Segment the plan as a robot's scan (see :mod:`indoortopo.topology._scans`):
        turned upright when its walls are off the image axes, the merge
        method's ``persistence`` at 2 layers and ``contact`` at 0.2 unless
        given (clutter leaves ragged borders), and free components of at most
        0.25 m2 that touch unknown space left unassigned (ray fragments; they
        count in ``Rooms.unassigned``).  Doors are found on the plan itself.
        Default: on when ``unknown`` has a pixel.  ``scan=False`` segments a
        scan as a drawing.
    **options
        Options of the method (``"merge"``: ``persistence``, ``saddle_low``,
        ``saddle_high``, ``pocket``, ``contact``, ``pixel_size``,
        ``specks_m2``); ``"paper"`` takes none.

    Returns
    -------
    Rooms

    Notes
    -----
    Each kernel's maximal component is expanded over the free space by
    steepest ascent: a free pixel belongs to the kernel its ascent reaches
    (see :func:`~indoortopo.topology.tree.component_tree`), which is a watershed of the
    height map from the maximal components.  A method maps kernels to rooms;
    basins of kernels in one room are merged.  Doors are the 8-connected
    pieces of the boundary between two rooms; each door's line runs along the
    shortest chord of the free space across the opening (to about one
    degree), from wall end to wall end halfway through the wall, so its
    length is the door's width, and in each doorway the two rooms' border is
    that line (see :mod:`indoortopo.topology._doorways`).

    References
    ----------
    .. [1] L. Vincent and P. Soille, "Watersheds in digital spaces: an
       efficient algorithm based on immersion simulations", IEEE TPAMI 13(6),
       1991. :doi:`10.1109/34.87344`

    Examples
    --------
    >>> import numpy as np
    >>> free = np.zeros((7, 13), dtype=bool)
    >>> free[1:6, 1:6] = free[1:6, 7:12] = True
    >>> free[3, 6] = True
    >>> rooms = segment_rooms(free)
    >>> rooms.count, rooms.doors.count, rooms.adjacency.tolist()
    (2, 1, [[1, 2, 0]])
    """
    if not isinstance(pyramid, Pyramid):
        pyramid = contraction_pyramid(pyramid)
    if tree is not None and (not isinstance(tree, ComponentTree) or tree.basins.shape != pyramid.shape):
        raise TypeError("tree must be the ComponentTree of this pyramid (same shape)")
    allowed = _method_options(method)
    bad = sorted(set(options) - set(allowed))
    if bad:
        raise _validate.ArgumentError(
            f"method {method!r} has no option {', '.join(map(repr, bad))}; "
            f"its options are: {', '.join(allowed) or 'none'}"
        )
    if unknown is not None:
        unknown = np.asarray(unknown)
        if unknown.dtype != np.bool_ or unknown.shape != pyramid.shape:
            raise _validate.ArgumentError(
                f"unknown must be a bool mask of the plan's shape {pyramid.shape}, got "
                f"{unknown.dtype} of shape {unknown.shape}; pass Floorplan.unknown"
            )
    if scan is None:
        scan = unknown is not None and bool(unknown.any())
    openings, furniture = _default_steps(openings, furniture, options.get("pixel_size") is not None, scan)
    size = None
    if openings or furniture:
        what = "openings" if openings else "furniture"
        _check_needs_pixel_size(method, what)
        size = _metres(options, method, what)
    pending = {}
    if scan:
        if size is None and options.get("pixel_size") is not None:
            size = _metres(options, method, "scan")
        r, notes = _segment_scan(pyramid, unknown, method=method, openings=openings,
                                       furniture=furniture, options=options, pixel_size=size)
        r = replace(r, notes=notes)
        tree = None  # the labels are the scan's own array
        own = True
    else:
        def furniture_ahead():  # the candidates need only the plan: searched while the doorways are straightened
            pending["candidates"] = candidates_ahead(pyramid.free, pixel_size=size)

        r, tree, own, _ = _drawing_rooms(pyramid, tree, method, openings, options, size,
                                         _before_straightening=furniture_ahead if furniture else None)
    if furniture:
        own = own or r.labels is not tree.basins  # never write into the caller's tree
        labels, added = assign_furniture(r.labels, pyramid.free, pixel_size=size, count=r.count, in_place=own,
                                         _ahead=pending.get("candidates"))
        if added.any():
            r = replace(r, labels=labels, area=r.area + added)  # walkable stays
    return r


def _drawing_rooms(pyramid, tree, method, openings, options, size, *, _before_straightening=None):
    """Rooms of a plan segmented as a drawing, before the furniture.

    Returns (rooms, tree, own, chords): the pyramid's tree (None when the
    openings segmented a cut plan with its own tree), whether the labels are
    an array of this call's own (not the caller's tree), and the openings'
    chords (see :func:`indoortopo.topology._openings.cut_plan`; none without openings).
    ``_before_straightening()`` is called just before the doorways are
    straightened, which keeps one core busy and leaves the other idle (it
    starts the furniture's candidate search there).
    """
    r, segmented, chords = (_with_openings(pyramid, method, options, size) if openings
                            else (None, pyramid, _openings.NO_CHORDS))
    own = r is not None  # labels of the cut plan's own tree, not shared with the caller
    if r is None:
        if tree is None:  # not before the openings: they segment a cut plan with its own tree
            tree = component_tree(pyramid)
        room_of_kernel = np.asarray(METHODS[method](pyramid, tree, **options), dtype=np.int64)
        r = rooms_from_basins(pyramid, tree, room_of_kernel, method=method)
    own = own or r.labels is not tree.basins  # never write into the caller's tree
    if _before_straightening is not None:
        _before_straightening()
    # not in place: the straightening relabels a copy, and returns it unless asked to write it back
    r = _straighten_doorways(r, pyramid.free, segmented._padded, in_place=False)
    if own and not r.labels.flags.c_contiguous:  # the cut plan's basins, unchanged: the one layout of the kernels
        r = replace(r, labels=np.ascontiguousarray(r.labels))
    return r, tree, own, chords


def _straighten_doorways(r, free, heights, *, in_place):
    """``r`` with the rooms' border in every doorway along the door line (see :mod:`indoortopo.topology._doorways`)."""
    labels, gain, doors = _doorways.straighten(r.labels, free, heights, r.doors, r.count, in_place=in_place)
    if doors is r.doors:
        return r
    return replace(r, labels=labels, area=r.area + gain, walkable=r.walkable + gain, doors=doors)


def _default_steps(openings, furniture, scaled, scan=False):
    """``openings`` and ``furniture`` as booleans: None (the default) means on when the scale is known.

    On a scan furniture is off by default: its blocked clutter is what the
    sensor saw, and its rooms stay on the observed free space.
    """
    furniture_default = scaled and not scan
    return (scaled if openings is None else bool(openings)), (furniture_default if furniture is None
                                                             else bool(furniture))


def _method_options(method):
    """Names of the options of a room method (after ``pyramid, tree``)."""
    _validate.choice(method, tuple(METHODS), "method")
    return [p for p in list(inspect.signature(METHODS[method]).parameters)[2:] if not p.startswith("_")]


def _check_needs_pixel_size(method, what="openings"):
    """Raise ArgumentError unless ``method`` has the ``pixel_size`` option that ``what`` needs."""
    if "pixel_size" not in _method_options(method):
        able = [m for m in METHODS if "pixel_size" in _method_options(m)]
        raise _validate.ArgumentError(
            f"{what} works with the {' or '.join(able)} method, not {method!r}: "
            "it needs a method with the pixel_size option"
        )


def _metres(options, method, what):
    """The validated ``pixel_size`` method option that ``openings`` and ``furniture`` need."""

    if options.get("pixel_size") is None:
        raise _validate.ArgumentError(
            f"{what}=True needs the pixel size in metres: pass pixel_size= (method {method!r}), "
            "e.g. Floorplan.metres_per_pixel or the resolution of the scan"
        )
    return _pixel_size(options["pixel_size"])


def _with_openings(pyramid, method, options, pixel_size):
    """Rooms of the plan segmented with its wide openings cut (see :func:`segment_rooms`), the cut plan, the chords.

    ``(None, pyramid, chords)`` when there are no openings.
    """

    cut, chords, blocked = _openings.cut_plan(pyramid.free, pixel_size=pixel_size)
    if chords.shape[0] == 0:
        return None, pyramid, chords
    rr, cc = _openings.virtual_walls(chords)
    mask = pyramid._mask.copy()  # the cut plan padded: a flat copy of the plan's, not a second padding
    mask[rr + 1, cc + 1] = 0
    pyr = Pyramid(free=cut, _mask=mask)
    tree = component_tree(pyr)
    if METHODS[method] is _methods.merge_kernels:  # the specks of the cut plan, from the plan's components
        options = dict(options, _specks=_methods.cut_specks(blocked, rr, cc, **options))
    room_of_kernel = np.asarray(METHODS[method](pyr, tree, **options), dtype=np.int64)
    r = rooms_from_basins(pyr, tree, room_of_kernel, method=method, door_mask=pyramid._mask)
    # the cut tree's own array, not shared with the caller, filled in place: when the rooms are
    # the basins, through the padded basins (the pixels are the same, the ring is blocked and
    # unlabelled), which spares a copy of the raster; the straightening copies them anyway
    labels = r.labels
    if labels is tree.basins:
        _openings.fill_from_neighbours(tree._padded_basins, pyramid._mask.view(np.bool_), rr + 1, cc + 1)
    else:
        _openings.fill_from_neighbours(labels, pyramid.free, rr, cc)
    area = r.area + np.bincount(labels[rr, cc], minlength=r.count + 1)[1:r.count + 1]
    area = area.astype(np.int64)
    return replace(r, labels=labels, area=area, walkable=area), pyr, chords


def rooms_from_basins(pyramid, tree, room_of_kernel, *, method="custom", door_mask=None):
    """Build :class:`Rooms` from an assignment of kernels to rooms.

    Parameters
    ----------
    pyramid : Pyramid
    tree : ComponentTree
    room_of_kernel : array_like of int, shape (k,)
        Room index (0-based, any integers; they are renumbered by first kernel)
        of every kernel.
    method : str
        Name recorded in the result.
    door_mask : ndarray of uint8, shape (rows + 2, cols + 2), optional
        Padded free mask on which door lines are measured (default: the
        pyramid's own).
    """
    room_of_kernel = np.asarray(room_of_kernel)
    if room_of_kernel.shape != (tree.n_kernels,):
        raise _validate.ArgumentError(
            f"room_of_kernel must have one entry per kernel, shape ({tree.n_kernels},), "
            f"got {room_of_kernel.shape}"
        )
    _, first, inverse = np.unique(room_of_kernel, return_index=True, return_inverse=True)
    rank = np.empty(first.size, dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(first.size)
    room = rank[inverse.ravel()] + 1  # 1-based room of each kernel
    n = int(first.size)
    lut = np.zeros(tree.n_kernels + 1, dtype=np.int32)
    lut[1:] = room
    if n == tree.n_kernels and (room == np.arange(1, n + 1)).all():
        labels = tree.basins  # one room per kernel: the basins are the rooms
    else:
        labels = _kernels.relabel(tree.basins, lut)
    kh = tree.peak[tree.kernels]
    # per room: the highest kernel gives the representative point and height
    order = np.lexsort((-kh, room))
    head = order[np.r_[True, room[order][1:] != room[order][:-1]]]
    rep = tree.rep[tree.kernels[head]]
    max_height = kh[head].astype(np.int32)
    area = np.bincount(room - 1, weights=tree.basin_area, minlength=n).astype(np.int64)
    order = np.argsort(room, kind="stable")
    bounds = np.r_[0, np.cumsum(np.bincount(room)[1:])].tolist()
    members = [order[a:b] for a, b in zip(bounds[:-1], bounds[1:])]
    doors = _doors(tree, lut, n, pyramid._mask if door_mask is None else door_mask, pyramid._padded)
    return Rooms(labels=labels, count=n, rep=rep, area=area, max_height=max_height,
                 kernel_level=max_height - 1, kernels=tuple(members), doors=doors, method=method,
                 walkable=area)


def _ridge_boxes(rows, cols, bounds, clearance, padded_shape):
    """Per door, the box of its pixels (``rows, cols`` grouped from ``bounds``) grown by 2, clipped.

    A box larger than 64 squares of the door's clearance (a border that
    wanders) is left empty (``row1 < row0``): its saddle is searched alone.
    """
    box = np.stack([np.minimum.reduceat(rows, bounds) - 2, np.minimum.reduceat(cols, bounds) - 2,
                    np.maximum.reduceat(rows, bounds) + 2, np.maximum.reduceat(cols, bounds) + 2], axis=1)
    box[:, :2] = np.maximum(box[:, :2], 0)
    box[:, 2] = np.minimum(box[:, 2], padded_shape[0] - 3)
    box[:, 3] = np.minimum(box[:, 3], padded_shape[1] - 3)
    area = (box[:, 2] - box[:, 0] + 1) * (box[:, 3] - box[:, 1] + 1)
    big = area > np.maximum(1024, 64 * (clearance.astype(np.int64) + 1) ** 2)
    box[big, 2] = box[big, 0] - 1
    return box.astype(np.int64)


def _doors(tree, lut, n, fp, hp):
    a, b, lvl, p, q, width = tree._pairs
    ra = lut[a].astype(np.int64)
    rb = lut[b].astype(np.int64)
    keep = ra != rb
    ra, rb, lvl, p, q = ra[keep], rb[keep], lvl[keep], p[keep], q[keep]
    swap = ra > rb
    ra, rb = np.where(swap, rb, ra), np.where(swap, ra, rb)
    key = np.r_[ra, ra] * (n + 1) + np.r_[rb, rb]
    pix = np.r_[p, q]
    lv = np.r_[lvl, lvl]
    if key.size == 0:
        z = np.empty(0, dtype=np.int64)
        return Doors(room_a=z.astype(np.int32), room_b=z.astype(np.int32),
                     ends=np.empty((0, 2, 2)), center=np.empty((0, 2)), n_pixels=z,
                     clearance=z.astype(np.int32), pixels=np.empty((0, 2), np.int64), pixel_door=z)
    if (n + 1) ** 2 * fp.size < 2 ** 62:  # one integer sort key: much faster than lexsort
        order = np.argsort(key * fp.size + pix)
    else:
        order = np.lexsort((pix, key))
    key, pix, lv = key[order], pix[order], lv[order]
    starts = np.flatnonzero(np.r_[True, (key[1:] != key[:-1]) | (pix[1:] != pix[:-1])])
    lv = np.maximum.reduceat(lv, starts)
    key, pix = key[starts], pix[starts]
    piece = _kernels.group_pixels(key, pix, width)
    nd = int(piece.max()) + 1
    rows = (pix // width - 1).astype(np.int64)
    cols = (pix % width - 1).astype(np.int64)
    cnt = np.bincount(piece, minlength=nd).astype(np.int64)
    by_piece = np.argsort(piece, kind="stable")
    bounds = np.r_[0, np.cumsum(cnt)[:-1]]
    clearance = np.maximum.reduceat(lv[by_piece], bounds).astype(np.int32)
    center = np.stack([np.bincount(piece, rows, nd) / cnt, np.bincount(piece, cols, nd) / cnt], 1) + 0.5
    # The door line is the shortest chord of free space across the opening,
    # through the door's saddle (its pixels of the highest pass height) or
    # a ridge of the heights around its pixels: wall to wall.
    cand = lv == clearance[piece]
    cand = np.flatnonzero(cand)
    cand = cand[np.argsort(piece[cand], kind="stable")]
    cstart = np.r_[0, np.cumsum(np.bincount(piece[cand], minlength=nd))]
    ends = np.zeros((nd, 2, 2))
    _bands.run(_doorways.door_lines, nd, fp, hp, rows[cand] + 0.5, cols[cand] + 0.5, cstart,
               _ridge_boxes(rows[by_piece], cols[by_piece], bounds, clearance, fp.shape), _ANGLES, ends)
    pkey = key[by_piece][bounds]
    return Doors(
        room_a=(pkey // (n + 1)).astype(np.int32), room_b=(pkey % (n + 1)).astype(np.int32),
        ends=ends, center=center, n_pixels=cnt, clearance=clearance,
        pixels=np.stack([rows, cols], axis=1), pixel_door=piece,
    )


def doors_from_pairs(pairs, lut, n, pyramid):
    """The doors between rooms, from the border pixel pairs of their labels.

    The public form of what :func:`segment_rooms` does with the component
    tree's border pairs, for rooms made from a label array
    (:func:`indoortopo.routing.room_input.rooms_from_labels`).

    Parameters
    ----------
    pairs : tuple
        ``(a, b, level, p, q, width)``: per 8-neighbour border pair the two
        labels, its pass height, the flat indices of its two pixels in the
        padded grid, and the padded grid's width, as :class:`ComponentTree`
        records them.
    lut : ndarray of int32
        Label -> room id (0 for none).
    n : int
        Number of rooms.
    pyramid : Pyramid
        The plan's pyramid (its free and height grids).

    Returns
    -------
    Doors
    """
    from types import SimpleNamespace
    return _doors(SimpleNamespace(_pairs=pairs), lut, n, pyramid._mask, pyramid._padded)


def _scan_options(method, options, pixel_size=None):
    """The method options of a scan: the merge method gets :data:`_scans.PERSISTENCE` and :data:`_scans.CONTACT` unless set.

    With ``pixel_size`` (metres) the persistence is :data:`_scans.PERSISTENCE_M` in layers.
    """
    if METHODS.get(method) is _methods.merge_kernels:
        layers = _scans.PERSISTENCE
        if pixel_size is not None and _scans.PERSISTENCE_M is not None:
            layers = max(1, int(round(_scans.PERSISTENCE_M / pixel_size)))
        return {"persistence": layers, "contact": _scans.CONTACT, **options}
    return dict(options)


#: Pixels of blocked margin kept below and right of the known pixels of a scan's (turned) plan (see :func:`_scan_window`).
_SCAN_MARGIN = 16


def _scan_window(known):
    """The plan of a scan (turned, or its walls closed) up to :data:`_SCAN_MARGIN` pixels past its last ``known`` row and column (slices).

    Past them the plan is blocked, and the steps on it (heights, component
    tree, openings, door lines, dotted walls) see the image edge as blocked
    too, so the plan cut there gives the same rooms as the whole canvas (a
    turned plan's canvas has empty corners, and scans hold wide margins of
    unknown space).  The first rows and columns stay: the door lines are
    measured in float pixel coordinates, which a shift of the origin would
    round differently.
    """
    rows = np.flatnonzero(known.any(axis=1))
    if not rows.size:
        return np.s_[:, :]
    cols = np.flatnonzero(known.any(axis=0))
    return np.s_[:rows[-1] + 1 + _SCAN_MARGIN, :cols[-1] + 1 + _SCAN_MARGIN]


def _on_canvas(a, shape, win):
    """``a`` (the window ``win`` of a plan of ``shape``) on the whole plan, zero outside: a new int32 or bool array."""
    out = np.zeros(shape, dtype=np.bool_ if a.dtype == np.bool_ else np.int32)
    out[win] = a
    return out


def _segment_scan(pyramid, unknown, *, method, openings, furniture, options, pixel_size):
    """Rooms of a scan (see the notes of :mod:`indoortopo.topology._scans`); ``segment_rooms`` has validated the arguments.

    Returns
    -------
    rooms : Rooms
    note : str
        What was done, for the progress output.
    """
    free = pyramid.free
    angle, agreement = _scans.wall_angle(free)
    upright = abs(angle) >= _scans.MIN_SKEW_DEG and agreement >= _scans.MIN_AGREEMENT
    opts = _scan_options(method, options, pixel_size)
    closed = None
    occ2 = None
    if _scans.WALL_GAP_M is not None and pixel_size is not None:
        occupied = ~free if unknown is None else ~free & ~unknown
        if upright:  # free and occupied turned together (codes 1 and 2); the canvas outside the plan is no wall
            code2 = _scans.turn(free.view(np.uint8) | (occupied.view(np.uint8) << 1), angle)
            free2, occ2 = code2 == 1, code2 == 2
        else:
            free2, occ2 = free, occupied
    else:
        free2 = _scans.turn(free, angle) if upright else free
    # the turned (or wall-closed) plan is segmented in the box of its known pixels (see _scan_window)
    win = _scan_window(free2 if occ2 is None else free2 | occ2)
    if occ2 is not None:
        f2, o2 = free2[win], occ2[win]
        closed = _scans.wall_gaps(f2, o2, pixel_size, _scans.WALL_GAP_M)
        if _scans.LONG_WALL_GAP_M is not None:
            closed |= _scans.wall_gaps(f2, o2, pixel_size, _scans.LONG_WALL_GAP_M, _scans.LONG_WALL_RUN_M, _scans.LONG_WALL_FILL)
        if not closed.any():
            closed = None
    if closed is not None:
        plan2 = contraction_pyramid(free2[win] & ~closed)
    elif upright:
        plan2 = contraction_pyramid(free2[win])
    else:
        plan2, win = pyramid, np.s_[:, :]
    r2, _, _, chords = _drawing_rooms(plan2, None, method, openings, opts, pixel_size)
    if upright:
        labels = _scans.sample_back(_on_canvas(r2.labels, free2.shape, win), free, angle)
    else:
        labels = _on_canvas(r2.labels, free2.shape, win)
    if upright or closed is not None:
        rr, cc = np.nonzero(free & (labels == 0))
        if rr.size:
            _openings.fill_from_neighbours(labels, free, rr.astype(np.int64), cc.astype(np.int64))
    dropped = 0
    if pixel_size is not None:
        limit = int(_scans.FRAGMENT_M2 / pixel_size ** 2)
        if unknown is not None:
            wide = 0 if _scans.UNWALLED_M2 is None else int(_scans.UNWALLED_M2 / pixel_size ** 2)
            frag = _scans.fragments(free, unknown, limit, wide, _scans.UNWALLED_SHARE)  # ray and unwalled ones
            dropped = int(np.count_nonzero(frag))
            labels[frag] = 0
    # one pass of boundary pairs, before the small pieces merge: the merge
    # works on its table and the doors take the pairs whose rooms still differ
    pairs = _scans.label_pairs(labels, pyramid._padded)
    area0 = np.bincount(labels.ravel(), minlength=r2.count + 1)
    if pixel_size is not None:
        merged = _scans.absorb_small(area0, pairs[0], pairs[1], int(_scans.ABSORB_M2 / pixel_size ** 2))
    else:
        merged = np.arange(area0.size, dtype=np.int64)
    if _scans.OUTLINE_SHARE is not None:
        per = _scans.outline_perimeter(merged.astype(np.int32)[labels], free, int(merged.max()))
        cuts = _scans.chord_mask(chords, plan2.shape) if chords.shape[0] else None
        walls = closed
        if upright and (cuts is not None or walls is not None):  # both sampled back at once: bits 1 and 2
            code = np.zeros(plan2.shape, dtype=np.int32)
            if cuts is not None:
                code |= cuts
            if walls is not None:
                code |= walls.astype(np.int32) << 1
            code = _scans.sample_back(_on_canvas(code, free2.shape, win), free, angle)
            cuts = None if cuts is None else (code & 1) > 0
            walls = None if walls is None else (code & 2) > 0
        else:
            cuts = None if cuts is None else _on_canvas(cuts, free2.shape, win)
            walls = None if walls is None else _on_canvas(walls, free2.shape, win)
        merged = _scans.merge_outlines(merged, pairs, per, _scans.OUTLINE_SHARE, cuts, walls, _scans.OUTLINE_OPEN)
    unassigned = int(np.count_nonzero(free & (labels == 0)))
    # renumber 1..n in the order of the turned plan's rooms, keeping their kernels
    present = np.bincount(merged, weights=area0, minlength=r2.count + 1)[1:] > 0
    old = np.flatnonzero(present) + 1
    lut = np.zeros(r2.count + 1, dtype=np.int32)
    lut[old] = np.arange(1, old.size + 1, dtype=np.int32)
    lut = lut[merged]
    labels = lut[labels]
    n = int(old.size)
    kernels = tuple(r2.kernels[k - 1] for k in old)
    area, top, at = _scans._room_stats(labels, pyramid.height, n, nb.get_num_threads())
    area = area[1:]
    max_height = top[1:].astype(np.int32)
    rep = np.stack([at[1:] // labels.shape[1], at[1:] % labels.shape[1]], axis=1).astype(np.int64)
    doors = doors_from_pairs(pairs, lut, n, pyramid)
    result = Rooms(labels=labels, count=n, rep=rep, area=area, max_height=max_height,
                          kernel_level=max_height - 1, kernels=kernels, doors=doors, method=method,
                          walkable=area, unassigned=unassigned)
    note = "scan"
    if upright:
        note += f", walls {angle:.1f} degrees off the axes: segmented upright"
    if dropped:
        note += f", {dropped} px of ray fragments left unassigned"
    return result, note
