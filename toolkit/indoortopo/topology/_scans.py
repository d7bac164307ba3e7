"""Rooms of occupancy grids made by a robot (SLAM scans), behind ``segment_rooms(scan=True)``.

A scan differs from a drawing in three ways that matter to the pyramid:

* its walls are rarely along the image axes (the robot starts at any
  heading), and the chessboard distance, the openings' row and column
  chords and the furniture's runs are all axis-bound: a wall 20 degrees off
  the axes becomes a staircase of one-layer ridges and many kernels;
* clutter (furniture legs, people, glass, sensor noise) leaves a ragged
  border, so pass heights between two pieces of one room lie a layer or two
  under their peaks, more than the one-layer staircase of a drawing;
* laser rays fan out into unknown space through doors and gaps, and leave
  isolated slivers of free pixels.

So on a scan the room step (``rooms._segment_scan``, which calls the steps here)

1. finds the dominant wall direction (the angle, modulo 90 degrees, of the
   gradient of the free mask at the pixels on both sides of its border, averaged as
   ``exp(4 i theta)`` weighted by the gradient's length) and, when it is at
   least :data:`MIN_SKEW_DEG` off the axes and the walls agree on it
   (:data:`MIN_AGREEMENT`), segments the plan turned upright (nearest
   neighbour, the canvas grown to hold it) and samples the labels back;
   free pixels the turned grid missed take a labelled neighbour's room;
2. closes the gaps of *dotted walls* for the pyramid: a scanned wall is
   often a row of occupied dots (glass, clutter in front of it, sparse
   hits), and a room behind it leaks into its neighbour through the gaps.
   Occupied pixels along a row or column of the upright plan (within a
   pixel either side) with gaps of at most :data:`WALL_GAP_M` (narrower
   than a door a person walks through) that cover at least
   :data:`WALL_FILL` of a run of at least :data:`WALL_RUN_M` are one wall,
   and its gaps are blocked in the plan the pyramid is built on.  The
   labels are then spread back over those pixels, and doors are found on
   the plan itself, so the gaps stay passable in the room graph.  A second
   pass does the same for *long walls*: gaps up to a door's width
   (:data:`LONG_WALL_GAP_M`) in runs of at least :data:`LONG_WALL_RUN_M`
   that are mostly wall (:data:`LONG_WALL_FILL`), so an office whose
   scanned wall along the corridor is dotted keeps its door shut for the
   pyramid and does not flow into the corridor;
3. segments with the merge method's ``persistence`` at
   :data:`PERSISTENCE_M` (in layers of the pixel size; :data:`PERSISTENCE`
   layers without one) and its ``contact`` rule at :data:`CONTACT`
   (two pieces whose shared border is at least that share of the smaller
   one's perimeter are one room), unless the caller sets them;
4. drops *ray fragments*: free components of at most :data:`FRAGMENT_M2`
   that touch unknown space, and *unwalled fragments*: free components of at
   most :data:`UNWALLED_M2` whose border is mostly unknown
   (:func:`unwalled_fragments`); gives every room of at most
   :data:`ABSORB_M2` to the neighbour it shares the longest border with (pieces cut off
   by clutter or by the turned grid).  The fragments are left unlabelled and counted in
   ``Rooms.unassigned``.  Rays that hang off a room are merged into the room
   they come from by the merge rules (a ray is a pocket of height 1 next to
   the room's peak).
5. joins the pieces of one room (:func:`merge_outlines`): two rooms that
   share at least :data:`OUTLINE_SHARE` of the smaller one's outline (its
   border with the clutter inside it filled in, :func:`outline_perimeter`)
   are one room, when :data:`OUTLINE_OPEN` of that outline is off the wall
   gaps of step 2 and the border does not cross the openings' chords.

Doors are then found on the plan itself, from the boundaries of the labels,
with the same door lines as every other method.
"""

import math

import numba as nb
import numpy as np

from . import _kernels

__all__ = []

_jit = nb.njit(cache=True, nogil=True)
_pjit = nb.njit(cache=True, nogil=True, parallel=True)

