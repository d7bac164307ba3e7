"""Wide openings between wall ends, cut so that the pyramid sees them as doors.

The contraction pyramid finds a door where the free space narrows.  An
opening as wide as the room behind it does not narrow anything: an open
cubicle, or a room whose door is as wide as the corridor it opens onto.  A
person draws the room's edge from one wall end to the other.  This module
finds such *chords* and narrows them to a quarter of their width with
virtual wall pixels, so that segmenting the cut plan gives the room its own
kernel and the opening becomes a door (:func:`indoortopo.topology.rooms.segment_rooms`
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

The search reads the mask eight pixels (one 8-byte word) at a time where it
is uniform, and counts the free pixels of a chord's neighbourhood a word at
a time.  The columns are searched as the rows of the transposed mask
(transposed in blocks of 8 x 8 pixels), and the walls are found from the
runs of blocked pixels of the rows, joined into components (:mod:`._runs`).
"""

import sys

import numba as nb
import numpy as np

from . import _bands
from ._runs import _ONES, _skip, _words, components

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
def _free_in(flat, words, p, q):
    """Free pixels at flat positions ``p .. q - 1``."""
    n = 0
    while p < q:
        if (p & 7) == 0 and p + 8 <= q:
            n += np.int64((words[p >> 3] * _ONES) >> np.uint64(56))  # the sum of the eight 0/1 bytes
            p += 8
        else:
            n += flat[p]
            p += 1
    return n


@_jit
def _all_free(flat, words, stride, cols, y, a, b):
    """All of row ``y``, columns ``a .. b - 1`` clipped to the row, is free; an empty range is not.

    Row ``y`` starts at flat position ``y * stride``.
    """
    a = max(a, 0)
    b = min(b, cols)
    if a >= b:
        return False
    p = y * stride + a
    q = y * stride + b
    while p < q:
        if (p & 7) == 0 and p + 8 <= q:
            if words[p >> 3] != _ONES:
                return False
            p += 8
        elif not flat[p]:
            return False
        else:
            p += 1
    return True


@_jit
def _accept(flat, words, stride, rows, cols, y, x1, x2, reach, depth, beyond, front):
    """Whether the run of free pixels ``x1 .. x2`` of row ``y`` is a chord across an opening (see the module notes).

    ``flat`` and ``words`` hold the mask (see :func:`_words`), a row every
    ``stride`` bytes; the free pixels of a range are counted directly, with
    clipped to the row.
    """
    n = x2 - x1 + 1
    for side in (-1, 1):
        ok = True
        for jx in (x1 - 1, x2 + 1):
            ends = False
            for k in range(1, reach + 1):
                yy = y + side * k
                if 0 <= yy < rows and flat[yy * stride + jx]:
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
            if not (0 <= yy < rows and _all_free(flat, words, stride, cols, yy, x1 - far, x1)
                    and _all_free(flat, words, stride, cols, yy, x2 + 1, x2 + 1 + far)
                    and _free_in(flat, words, yy * stride + x1, yy * stride + x2 + 1) / n > 0.9):
                wide = False
                break
        if not wide:
            continue
        for d in range(1, 4 * n):
            y2 = y - side * d
            if not (0 <= y2 < rows):
                break
            if _free_in(flat, words, y2 * stride + x1, y2 * stride + x2 + 1) / n < 0.3:
                if d > depth * n:
                    return True
                break
            if (_all_free(flat, words, stride, cols, y2, x1 - reach, x1)
                    and _all_free(flat, words, stride, cols, y2, x2 + 1, x2 + 1 + reach)):
                if d <= reach:
                    return True
                break
    return False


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


_BYTE_MASKS = (np.uint64(0x00000000FFFFFFFF), np.uint64(0x0000FFFF0000FFFF), np.uint64(0x00FF00FF00FF00FF))


@_jit
def _load8(flat, words, p):
    """The eight bytes at flat positions ``p .. p + 7`` as one little-endian word, wherever ``p`` falls."""
    q = p >> 3
    o = p & 7
    if o == 0:
        return words[q]
    if q + 1 < words.shape[0]:
        return (words[q] >> np.uint64(8 * o)) | (words[q + 1] << np.uint64(64 - 8 * o))
    w = np.uint64(0)
    for k in range(8):
        w |= np.uint64(flat[p + k]) << np.uint64(8 * k)
    return w


