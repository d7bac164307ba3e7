"""Wide openings between wall ends, cut so that the pyramid sees them as doors.

The contraction pyramid finds a door where the free space narrows.  An
opening as wide as the room behind it does not narrow anything: an open
cubicle, or a room whose door is as wide as the corridor it opens onto.  A
person draws the room's edge from one wall end to the other.  This module
finds such *chords* and narrows them to a quarter of their width with
virtual wall pixels, so that segmenting the cut plan gives the room its own
kernel and the opening becomes a door (:func:`indoortopo.rooms.segment_rooms`
with ``openings=True``).

A chord is a run of free pixels along a row (or a column) whose two ends
are walls.  It is cut when

* its length is between ``min_width_m`` and ``max_width_m``;
* both end pixels belong to walls (blocked components that touch the image
  edge or cover at least ``wall_area_m2``; furniture is not a wall);
* on one side (the *opening*), both walls end within ``reach_m``, and past
  their ends the free space reaches beyond both ends of the chord by at
  least the chord's length (and ``reach_m``), over a depth of 0.43 times
  the chord's length: the chord spans the gap between two wall ends that
  open onto a space at least as wide (a doorway across a corridor does not,
  nor does a corridor between two facing doors, whose walls resume after a
  door's width, under half the corridor's);
* on the other side, either a wall closes the space behind the chord at a
  depth of at least ``depth`` times the chord's length (a cubicle or a room
  open along one side), or the space widens past both ends within
  ``reach_m`` (a wide door in a wall).  A chord across a corridor between
  two facing door jambs fails this: behind it the corridor goes on.

Of the chords that overlap within ``reach_m`` rows, only the shortest is
kept (the one across the opening, not those slanting into the jambs).
"""

import numba as nb
import numpy as np

from .clean import _SMALL, _small_state

__all__ = []

_jit = nb.njit(cache=True, nogil=True)
_pjit = nb.njit(cache=True, nogil=True, parallel=True)

#: Defaults, measured on the IPA maps (benchmarks/segmentation.py).
MIN_WIDTH_M = 0.6
MAX_WIDTH_M = 3.0
REACH_M = 0.4
WALL_AREA_M2 = 1.0
DEPTH = 0.9
FRONT = 0.43  # ... over a depth of this many chord lengths in front of the wall ends (deeper than a door)
BEYOND = 1.0  # past the wall ends the space in front reaches this many chord lengths
GAP = 0.25  # the cut leaves this share of the chord open, in its middle


@_jit
def _all(pre, y, a, b):
    """All of free[y, a:b] (clipped to the row) is free, from the row prefix sums; an empty range is not."""
    a = max(a, 0)
    b = min(b, pre.shape[1] - 1)
    return a < b and np.int64(pre[y, b]) - np.int64(pre[y, a]) == b - a


@_jit
def _share(pre, y, a, b):
    return (np.int64(pre[y, b]) - np.int64(pre[y, a])) / max(b - a, 1)


@_pjit
def _prefix_rows(free, pre):
    rows, cols = free.shape
    for r in nb.prange(rows):
        n = 0
        pre[r, 0] = 0
        for c in range(cols):
            n += free[r, c]
            pre[r, c + 1] = n


def _prefix(free):
    """Free pixels before each position of every row: shape (rows, cols + 1).

    Counting a chord's neighbourhood then costs two reads per line instead
    of one per pixel.
    """
    rows, cols = free.shape
    pre = np.empty((rows, cols + 1), dtype=np.uint16 if cols < 65535 else np.int32)
    _prefix_rows(free, pre)
    return pre