#: Turn the plan upright when its walls are at least this many degrees off the image axes (a smaller skew
#: costs the pyramid little, and the resampling more) ...
MIN_SKEW_DEG = 5.0
#: ... and their directions agree (|mean of exp(4 i theta)|, 1 = all walls along two perpendicular directions;
#: about 0 for a plan without a dominant direction).  Rays fanning into unknown space border the free space in
#: every direction and dilute it: scans whose walls all share one direction measure 0.13-0.34 (rose2-dev, wild),
#: two of them (ubremen_map10 and map16, 0.149) were left skewed at 0.15.
MIN_AGREEMENT = 0.1
#: Merge rules on a scan (see :func:`indoortopo.topology._methods.merge_kernels`).
PERSISTENCE = 2
CONTACT = 0.15
#: With the pixel size known, the persistence is this many metres (rounded to layers, at least one): clutter
#: along a wall leaves passes up to about 0.15 m under the peaks of the pieces it cuts.
PERSISTENCE_M = 0.15
#: Free components of at most this area (m2, the blocked specks' size of the merge method) that touch
#: unknown space are ray fragments, not rooms.
FRAGMENT_M2 = 0.25
#: Rooms of at most this area (m2) that touch another room join it: pieces cut off by clutter, by the turned grid
#: or in a doorway between two chords.  1 m2 is less than the smallest room a plan draws (a WC cubicle, about
#: 0.9 x 1.2 m); rose2-dev's unmatched pieces are 0.5-0.8 m2 (was 0.5: Bremen recall 94.1 -> 95.4, F1 74.4 -> 78.5).
ABSORB_M2 = 1.0
#: Unwalled fragments: a free component of at most UNWALLED_M2 (less than the smallest room, as ABSORB_M2) whose
#: border is at least UNWALLED_SHARE unknown space, not wall, is floor the sensor saw through a gap: no wall says
#: it is a room.  It is left out like a ray fragment.  rose2-dev's are 0.3-1.0 m2 and 0.95-0.99 unknown, outside
#: the ground truth; the small rooms seen whole (the ipa scans' 0.3 m2 closet, rose2-dev's 0.3-0.5 m2) are
#: 0.11-0.42 unknown.  None: off.
UNWALLED_M2 = 1.0
UNWALLED_SHARE = 0.5
#: Dotted walls: on the upright plan, occupied pixels along a row (or a column, within a pixel either side)
#: with gaps of at most WALL_GAP_M (narrower than any door a person walks through) that cover at least
#: WALL_FILL of a run of at least WALL_RUN_M (a room's wall) are one wall; its gaps are closed for the
#: pyramid (the labels still cover them, and doors are found on the plan itself).
WALL_GAP_M = 0.5
WALL_RUN_M = 2.0
WALL_FILL = 0.3
#: Long walls: a second pass closes gaps of up to LONG_WALL_GAP_M (a door's width: the doors in the wall, and
#: glass or shelves as wide as a door) in runs of at least LONG_WALL_RUN_M (a room's side, longer than the dotted
#: walls' runs) that are at least LONG_WALL_FILL occupied (a wall with a door in it).  A room whose wall along the
#: corridor is dotted and has its door in it then stays apart from the corridor; the doors are found on the plan
#: itself, so they stay doors in the room graph.  None: off.
LONG_WALL_GAP_M = 1.0
LONG_WALL_RUN_M = 3.0
LONG_WALL_FILL = 0.45
#: Rooms that share at least OUTLINE_SHARE of the smaller one's outline (its border with the clutter inside it
#: filled in) are one room: pieces of a room cut apart by clutter, or by a line of clutter the long walls took
#: for a wall, share a long border; rooms joined by a door a short one (a 1 m door of a 3 x 3 m office: 0.08;
#: the offices of the ipa scans with 1-2 m doors: up to 0.10, joined at 0.08 and 0.1).  The border across the
#: openings' chords (cut between wall ends on purpose) does not count, and at least OUTLINE_OPEN of the outline
#: must be off the gaps of the dotted and long walls (open floor: a wall seen as dots stays a wall however long
#: the border through its gaps).  rose2-dev, both buildings, scored 0.08-0.2: lower is better down to 0.08 on
#: each; 0.12 is the lowest that keeps the ipa scans' rooms apart.  None: off.
OUTLINE_SHARE = 0.12
OUTLINE_OPEN = 0.04


@_pjit
def _dotted_rows(occ, free, out, max_gap, min_run, min_fill):
    """``out[r, c] = True`` for the free pixels in the gaps of the dotted wall lines along the rows of ``occ``.

    A row's *band* is the row and its neighbours (a pixel either side); its
    occupied pixels with gaps of at most ``max_gap`` form runs, and the free
    pixels between the first and the last occupied pixel of a run at least
    ``min_run`` long and at least ``min_fill`` occupied are set.
    """
    rows, cols = occ.shape
    for r in nb.prange(rows):
        start = -1
        last = -1
        n = 0
        for c in range(cols + 1):
            b = False
            if c < cols:
                b = occ[r, c] or (r > 0 and occ[r - 1, c]) or (r + 1 < rows and occ[r + 1, c])
            if b and last >= 0 and c - last - 1 <= max_gap:
                n += 1
                last = c
                continue
            if not b and c < cols:
                continue
            if last >= 0 and last - start + 1 >= min_run and n >= min_fill * (last - start + 1):
                for x in range(start + 1, last):
                    if free[r, x] and not (occ[r, x] or (r > 0 and occ[r - 1, x])
                                           or (r + 1 < rows and occ[r + 1, x])):
                        out[r, x] = True
            start = c
            last = c
            n = 1


