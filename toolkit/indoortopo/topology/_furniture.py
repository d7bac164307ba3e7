"""Furniture drawn into the room around it (``segment_rooms(..., furniture=True)``).

A furnished plan draws tables, shelves and cupboards as blocked pixels, and
the room layer then has a hole for each of them, or a bite out of its
outline where they stand against a wall.  A person drawing the room draws
it to the walls.  *Furniture* here is a blocked pixel bounded in every
direction: along its row, its column and both diagonals, its run of blocked
pixels is at most ``run_m`` long and does not reach the image edge.  Walls
are long, so each wall pixel has at least one long run (along the wall);
a table in a corner is short both ways, the walls it touches are not.
The furniture pixels form 8-connected pieces; a piece that spans at most
``extent_m`` (its bounding box) and touches exactly one room joins that
room.  Pieces between two rooms (the short wall between two doors) and
long ones (a slanted wall) are left blocked.

Most of a plan is free, and most blocked pixels are in long row runs, so
the kernels look at as little as they can: one pass over the rows
(``_candidates``) reads the plan 8 pixels at a time to find the short row
runs, and only their pixels walk their column and diagonal runs, each run
walked about once; only the candidates are written.  The pieces are then
searched from the candidates in row-major order (``_pieces``), and the
labels are copied only when a piece joins a room.
"""

import numba as nb
import numpy as np

from . import _bands
from ._runs import _skip

__all__ = []

#: Defaults, measured on the furnished IPA maps (benchmarks/segmentation.py).
RUN_M = 2.0
EXTENT_M = 3.0

_jit = nb.njit(cache=True, nogil=True)


@_jit  # not inline="always": numba's own inlining made _candidates compile 2-3 times longer
def _short_line(free, r, c, dx, limit, until, short, k):
    """Whether the run of blocked pixels through (r, c) along (1, dx) is short, remembered for line ``k``.

    Short: at most ``limit`` pixels, both ends free pixels inside the image.
    ``until[k]`` is the last row of the run of line ``k`` walked so far and
    ``short[k]`` its answer: rows are visited in increasing order, so a
    pixel at or above ``until[k]`` on the line belongs to that run.  The walk
    goes down to the run's end (or ``limit + 1`` pixels), then up.
    """
    if until[k] >= r:
        return short[k]
    rows, cols = free.shape
    n = 1
    y, x = r + 1, c + dx
    while y < rows and 0 <= x < cols and not free[y, x] and n <= limit:
        n += 1
        y += 1
        x += dx
    until[k] = y - 1
    ok = y < rows and 0 <= x < cols and n <= limit
    if ok:
        y, x = r - 1, c - dx
        while y >= 0 and 0 <= x < cols and not free[y, x] and n <= limit:
            n += 1
            y -= 1
            x -= dx
        ok = y >= 0 and 0 <= x < cols and n <= limit
    short[k] = ok
    return ok