@_jit
def _accept(free, pre, y, x1, x2, reach, depth, beyond, front):
    """Whether the run free[y, x1:x2+1] is a chord across an opening (see the module notes)."""
    rows = free.shape[0]
    n = x2 - x1 + 1
    for side in (-1, 1):
        ok = True
        for jx in (x1 - 1, x2 + 1):
            ends = False
            for k in range(1, reach + 1):
                yy = y + side * k
                if 0 <= yy < rows and free[yy, jx]:
                    ends = True
                    break
            if not ends:
                ok = False
                break
        if not ok:
            continue
        far = max(reach, int(beyond * n))
        wide = True
        for k in range(reach + 1, reach + 1 + max(1, int(front * n))):
            yy = y + side * k
            if not (0 <= yy < rows and _all(pre, yy, x1 - far, x1)
                    and _all(pre, yy, x2 + 1, x2 + 1 + far) and _share(pre, yy, x1, x2 + 1) > 0.9):
                wide = False
                break
        if not wide:
            continue
        for d in range(1, 4 * n):
            y2 = y - side * d
            if not (0 <= y2 < rows):
                break
            if _share(pre, y2, x1, x2 + 1) < 0.3:
                if d > depth * n:
                    return True
                break
            if _all(pre, y2, x1 - reach, x1) and _all(pre, y2, x2 + 1, x2 + 1 + reach):
                if d <= reach:
                    return True
                break
    return False


@_jit
def _is_wall(state, t, y, x):
    """Whether blocked pixel (y, x) of the plan (of its transpose if ``t``) is a wall, not a small speck."""
    return (state[x, y] if t else state[y, x]) != _SMALL