@_pjit
def _dotted_cols(occ, free, out, max_gap, min_run, min_fill):
    """:func:`_dotted_rows` along the columns, without transposing: blocks of 64 columns walk the rows together.

    A column's band is the column and its neighbours; the state of each
    column's run (first and last occupied row, occupied count) is kept per
    column, so the result is that of :func:`_dotted_rows` on the transposed
    arrays, transposed back (and OR-ed into ``out``).
    """
    rows, cols = occ.shape
    nblk = (cols + 63) // 64
    for bi in nb.prange(nblk):
        c0 = bi * 64
        c1 = min(cols, c0 + 64)
        start = np.full(c1 - c0, -1, dtype=np.int64)
        last = np.full(c1 - c0, -1, dtype=np.int64)
        cnt = np.zeros(c1 - c0, dtype=np.int64)
        lo, hi = max(0, c0 - 1), min(cols, c1 + 1)
        for r in range(rows + 1):
            if r < rows:  # a row of the block with no occupied pixel in any band changes no run: skipped
                c = lo
                while c < hi and not occ[r, c]:
                    c += 1
                if c == hi:
                    continue
            for c in range(c0, c1):
                k = c - c0
                b = False
                if r < rows:
                    b = occ[r, c] or (c > 0 and occ[r, c - 1]) or (c + 1 < cols and occ[r, c + 1])
                if b and last[k] >= 0 and r - last[k] - 1 <= max_gap:
                    cnt[k] += 1
                    last[k] = r
                    continue
                if not b and r < rows:
                    continue
                if last[k] >= 0 and last[k] - start[k] + 1 >= min_run and cnt[k] >= min_fill * (last[k] - start[k] + 1):
                    for x in range(start[k] + 1, last[k]):
                        if free[x, c] and not (occ[x, c] or (c > 0 and occ[x, c - 1])
                                               or (c + 1 < cols and occ[x, c + 1])):
                            out[x, c] = True
                start[k] = r
                last[k] = r
                cnt[k] = 1


def _line_gaps(occ, free, max_gap, min_run, min_fill):
    """Free pixels in the gaps of dotted wall lines along the rows of ``occ`` (see :data:`WALL_GAP_M`)."""
    out = np.zeros(occ.shape, dtype=np.bool_)
    _dotted_rows(np.ascontiguousarray(occ, dtype=np.bool_), np.ascontiguousarray(free, dtype=np.bool_), out,
                 int(max_gap), int(min_run), float(min_fill))
    return out


def wall_gaps(free, occupied, pixel_size, max_gap_m, run_m=None, fill=None):
    """Free pixels in the gaps of the plan's dotted wall lines, along rows and columns (see :data:`WALL_GAP_M`)."""
    run_m = WALL_RUN_M if run_m is None else run_m
    fill = WALL_FILL if fill is None else fill
    g = int(round(max_gap_m / pixel_size))
    L = int(round(run_m / pixel_size))
    occ = np.ascontiguousarray(occupied, dtype=np.bool_)
    fr = np.ascontiguousarray(free, dtype=np.bool_)
    out = np.zeros(occ.shape, dtype=np.bool_)
    _dotted_rows(occ, fr, out, int(g), int(L), float(fill))
    _dotted_cols(occ, fr, out, int(g), int(L), float(fill))  # the columns' gaps OR-ed in
    return out


@_pjit
def _angle_sums(free):
    """Per row: sums of w cos(4 theta), w sin(4 theta) and w over the pixels by the border of ``free``."""
    rows, cols = free.shape
    acc = np.zeros((rows, 3))
    if cols < 3:
        return acc
    for r in nb.prange(1, rows - 1):
        # free pixels in the columns c - 1, c, c + 1 of the rows r - 1..r + 1: the 3 x 3 block is uniform
        # when they add up to 0 or 9 (one column read per pixel)
        a = np.int64(free[r - 1, 0]) + free[r, 0] + free[r + 1, 0]
        b = np.int64(free[r - 1, 1]) + free[r, 1] + free[r + 1, 1]
        for c in range(1, cols - 1):
            d = np.int64(free[r - 1, c + 1]) + free[r, c + 1] + free[r + 1, c + 1]
            k = a + b + d
            a, b = b, d
            if k == 0 or k == 9:
                continue
            gx = (np.float64(free[r - 1, c + 1]) + 2.0 * free[r, c + 1] + free[r + 1, c + 1]
                  - free[r - 1, c - 1] - 2.0 * free[r, c - 1] - free[r + 1, c - 1])
            gy = (np.float64(free[r + 1, c - 1]) + 2.0 * free[r + 1, c] + free[r + 1, c + 1]
                  - free[r - 1, c - 1] - 2.0 * free[r - 1, c] - free[r - 1, c + 1])
            w = math.hypot(gx, gy)
            if w > 0.0:
                t = 4.0 * math.atan2(gy, gx)
                acc[r, 0] += w * math.cos(t)
                acc[r, 1] += w * math.sin(t)
                acc[r, 2] += w
    return acc


def dominant_angle(free):
    """(angle in degrees in (-45, 45], agreement in [0, 1]) of the walls of a free mask.

    The angle is that of the wall directions modulo 90 degrees, in the
    (col, row) frame of the image; turning the plan by it (:func:`turn`)
    puts the walls along the axes.

    >>> import numpy as np
    >>> free = np.zeros((40, 60), bool); free[5:30, 8:50] = True
    >>> a, agreement = dominant_angle(free)
    >>> abs(a) < 1e-9, agreement > 0.5
    (True, True)
    """
    acc = _angle_sums(np.ascontiguousarray(free, dtype=np.uint8)).sum(axis=0)
    if acc[2] <= 0:
        return 0.0, 0.0
    angle = math.degrees(math.atan2(acc[1], acc[0]) / 4.0)
    return angle, float(math.hypot(acc[0], acc[1]) / acc[2])