@_jit
def _candidates(free, limit, cand, first, last, chunks, t0, t1):
    """Set in ``cand`` the blocked pixels whose four runs are short; return how many.

    ``free`` is C-contiguous; ``cand`` starts all False; ``first[r]`` and
    ``last[r]`` are set to the columns of row ``r``'s first candidate and
    one past its last (``cols`` and 0 without any).  The rows are shared out
    in ``chunks`` bands (any number gives the same result); each band walks
    its rows in order, finds the short row runs 8 pixels at a time
    (``_runs._skip``) and asks of their pixels the column, then the two diagonals
    (``_short_line``), remembering each line's last run so that a run is
    walked about once per band.
    """
    rows, cols = free.shape
    flat = free.reshape(-1)
    words = flat[: flat.size - flat.size % 8].view(np.uint64)
    nchunks = max(1, min(rows, chunks))
    found = np.zeros(nchunks, dtype=np.int64)
    for t in range(t0, t1):  # bands t0:t1 of the nchunks, in threads (see _bands)
        r0, r1 = t * rows // nchunks, (t + 1) * rows // nchunks
        col_until = np.full(cols, -1, dtype=np.int64)
        col_short = np.zeros(cols, dtype=np.bool_)
        diag_until = np.full(rows + cols, -1, dtype=np.int64)  # line c - r + rows
        diag_short = np.zeros(rows + cols, dtype=np.bool_)
        anti_until = np.full(rows + cols, -1, dtype=np.int64)  # line c + r
        anti_short = np.zeros(rows + cols, dtype=np.bool_)
        n = 0
        yes, no = np.bool_(True), np.bool_(False)  # variables: each literal argument compiles a callee of its own
        zero, one, minus = np.int64(0), np.int64(1), np.int64(-1)
        for r in range(r0, r1):
            base = r * cols
            end = base + cols
            lo, hi = cols, 0
            f = base
            while True:
                a = _skip(flat, words, f, end, yes)  # a run of blocked pixels a..f-1
                if a == end:
                    break
                f = _skip(flat, words, a + 1, end, no)
                if a == base or f == end or f - a > limit:
                    continue
                for x in range(a - base, f - base):
                    if (_short_line(free, r, x, zero, limit, col_until, col_short, x)
                            and _short_line(free, r, x, one, limit, diag_until, diag_short, x - r + rows)
                            and _short_line(free, r, x, minus, limit, anti_until, anti_short, x + r)):
                        cand[r, x] = True
                        lo = min(lo, x)
                        hi = x + 1
                        n += 1
            first[r], last[r] = lo, hi
        found[t] = n
    return found.sum()


def candidates(free, limit, cand, first, last, chunks):
    """:func:`_candidates` of all ``chunks`` bands of rows, in threads (see :mod:`indoortopo.topology._bands`)."""
    return sum(_bands.run(_candidates, max(1, min(free.shape[0], chunks)), free, limit, cand, first, last, chunks))


@_jit
def _pieces(labels, seen, first, last, extent, qr, qc, qroom, added):
    """Search the pieces of ``seen`` (8-connected) in row-major order; keep those that may join a room.

    A piece is kept if it spans less than ``extent`` rows and columns and
    touches exactly one room.  ``seen`` starts as the candidates and is
    cleared as the pieces are searched; the seeds are looked for in row-major
    order between ``first[r]`` and ``last[r]`` (see ``_candidates``), 8
    pixels at a time (``_runs._skip``).  The kept pixels and their room go to the
    first entries of ``qr``, ``qc`` and ``qroom`` (which hold at least as
    many entries as there are candidates); ``added[room]`` counts the pixels
    each room gains.  Candidates are never on the image edge, so all their
    neighbours are inside.  Returns how many pixels are kept.
    """
    rows, cols = labels.shape
    flat = seen.reshape(-1)
    words = flat[: flat.size - flat.size % 8].view(np.uint64)
    kept = 0
    no = np.bool_(False)  # a variable: a literal argument compiles a _skip of its own
    for r in range(rows):
        base = r * cols
        c = first[r]
        while True:
            c = _skip(flat, words, base + c, base + last[r], no) - base
            if c >= last[r]:
                break
            seen[r, c] = False
            qr[kept] = r
            qc[kept] = c
            head, tail = kept, kept + 1
            room, rooms_seen = 0, 0
            rmin, rmax, cmin, cmax = r, r, c, c
            while head < tail:
                y = qr[head]
                x = qc[head]
                head += 1
                rmin, rmax, cmin, cmax = min(rmin, y), max(rmax, y), min(cmin, x), max(cmax, x)
                for dy in (-1, 0, 1):
                    for dx in (-1, 0, 1):
                        yy, xx = y + dy, x + dx
                        lab = labels[yy, xx]
                        if lab != 0 and lab != room:  # counts changes of room: 1 only if all are one room
                            rooms_seen += 1
                            room = lab
                        elif seen[yy, xx]:
                            seen[yy, xx] = False
                            qr[tail] = yy
                            qc[tail] = xx
                            tail += 1
            if rooms_seen == 1 and rmax - rmin < extent and cmax - cmin < extent:
                added[room] += tail - kept
                qroom[kept:tail] = room
                kept = tail
            c += 1
    return kept