@_pjit
def _transpose_words(flat, words, rows, cols, out, owords, stride):
    """``out`` (flat, rows of ``stride`` bytes, a multiple of 8) gets the transpose of the (rows, cols) mask
    ``flat``, in blocks of 8 x 8 pixels transposed as eight words."""
    rb = rows // 8
    cb = cols // 8
    tile = 8  # blocks of rows per task: 64 rows, read 8 bytes at a time, stay in the cache
    for ti in nb.prange((rb + tile - 1) // tile):
        a = np.empty(8, dtype=np.uint64)
        for bj in range(cb):
            c0 = bj * 8
            for bi in range(ti * tile, min(ti * tile + tile, rb)):
                r0 = bi * 8
                for k in range(8):
                    a[k] = _load8(flat, words, (r0 + k) * cols + c0)
                for step in range(3):  # swap the off-diagonal 4 x 4, then 2 x 2, then 1 x 1 blocks
                    half = 4 >> step
                    shift = np.uint64(8 * half)
                    mask = _BYTE_MASKS[step]
                    for i in range(8):
                        if i & half == 0:
                            t = ((a[i] >> shift) ^ a[i + half]) & mask
                            a[i] ^= t << shift
                            a[i + half] ^= t
                for k in range(8):
                    owords[((c0 + k) * stride + r0) >> 3] = a[k]
    for r in range(rows):  # the last rows and columns, short of a block
        for c in range(cb * 8 if r < rb * 8 else 0, cols):
            out[c * stride + r] = flat[r * cols + c]


def _transposed(free):
    """The transpose of ``free`` as ``_words`` of a buffer with rows padded to 8 bytes, and that row length."""
    rows, cols = free.shape
    stride = -(-rows // 8) * 8
    buf = np.empty(cols * stride, dtype=np.uint8)
    if sys.byteorder == "little":
        _transpose_words(*_words(free), rows, cols, buf, buf.view(np.uint64), stride)
    else:
        _transpose_into(free, buf.reshape(cols, stride)[:, :rows].view(bool))
    return buf, buf.view(np.uint64), stride


def _chords(flat, words, stride, nlines, npos, lmin, lmax, reach, depth, beyond, front):
    """Accepted chords along the rows of a mask: (k, 3) int64 of row, first, last pixel, in scan order.

    The mask has ``nlines`` rows of ``npos`` pixels, a row every ``stride``
    bytes of ``flat`` (see :func:`_words`).  Whether the chords' ends are
    walls is left to the caller (see :meth:`._runs.Components.large_at`).
    """
    found = np.empty((nlines, npos // max(lmin, 1) + 1, 2), dtype=np.int64)  # untouched pages cost nothing
    count = np.zeros(nlines, dtype=np.int64)
    _bands.run(_find_chords, nlines, flat, words, stride, nlines, npos, lmin, lmax, reach, depth, beyond, front,
               found, count)
    line = np.repeat(np.arange(nlines, dtype=np.int64), count)
    slot = np.arange(line.size) - np.repeat(np.cumsum(count) - count, count)
    return np.c_[line, found[line, slot]]


@_jit
def _find_chords(flat, words, stride, rows, cols, lmin, lmax, reach, depth, beyond, front, found, count, y0, y1):
    """Record the accepted chords of rows ``y0:y1`` of the mask in ``found`` and ``count`` (see :func:`_chords`)."""
    yes, no = np.bool_(True), np.bool_(False)  # variables: a literal argument compiles a _skip of its own
    for y in range(y0, y1):  # bands of rows in threads (see _bands)
        p = y * stride
        end = p + cols
        while p < end:
            p = _skip(flat, words, p, end, no)
            if p == end:
                break
            q = _skip(flat, words, p, end, yes)
            x1 = p - y * stride
            x2 = q - 1 - y * stride
            p = q
            n = x2 - x1 + 1
            if n < lmin or n > lmax or x1 == 0 or x2 == cols - 1:
                continue
            if count[y] < found.shape[1] and _accept(flat, words, stride, rows, cols, y, x1, x2, reach, depth,
                                                     beyond, front):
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


#: No chords: the (0, 4) int64 array of a plan without openings.
NO_CHORDS = np.zeros((0, 4), dtype=np.int64)
NO_CHORDS.setflags(write=False)


def cut_openings(free, *, pixel_size, **options):
    """The free mask with every wide opening narrowed to a quarter of its width.

    Parameters
    ----------
    free : ndarray of bool, shape (rows, cols)
    pixel_size : float
        Side of a pixel in metres.
    **options
        ``min_width_m``, ``max_width_m``, ``reach_m``, ``wall_area_m2``,
        ``depth`` (see the module notes; defaults from this module).

    Returns
    -------
    cut : ndarray of bool, shape (rows, cols)
        ``free`` with the virtual wall pixels blocked.
    chords : ndarray of int64, shape (k, 4)
        The cut chords: ``vertical`` (0 along a row, 1 along a column),
        line index, first and last pixel along the line.
    """
    return cut_plan(free, pixel_size=pixel_size, **options)[:2]


def cut_plan(free, *, pixel_size, min_width_m=MIN_WIDTH_M, max_width_m=MAX_WIDTH_M,
             reach_m=REACH_M, wall_area_m2=WALL_AREA_M2, depth=DEPTH):
    """:func:`cut_openings`, and the blocked components of ``free`` it found the walls with.

    Returns
    -------
    cut, chords
        As :func:`cut_openings`.
    blocked : indoortopo.topology._runs.Components
        The 8-connected components of the blocked pixels of ``free``.
    """
    lmin = max(2, int(round(min_width_m / pixel_size)))
    lmax = max(lmin, int(round(max_width_m / pixel_size)))
    reach = max(1, int(round(reach_m / pixel_size)))
    # walls: blocked components that touch the image edge or have at least wall_area_m2
    min_pixels = max(1, int(round(wall_area_m2 / pixel_size ** 2)))
    free = np.ascontiguousarray(free, dtype=bool)
    rows, cols = free.shape
    blocked = components(free, False)
    parts = []
    # the columns are searched as the rows of the transposed mask, which reads memory in order
    for vertical, mask in ((False, (*_words(free), cols)), (True, _transposed(free))):
        nlines, npos = (cols, rows) if vertical else (rows, cols)
        ch = _chords(*mask, nlines, npos, lmin, lmax, reach, depth, BEYOND, FRONT)
        line, a, b = ch[:, 0], ch[:, 1] - 1, ch[:, 2] + 1  # the blocked pixels past both ends
        ys, xs = (np.r_[a, b], np.r_[line, line]) if vertical else (np.r_[line, line], np.r_[a, b])
        ch = ch[blocked.large_at(ys, xs, min_pixels - 1, keep_edge=True).reshape(2, -1).all(axis=0)]
        if ch.shape[0]:
            ch = _shortest(ch, reach)
        parts.append(np.c_[np.full(ch.shape[0], int(vertical)), ch])
    chords = np.concatenate(parts).astype(np.int64)
    cut = free.copy()
    rr, cc = virtual_walls(chords)
    cut[rr, cc] = False
    return cut, chords, blocked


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