def wall_angle(free, span=6.0, step=0.25):
    """:func:`dominant_angle`, refined by projection profiles: (angle, agreement).

    The 3 x 3 gradient of a pixel staircase leans towards the axes, by a few
    degrees at 10-20 degrees of skew.  So the wall pixels (blocked pixels
    beside a free one) are projected on the turned axes for every angle
    within ``span`` degrees of the estimate (a degree apart, then ``step``
    apart around the best), and the angle
    whose row and column histograms are the most peaked (the largest sum of
    squared counts: walls along the axes pile up in few rows and columns)
    wins.
    """
    angle, agreement = dominant_angle(free)
    f = np.ascontiguousarray(free, dtype=bool)
    edge = ~f & (ndimage_free_neighbour(f))
    rr, cc = np.nonzero(edge)
    if rr.size < 16:
        return angle, agreement
    if rr.size > 100_000:  # plenty for a histogram; keep it fast on large plans
        pick = np.linspace(0, rr.size - 1, 100_000).astype(np.int64)
        rr, cc = rr[pick], cc[pick]
    y = rr - (f.shape[0] - 1) / 2.0
    x = cc - (f.shape[1] - 1) / 2.0
    def peaked(a):
        t = math.radians(a)
        u = np.rint(math.cos(t) * x + math.sin(t) * y).astype(np.int64)
        v = np.rint(-math.sin(t) * x + math.cos(t) * y).astype(np.int64)
        return float((np.bincount(u - u.min()).astype(np.float64) ** 2).sum()
                     + (np.bincount(v - v.min()).astype(np.float64) ** 2).sum())

    # one degree apart over the span, then ``step`` apart within a degree of the best
    coarse = angle + np.arange(-span, span + 0.5, 1.0)
    best = float(coarse[int(np.argmax([peaked(a) for a in coarse]))])
    fine = best + np.arange(-1.0, 1.0 + step / 2, step)
    best = float(fine[int(np.argmax([peaked(a) for a in fine]))])
    best = (best + 45.0) % 90.0 - 45.0
    return best, agreement


def ndimage_free_neighbour(free):
    """Pixels with a free 4-neighbour."""
    out = np.zeros_like(free)
    out[1:] |= free[:-1]
    out[:-1] |= free[1:]
    out[:, 1:] |= free[:, :-1]
    out[:, :-1] |= free[:, 1:]
    return out


def _frame(shape, angle):
    """Shape of the turned canvas, and the cosine and sine of the turn."""
    t = math.radians(angle)
    cs, sn = math.cos(t), math.sin(t)
    rows, cols = shape
    r2 = int(math.ceil(abs(rows * cs) + abs(cols * sn))) + 2
    c2 = int(math.ceil(abs(cols * cs) + abs(rows * sn))) + 2
    return (r2, c2), cs, sn


@_pjit
def _turn(free, out, cs, sn):
    """``out[q] = free[src(q)]``: nearest-neighbour turn of ``free`` into the canvas ``out``."""
    rows, cols = free.shape
    r2, c2 = out.shape
    hr, hc = (rows - 1) / 2.0, (cols - 1) / 2.0
    hr2, hc2 = (r2 - 1) / 2.0, (c2 - 1) / 2.0
    for i in nb.prange(r2):
        yr = i - hr2
        for j in range(c2):
            xr = j - hc2
            x = cs * xr - sn * yr
            y = sn * xr + cs * yr
            r = int(math.floor(y + hr + 0.5))
            c = int(math.floor(x + hc + 0.5))
            if 0 <= r < rows and 0 <= c < cols:
                out[i, j] = free[r, c]


@_pjit
def _sample_back(lab2, free, out, cs, sn):
    """``out[p] = lab2[q(p)]`` for the free pixels p of the plan: the turned labels sampled back."""
    rows, cols = free.shape
    r2, c2 = lab2.shape
    hr, hc = (rows - 1) / 2.0, (cols - 1) / 2.0
    hr2, hc2 = (r2 - 1) / 2.0, (c2 - 1) / 2.0
    for r in nb.prange(rows):
        y = r - hr
        for c in range(cols):
            if not free[r, c]:
                continue
            x = c - hc
            xr = cs * x + sn * y
            yr = -sn * x + cs * y
            i = int(math.floor(yr + hr2 + 0.5))
            j = int(math.floor(xr + hc2 + 0.5))
            if 0 <= i < r2 and 0 <= j < c2:
                out[r, c] = lab2[i, j]