@_jit
def _paint(out, qr, qc, qroom, kept):
    """Set ``out`` to ``qroom`` at the first ``kept`` pixels (``qr``, ``qc``)."""
    for k in range(kept):
        out[qr[k], qc[k]] = qroom[k]


def _find_candidates(free, limit):
    """The candidates of a plan (see :func:`_candidates`): ``(cand, first, last, total)``."""
    free = np.ascontiguousarray(free, dtype=bool)
    cand = np.zeros(free.shape, dtype=bool)  # numpy's zeroed pages: only the candidates are touched
    first = np.empty(free.shape[0], dtype=np.int64)
    last = np.empty(free.shape[0], dtype=np.int64)
    total = candidates(free, limit, cand, first, last, 8 * nb.get_num_threads())
    return cand, first, last, total


def candidates_ahead(free, *, pixel_size, run_m=RUN_M):
    """Start the candidate search of :func:`assign_furniture` in a thread of its own (it needs only the plan).

    Returns a function that waits for it; pass it on as ``assign_furniture(..., _ahead=...)``
    with the same ``free``, ``pixel_size`` and ``run_m``.
    """
    return _bands.ahead(_find_candidates, free, max(1, int(round(run_m / pixel_size))))


def assign_furniture(labels, free, *, pixel_size, run_m=RUN_M, extent_m=EXTENT_M, count=None, in_place=False,
                     _ahead=None):
    """Room labels with the furniture of each room labelled as the room (see the module notes).

    Parameters
    ----------
    labels : ndarray of int32, shape (rows, cols)
        Room labels, 0 on blocked pixels.
    free : ndarray of bool, shape (rows, cols)
    pixel_size : float
        Side of a pixel in metres.
    count : int, optional
        Number of rooms ``n`` (labels 1..n): also return the pixels each gains.
    in_place : bool, default False
        Label the furniture in ``labels`` itself instead of a copy (saves a
        copy of the raster when the caller owns it).
    _ahead : callable, optional
        From :func:`candidates_ahead` on the same plan and options: the
        candidates searched while the caller did other work; private.

    Returns
    -------
    ndarray of int32, shape (rows, cols)
        ``labels`` with the furniture pixels labelled; unless ``in_place``,
        ``labels`` is not changed (it is returned itself when no piece joins
        a room).
    added : ndarray of int64, shape (n,)
        Only with ``count``: the furniture pixels each room gains.

    Examples
    --------
    Two rooms and a table standing against the wall between them:

    >>> import numpy as np
    >>> free = np.zeros((8, 13), dtype=bool)
    >>> free[1:7, 1:6] = free[1:7, 7:12] = True
    >>> free[3:5, 4:6] = False                     # the table
    >>> labels = np.where(free, np.where(np.arange(13) < 6, 1, 2), 0).astype(np.int32)
    >>> out = assign_furniture(labels, free, pixel_size=0.5)
    >>> out[3:5, 4:6].tolist(), int(out[3, 6]), int(out[0, 3])
    ([[1, 1], [1, 1]], 0, 0)
    """
    limit = max(1, int(round(run_m / pixel_size)))
    labels = np.ascontiguousarray(labels)  # the one layout the kernels are compiled for (no copy when it is)
    cand, first, last, total = _find_candidates(free, limit) if _ahead is None else _ahead()
    n = int(labels.max()) if count is None else count
    added = np.zeros(n + 1, dtype=np.int64)
    if total:
        qr = np.empty(total, dtype=np.int32)
        qc = np.empty(total, dtype=np.int32)
        qroom = np.empty(total, dtype=labels.dtype)
        kept = _pieces(labels, cand, first, last, max(1, int(round(extent_m / pixel_size))), qr, qc, qroom, added)
        if kept:
            out = labels if in_place else labels.copy()
            _paint(out, qr, qc, qroom, kept)
            labels = out
    return labels if count is None else (labels, added[1:])
