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
"""

import numba as nb
import numpy as np

__all__ = []

#: Defaults, measured on the furnished IPA maps (benchmarks/segmentation.py).
RUN_M = 2.0
EXTENT_M = 3.0

_jit = nb.njit(cache=True, nogil=True)
_pjit = nb.njit(cache=True, nogil=True, parallel=True)


@_pjit
def _short_rows_and_columns(free, limit, cand):
    """Mark in ``cand`` the blocked pixels whose row and column runs are at most ``limit`` and off the edge."""
    rows, cols = free.shape
    for r in nb.prange(rows):
        c = 0
        while c < cols:
            if free[r, c]:
                c += 1
                continue
            a = c
            while c < cols and not free[r, c]:
                c += 1
            if a > 0 and c < cols and c - a <= limit:
                cand[r, a:c] = True
    block = 64
    for bi in nb.prange((cols + block - 1) // block):
        c0 = bi * block
        c1 = min(c0 + block, cols)
        start = np.zeros(c1 - c0, dtype=np.int64)  # first blocked row of the open run per column
        for r in range(rows + 1):
            for c in range(c0, c1):
                if r < rows and not free[r, c]:
                    continue
                a = start[c - c0]
                start[c - c0] = r + 1
                if a < r and (a == 0 or r == rows or r - a > limit):
                    for y in range(a, r):
                        cand[y, c] = False


@_jit
def _short_diagonals(free, cand, limit):
    """The (row, col) of the pixels of ``cand`` whose two diagonal runs are short too; clears the others."""
    rows, cols = free.shape
    out_r = []
    out_c = []
    for r in range(rows):
        for c in range(cols):
            if not cand[r, c]:
                continue
            ok = True
            for dx in (1, -1):
                n = 1
                for s in (1, -1):
                    y, x = r + s, c + s * dx
                    while 0 <= y < rows and 0 <= x < cols and not free[y, x] and n <= limit:
                        n += 1
                        y += s
                        x += s * dx
                    if not (0 <= y < rows and 0 <= x < cols):
                        n = limit + 1
                if n > limit:
                    ok = False
                    break
            if ok:
                out_r.append(r)
                out_c.append(c)
            else:
                cand[r, c] = False
    return np.array(out_r, dtype=np.int64), np.array(out_c, dtype=np.int64)


@_jit
def _assign(labels, out, seen, seeds_r, seeds_c, extent, added):
    """Label in ``out`` each piece of ``seen`` that spans less than ``extent`` and touches one room.

    ``out`` starts as a copy of ``labels``, ``seen`` as the candidates (it is
    cleared as the pieces are searched); ``added[room]`` counts the pixels
    each room gains.
    """
    rows, cols = labels.shape
    n = seeds_r.shape[0]
    qr = np.empty(n, dtype=np.int64)
    qc = np.empty(n, dtype=np.int64)
    for j in range(n):
        r0, c0 = seeds_r[j], seeds_c[j]
        if not seen[r0, c0]:
            continue
        seen[r0, c0] = False
        qr[0] = r0
        qc[0] = c0
        head, tail = 0, 1
        room, rooms_seen = 0, 0
        rmin, rmax, cmin, cmax = r0, r0, c0, c0
        while head < tail:
            y = qr[head]
            x = qc[head]
            head += 1
            rmin, rmax, cmin, cmax = min(rmin, y), max(rmax, y), min(cmin, x), max(cmax, x)
            for dy in (-1, 0, 1):
                for dx in (-1, 0, 1):
                    yy, xx = y + dy, x + dx
                    if not (0 <= yy < rows and 0 <= xx < cols):
                        continue
                    lab = labels[yy, xx]
                    if lab != 0 and lab != room:
                        rooms_seen += 1
                        room = lab
                    elif seen[yy, xx]:
                        seen[yy, xx] = False
                        qr[tail] = yy
                        qc[tail] = xx
                        tail += 1
        if rooms_seen == 1 and rmax - rmin < extent and cmax - cmin < extent:
            added[room] += tail
            for k in range(tail):
                out[qr[k], qc[k]] = room


def assign_furniture(labels, free, *, pixel_size, run_m=RUN_M, extent_m=EXTENT_M, count=None):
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

    Returns
    -------
    ndarray of int32, shape (rows, cols)
        ``labels`` with the furniture pixels labelled; ``labels`` is not changed.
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
    cand = np.zeros(free.shape, dtype=bool)
    _short_rows_and_columns(free, limit, cand)
    seeds_r, seeds_c = _short_diagonals(free, cand, limit)
    n = int(labels.max()) if count is None else count
    added = np.zeros(n + 1, dtype=np.int64)
    if seeds_r.size:
        out = labels.copy()
        _assign(labels, out, cand, seeds_r, seeds_c, max(1, int(round(extent_m / pixel_size))), added)
        labels = out
    return labels if count is None else (labels, added[1:])