def turn(free, angle):
    """``free`` turned by ``angle`` degrees (see :func:`dominant_angle`) on a canvas that holds it.

    ``free`` is a bool mask, or uint8 codes (several masks turned at once, one bit each): the result has its dtype.
    """
    a = np.ascontiguousarray(free)
    if a.dtype != np.uint8:
        a = np.ascontiguousarray(a, dtype=bool)
    shape, cs, sn = _frame(a.shape, angle)
    out = np.zeros(shape, dtype=a.dtype)
    _turn(a.view(np.uint8), out.view(np.uint8), cs, sn)  # one compiled version for masks and codes
    return out


def sample_back(labels2, free, angle):
    """Labels of the free pixels of ``free`` from the labels of the plan turned by ``angle``."""
    _, cs, sn = _frame(free.shape, angle)
    out = np.zeros(free.shape, dtype=np.int32)
    _sample_back(np.ascontiguousarray(labels2, dtype=np.int32), np.ascontiguousarray(free), out, cs, sn)
    return out


@_jit
def _fragments(comp, n, max_pixels, unknown, out):
    """``out`` = the pixels of the components 1..n of ``comp`` of at most ``max_pixels`` pixels with an unknown 8-neighbour."""
    rows, cols = comp.shape
    size = np.zeros(n + 1, dtype=np.int64)
    for r in range(rows):
        for c in range(cols):
            size[comp[r, c]] += 1
    hit = np.zeros(n + 1, dtype=np.bool_)
    for r in range(rows):
        for c in range(cols):
            k = comp[r, c]
            if k == 0 or hit[k] or size[k] > max_pixels:
                continue
            for y in range(max(0, r - 1), min(rows, r + 2)):
                for x in range(max(0, c - 1), min(cols, c + 2)):
                    if unknown[y, x]:
                        hit[k] = True
    for r in range(rows):
        for c in range(cols):
            if hit[comp[r, c]]:
                out[r, c] = True


def ray_fragments(free, unknown, max_pixels):
    """Mask of the free components of at most ``max_pixels`` pixels that touch ``unknown`` (8-connected)."""
    return fragments(free, unknown, max_pixels)


def unwalled_fragments(free, unknown, max_pixels, share):
    """Mask of the free components (8-connected) of at most ``max_pixels`` pixels whose border is mostly unknown.

    The border of a component is counted in pairs of one of its pixels and a
    blocked 8-neighbour; a component is taken when at least ``share`` of
    them are unknown (the rest are walls or clutter; past the image edge
    counts as unknown).  See :data:`UNWALLED_M2`.

    >>> import numpy as np
    >>> free = np.zeros((9, 12), bool); unknown = np.zeros((9, 12), bool)
    >>> free[2:5, 2:5] = True                      # a walled speck
    >>> free[2:5, 8:11] = True; unknown[1:6, 7:12] = ~free[1:6, 7:12]   # a speck in unknown space
    >>> np.argwhere(unwalled_fragments(free, unknown, 9, 0.5))[[0, -1]].tolist()
    [[2, 8], [4, 10]]
    """
    return fragments(free, unknown, 0, max_pixels, share)


def fragments(free, unknown, ray_pixels, unwalled_pixels=0, share=1.0):
    """:func:`ray_fragments` (``ray_pixels``) or :func:`unwalled_fragments` (``unwalled_pixels``, ``share``),
    from one labelling of the free components."""
    from scipy import ndimage

    free = np.asarray(free, dtype=bool)
    comp, n = ndimage.label(free, structure=np.ones((3, 3), dtype=bool), output=np.int32)
    out = np.zeros(free.shape, dtype=bool)
    if ray_pixels > 0:
        _fragments(comp, int(n), int(ray_pixels), np.ascontiguousarray(unknown, dtype=bool), out)
    if unwalled_pixels > 0:
        size = np.bincount(comp.ravel(), minlength=n + 1)
        size[0] = np.iinfo(size.dtype).max
        small = size <= unwalled_pixels
        if small.any():
            rr, cc = np.nonzero(small[comp])
            k = comp[rr, cc]
            rows, cols = free.shape
            unknown = np.asarray(unknown, dtype=bool)
            seen = np.zeros(n + 1)
            blocked = np.zeros(n + 1)
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    if not (dr or dc):
                        continue
                    y, x = rr + dr, cc + dc
                    inside = (y >= 0) & (y < rows) & (x >= 0) & (x < cols)
                    yy, xx = np.clip(y, 0, rows - 1), np.clip(x, 0, cols - 1)
                    wall = inside & ~free[yy, xx]
                    blocked += np.bincount(k[wall | ~inside], minlength=n + 1)
                    seen += np.bincount(k[(wall & unknown[yy, xx]) | ~inside], minlength=n + 1)
            take = small & (blocked > 0) & (seen >= share * blocked)
            take[0] = False
            out |= take[comp]
    return out


@_pjit
def _row_counts(lp):
    """Per row of a padded label array: pairs of 8-neighbours (E, SW, S, SE) with two different nonzero labels."""
    rows, cols = lp.shape
    counts = np.zeros(rows, dtype=np.int64)
    for r in nb.prange(1, rows - 1):
        n = 0
        for c in range(1, cols - 1):
            la = lp[r, c]
            if la == 0:
                continue
            for dr, dc in ((0, 1), (1, -1), (1, 0), (1, 1)):
                lb = lp[r + dr, c + dc]
                if lb != la and lb != 0:
                    n += 1
        counts[r] = n
    return counts