@_pjit
def _transpose_into(a, out):
    """``out[:] = a.T`` in 64 x 64 tiles (numpy's copy of ``a.T`` walks one side by columns)."""
    rows, cols = a.shape
    tile = 64
    for bi in nb.prange((rows + tile - 1) // tile):
        r0 = bi * tile
        r1 = min(r0 + tile, rows)
        for c0 in range(0, cols, tile):
            c1 = min(c0 + tile, cols)
            for r in range(r0, r1):
                for c in range(c0, c1):
                    out[c, r] = a[r, c]


def _chords(free, state, v, lmin, lmax, reach, depth, beyond, front):
    """Accepted chords along the rows (``v`` False) or columns: (k, 3) int64 of line, first, last pixel.

    Columns are searched as the rows of the transposed mask, so that memory
    is read in order; ``state`` (``_SMALL`` on small blocked components) is
    only read at the chords' ends and stays as it is.
    """
    f = free
    if v:
        f = np.empty(free.shape[::-1], dtype=free.dtype)
        _transpose_into(free, f)
    nlines, npos = f.shape
    found = np.empty((nlines, npos // max(lmin, 1) + 1, 2), dtype=np.int64)  # untouched pages cost nothing
    count = np.zeros(nlines, dtype=np.int64)
    _find_chords(f, _prefix(f), state, v, lmin, lmax, reach, depth, beyond, front, found, count)
    line = np.repeat(np.arange(nlines, dtype=np.int64), count)
    slot = np.arange(line.size) - np.repeat(np.cumsum(count) - count, count)
    return np.c_[line, found[line, slot]]


@_pjit
def _find_chords(f, pre, state, t, lmin, lmax, reach, depth, beyond, front, found, count):
    """Record the accepted chords of every row of ``f`` in ``found`` and ``count`` (see :func:`_chords`).

    ``t``: ``f`` is the transposed plan, so the wall at ``f[y, x]`` is ``state[x, y]``.
    """
    rows, cols = f.shape
    for y in nb.prange(rows):
        x = 0
        while x < cols:
            if not f[y, x]:
                x += 1
                continue
            x1 = x
            while x < cols and f[y, x]:
                x += 1
            x2 = x - 1
            n = x2 - x1 + 1
            if n < lmin or n > lmax or x1 == 0 or x2 == cols - 1:
                continue
            if not (_is_wall(state, t, y, x1 - 1) and _is_wall(state, t, y, x2 + 1)):
                continue
            if count[y] < found.shape[1] and _accept(f, pre, y, x1, x2, reach, depth, beyond, front):
                found[y, count[y], 0] = x1
                found[y, count[y], 1] = x2
                count[y] += 1


@_jit
def _shortest(chords, reach):
    """Keep the chords with no shorter overlapping chord within ``reach`` rows (ties: the first)."""
    n = chords.shape[0]
    keep = np.ones(n, dtype=np.bool_)
    # chords are sorted by row: look at the window of rows y - reach .. y + reach
    lo = 0
    for i in range(n):
        y, a1, a2 = chords[i, 0], chords[i, 1], chords[i, 2]
        while chords[lo, 0] < y - reach:
            lo += 1
        j = lo
        while j < n and chords[j, 0] <= y + reach:
            if j != i and chords[j, 2] >= a1 and chords[j, 1] <= a2:
                lj = chords[j, 2] - chords[j, 1]
                li = a2 - a1
                if lj < li or (lj == li and j < i):
                    keep[i] = False
                    break
            j += 1
    return chords[keep]


def cut_openings(free, *, pixel_size, min_width_m=MIN_WIDTH_M, max_width_m=MAX_WIDTH_M,
                 reach_m=REACH_M, wall_area_m2=WALL_AREA_M2, depth=DEPTH):
    """The free mask with every wide opening narrowed to a quarter of its width.

    Parameters
    ----------
    free : ndarray of bool, shape (rows, cols)
    pixel_size : float
        Side of a pixel in metres.

    Returns
    -------
    cut : ndarray of bool, shape (rows, cols)
        ``free`` with the virtual wall pixels blocked.
    chords : ndarray of int64, shape (k, 4)
        The cut chords: ``vertical`` (0 along a row, 1 along a column),
        line index, first and last pixel along the line.
    """
    lmin = max(2, int(round(min_width_m / pixel_size)))
    lmax = max(lmin, int(round(max_width_m / pixel_size)))
    reach = max(1, int(round(reach_m / pixel_size)))
    # walls: blocked components that touch the image edge or have at least wall_area_m2
    min_pixels = max(1, int(round(wall_area_m2 / pixel_size ** 2)))
    state = _small_state(free, False, min_pixels - 1, True)
    parts = []
    for vertical in (False, True):
        ch = _chords(free, state, vertical, lmin, lmax, reach, depth, BEYOND, FRONT)
        if ch.shape[0]:
            ch = _shortest(ch, reach)
        parts.append(np.c_[np.full(ch.shape[0], int(vertical)), ch])
    chords = np.concatenate(parts).astype(np.int64)
    cut = free.copy()
    rr, cc = virtual_walls(chords)
    cut[rr, cc] = False
    return cut, chords


def virtual_walls(chords):
    """(row, col) of the pixels that :func:`cut_openings` blocks: ndarrays of int64, shape (m,).

    Each chord keeps ``GAP`` of its length (at least one pixel) open in its middle.
    """
    vertical, line, a, b = (np.asarray(chords, dtype=np.int64).reshape(-1, 4).T)
    n = b - a + 1
    gap = np.maximum(1, (n * GAP).astype(np.int64))
    owner = np.repeat(np.arange(n.size), n)
    pos = np.arange(owner.size) - np.repeat(np.cumsum(n) - n, n) + a[owner]  # a..b of each chord
    keep = np.abs(pos - ((a + b) // 2)[owner]) > (gap // 2)[owner]
    owner, pos = owner[keep], pos[keep]
    v = vertical[owner].astype(bool)
    return np.where(v, pos, line[owner]), np.where(v, line[owner], pos)


@_jit
def fill_from_neighbours(labels, free, rr, cc):
    """Give the pixels ``(rr, cc)`` (the virtual walls) the label of a labelled free 8-neighbour, in place.

    Pixels with no labelled neighbour yet wait for a later round, so a wall
    several pixels thick is filled from its sides inwards.
    """
    rows, cols = labels.shape
    todo = np.ones(rr.shape[0], dtype=np.bool_)
    changed = True
    while changed:
        changed = False
        for j in range(rr.shape[0]):
            r = rr[j]
            c = cc[j]
            if not todo[j] or not free[r, c] or labels[r, c] != 0:
                todo[j] = False
                continue
            best = 0
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    y = r + dr
                    x = c + dc
                    if 0 <= y < rows and 0 <= x < cols and labels[y, x] != 0 and free[y, x]:
                        best = labels[y, x]
                        break
                if best:
                    break
            if best:
                labels[r, c] = best
                todo[j] = False
                changed = True