def label_pairs(labels, padded_height):
    """Boundary pairs of a label raster in the form of ``ComponentTree._pairs`` (8-neighbourhood).

    Returns (a, b, level, p, q, width): labels a < b, ``level = min(h_p, h_q)``,
    padded flat indices p (in a) and q (in b), and the padded width; the pairs
    come from :func:`indoortopo.topology._kernels.basin_boundaries`, as the tree's do.
    """
    rows, cols = labels.shape
    lp = np.zeros((rows + 2, cols + 2), dtype=np.int32)
    lp[1:-1, 1:-1] = labels
    a, b, level, p, q = _kernels.basin_boundaries(lp, np.asarray(padded_height), _row_counts(lp))
    return a, b, level, p, q, cols + 2


@_pjit
def _room_stats(labels, height, n, nt):
    """Per room 1..n: pixels, highest height and the first pixel (scan order) at that height (``nt`` row bands)."""
    rows, cols = labels.shape
    area = np.zeros((nt, n + 1), dtype=np.int64)
    top = np.full((nt, n + 1), -1, dtype=np.int64)
    at = np.zeros((nt, n + 1), dtype=np.int64)
    chunk = (rows + nt - 1) // nt
    for t in nb.prange(nt):
        for r in range(t * chunk, min(rows, (t + 1) * chunk)):
            for c in range(cols):
                k = labels[r, c]
                if k == 0:
                    continue
                area[t, k] += 1
                h = height[r, c]
                if h > top[t, k]:
                    top[t, k] = h
                    at[t, k] = r * cols + c
    out_area = np.zeros(n + 1, dtype=np.int64)
    out_top = np.full(n + 1, -1, dtype=np.int64)
    out_at = np.zeros(n + 1, dtype=np.int64)
    for t in range(nt):  # threads hold rows in order: the first thread with the top wins
        for k in range(n + 1):
            out_area[k] += area[t, k]
            if top[t, k] > out_top[k]:
                out_top[k] = top[t, k]
                out_at[k] = at[t, k]
    return out_area, out_top, out_at


def absorb_small(area, a, b, max_pixels, rounds=3):
    """Give every room of at most ``max_pixels`` pixels to the neighbour it shares the longest border with.

    Pieces of one room cut apart by the turned grid and by clutter, too small
    to be rooms; a room only joins a larger neighbour, so no cycle forms.
    Rooms with no neighbour stay.  ``area`` is the pixels per label 0..n and
    ``a``, ``b`` the boundary pairs of :func:`label_pairs` (one entry per
    pair of 8-neighbours): the rounds work on the table of label pairs with
    their border lengths, not on the raster.  Returns the look-up table
    (old label -> new label, 0 stays 0).
    """
    n = area.size - 1
    m = n + 1
    key, w = np.unique(a.astype(np.int64) * m + b.astype(np.int64), return_counts=True)
    a, b = key // m, key % m
    total = np.arange(m, dtype=np.int64)
    area = area.astype(np.int64)
    for _ in range(rounds):
        small = (area <= max_pixels) & (area > 0)
        small[0] = False
        if not small.any():
            break
        src, dst, cnt = np.r_[a, b], np.r_[b, a], np.r_[w, w]
        keep = small[src] & ((area[dst] > area[src]) | ((area[dst] == area[src]) & (dst < src)))
        src, dst, cnt = src[keep], dst[keep], cnt[keep]
        if not src.size:
            break
        key, inv = np.unique(src * m + dst, return_inverse=True)
        count = np.bincount(inv.ravel(), weights=cnt, minlength=key.size).astype(np.int64)
        s, t = key // m, key % m
        order = np.lexsort((-area[t], -count, s))  # per small room: longest border, then the larger room
        s, t = s[order], t[order]
        first = np.r_[True, s[1:] != s[:-1]]
        lut = np.arange(m, dtype=np.int64)
        lut[s[first]] = t[first]
        for _ in range(64):  # follow chains of small rooms joining ever larger ones
            nxt = lut[lut]
            if (nxt == lut).all():
                break
            lut = nxt
        total = lut[total]
        area = np.bincount(lut, weights=area, minlength=m).astype(np.int64)
        a, b = lut[a], lut[b]  # the border table of the merged rooms: same pixel pairs, new labels
        keep = a != b
        a, b, w = np.minimum(a, b)[keep], np.maximum(a, b)[keep], w[keep]
        key, inv = np.unique(a * m + b, return_inverse=True)
        w = np.bincount(inv.ravel(), weights=w, minlength=key.size).astype(np.int64)
        a, b = key // m, key % m
    return total


def islands(rooms, free):
    """Rooms cut off in the room graph from rooms they share a free component with.

    The connected parts of the room graph (rooms joined by doors) must be the
    connected parts (8-connected) of the labelled free space.  Returns the
    number of free components whose rooms fall into more than one part of
    the graph (0 when the property holds).
    """
    from scipy import ndimage

    labels = rooms.labels
    n = rooms.count
    parent = np.arange(n + 1)

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for a, b in zip(rooms.doors.room_a.tolist(), rooms.doors.room_b.tolist()):
        ra, rb = find(a), find(b)
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)
    part = np.array([find(x) for x in range(n + 1)])
    comp, _ = ndimage.label(free & (labels > 0), structure=np.ones((3, 3), dtype=bool))
    m = comp > 0
    pairs = np.unique(np.stack([comp[m], part[labels[m]]], axis=1), axis=0)
    return int(np.count_nonzero(np.bincount(pairs[:, 0]) > 1))


@_jit
def _outline(comp, m, lab, r0, c0, n):
    """The outline pixels per room 0..n of :func:`outline_perimeter`, from the blocked components ``comp`` (1..m).

    ``comp`` is the box of the plan at (``r0``, ``c0``) of ``lab``.  A
    component is a room's clutter when every free 4-neighbour of it has
    that room's label (nonzero) and it does not touch the box's edge; the
    outline pixels are those of the rooms so filled with an 8-neighbour
    (the box's outside counts as 0) of another value.
    """
    rows, cols = comp.shape
    lo = np.full(m + 1, np.iinfo(np.int32).max, dtype=np.int64)
    hi = np.full(m + 1, -1, dtype=np.int64)
    edge = np.zeros(m + 1, dtype=np.bool_)
    for r in range(rows):
        for c in range(cols):
            k = comp[r, c]
            if k == 0:
                continue
            if r == 0 or c == 0 or r == rows - 1 or c == cols - 1:
                edge[k] = True
            for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
                y, x = r + dr, c + dc
                if 0 <= y < rows and 0 <= x < cols and comp[y, x] == 0:
                    v = lab[r0 + y, c0 + x]
                    if v < lo[k]:
                        lo[k] = v
                    if v > hi[k]:
                        hi[k] = v
    owner = np.zeros(m + 1, dtype=np.int64)
    for k in range(1, m + 1):
        if hi[k] > 0 and lo[k] == hi[k] and not edge[k]:
            owner[k] = hi[k]
    # the filled labels, three rows at a time, a zero column either side
    buf = np.zeros((3, cols + 2), dtype=np.int64)
    out = np.zeros(n + 1, dtype=np.int64)
    for r in range(-1, rows):
        nxt = r + 1
        row = buf[(nxt + 1) % 3]
        if nxt < rows:
            for c in range(cols):
                k = comp[nxt, c]
                row[c + 1] = owner[k] if k > 0 else lab[r0 + nxt, c0 + c]
        else:
            row[:] = 0
        if r < 0:
            continue
        up, mid, down = buf[r % 3], buf[(r + 1) % 3], buf[(r + 2) % 3]
        for c in range(1, cols + 1):
            v = mid[c]
            if v <= 0:
                continue
            if (up[c - 1] != v or up[c] != v or up[c + 1] != v or mid[c - 1] != v or mid[c + 1] != v
                    or down[c - 1] != v or down[c] != v or down[c + 1] != v):
                if v <= n:
                    out[v] += 1
    return out


def outline_perimeter(labels, free, n):
    """Per room 0..n: pixels of its outline, the border of the room with the clutter inside it filled.

    A blocked component (4-connected, blocked or unknown) that does not touch
    the image edge and whose free 4-neighbours all belong to one room is
    clutter inside that room (a desk, a pillar, a sensor shadow), not its
    wall: it is counted as the room's own, so its rim is not outline.  The
    outline is then the room's pixels (with that clutter) that have an
    8-neighbour outside it.  Only the box of the labelled pixels (and a
    pixel around it) is searched: clutter inside a room lies within it.
    """
    from scipy import ndimage

    labels = np.ascontiguousarray(labels, dtype=np.int32)
    rr, cc = np.nonzero(labels.any(axis=1))[0], np.nonzero(labels.any(axis=0))[0]
    if not rr.size:
        return np.zeros(n + 1, dtype=np.int64)
    r0, c0 = max(0, rr[0] - 1), max(0, cc[0] - 1)
    box = np.s_[r0:rr[-1] + 2, c0:cc[-1] + 2]
    comp, m = ndimage.label(~np.asarray(free, dtype=bool)[box], output=np.int32)
    return _outline(comp, int(m), labels, int(r0), int(c0), int(n))


def merge_outlines(lut, pairs, perimeter, share, cuts=None, walls=None, open_share=0.0):
    """Join rooms that share at least ``share`` of the smaller one's outline (see :data:`OUTLINE_SHARE`).

    ``lut`` maps the labels of ``pairs`` (see :func:`label_pairs`) to rooms,
    ``perimeter`` is the outline of each room (:func:`outline_perimeter`, by
    room of ``lut``).  The pair sharing the largest part of an outline joins
    first; the joined room's outline is the two outlines less their shared
    border, and the pairs are scored again.  Returns the look-up table
    composed with ``lut``.  ``cuts`` (bool, the plan's shape) marks the
    openings' chords (:func:`chord_mask`): a border across them is a door
    cut on purpose, not counted.  ``walls`` (bool, the plan's shape) marks
    the gaps of the dotted and long walls: a pair also needs ``open_share``
    of the outline off them, on open floor (a wall seen as dots is a wall,
    however long the border through its gaps).
    """
    import heapq

    a, b, _, p, q, width = pairs
    ra, rb = lut[a].astype(np.int64), lut[b].astype(np.int64)
    keep = (ra != rb) & (ra > 0) & (rb > 0)
    if cuts is not None:
        cp = _padded_flat(cuts, width)
        keep &= ~cp[p] & ~cp[q]
    shut = np.zeros(p.size, dtype=bool)
    if walls is not None:
        wp = _padded_flat(walls, width)
        shut = wp[p] | wp[q]
    ra, rb, p, q, shut = ra[keep], rb[keep], p[keep], q[keep], shut[keep]
    lo, hi = np.minimum(ra, rb), np.maximum(ra, rb)
    m = int(lut.max()) + 1
    adj = {}  # room -> {neighbour: [border, border on open floor]} (pixels, the mean of both sides)
    for col, sel in ((0, np.ones(lo.size, dtype=bool)), (1, ~shut)):
        key = np.r_[lo[sel] * m + hi[sel], lo[sel] * m + hi[sel]]
        side = np.r_[np.where(ra == lo, p, q)[sel], np.where(ra == lo, q, p)[sel]]
        which = np.repeat(np.arange(2, dtype=np.int64), int(sel.sum()))
        if not key.size:
            continue
        # the distinct (key, which, side) triples per key: one int64 code each when it fits (a 1-D sort, much
        # faster than unique rows)
        span = int(side.max()) + 1
        if (int(key.max()) * 2 + 2) * span < 2 ** 62:
            code = np.unique((key * 2 + which) * span + side) // (2 * span)
            starts = np.flatnonzero(np.r_[True, code[1:] != code[:-1]])
            k, cnt = code[starts], np.diff(np.r_[starts, code.size])
        else:
            k, cnt = np.unique(np.unique(np.stack([key, which, side], axis=1), axis=0)[:, 0], return_counts=True)
        for kk, c in zip(k.tolist(), cnt.tolist()):
            x, y = divmod(kk, m)
            e = adj.setdefault(x, {}).setdefault(y, [0.0, 0.0])
            e[col] = c / 2.0
            adj.setdefault(y, {})[x] = e
    per = perimeter.astype(np.float64).copy()
    parent = np.arange(m, dtype=np.int64)
    version = np.zeros(m, dtype=np.int64)

    def score(x, y):
        border, free_border = adj[x][y]
        outline = max(min(per[x], per[y]), 1.0)
        return border / outline if free_border / outline >= open_share else 0.0

    heap = [(-score(x, y), x, y, 0, 0) for x in adj for y in adj[x] if x < y and score(x, y) >= share]
    heapq.heapify(heap)
    while heap:
        _, x, y, vx, vy = heapq.heappop(heap)
        if parent[x] != x or parent[y] != y or version[x] != vx or version[y] != vy:
            continue
        shared = adj[x].pop(y)[0]
        del adj[y][x]
        for z, (c, o) in adj.pop(y, {}).items():
            del adj[z][y]
            e = adj[x].get(z)
            if e is None:
                adj[x][z] = adj[z][x] = [c, o]
            else:
                e[0] += c
                e[1] += o
        parent[y] = x
        per[x] = per[x] + per[y] - 2.0 * shared
        version[x] += 1
        for z in adj[x]:
            s = score(x, z)
            if s >= share:
                heapq.heappush(heap, (-s, min(x, z), max(x, z), version[min(x, z)], version[max(x, z)]))
    root = parent
    while True:
        up = root[root]
        if (up == root).all():
            break
        root = up
    return root[lut]


def chord_mask(chords, shape):
    """Pixels of the openings' chords (see :func:`indoortopo.topology._openings.cut_plan`), grown by a pixel."""
    vertical, line, a, b = np.asarray(chords, dtype=np.int64).reshape(-1, 4).T
    out = np.zeros(shape, dtype=bool)
    n = b - a + 1
    if not n.size:
        return out
    owner = np.repeat(np.arange(n.size), n)
    pos = np.arange(owner.size) - np.repeat(np.cumsum(n) - n, n) + a[owner]
    v = vertical[owner].astype(bool)
    rr, cc = np.where(v, pos, line[owner]), np.where(v, line[owner], pos)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            out[np.clip(rr + dr, 0, shape[0] - 1), np.clip(cc + dc, 0, shape[1] - 1)] = True
    return out


def _padded_flat(mask, width):
    """``mask`` padded by one pixel (to ``width`` columns, as :func:`label_pairs`), flattened."""
    out = np.zeros((mask.shape[0] + 2, width), dtype=bool)
    out[1:-1, 1:-1] = mask
    return out.ravel()
