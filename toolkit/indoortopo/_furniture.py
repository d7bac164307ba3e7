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


@_jit
def _bounded(free, dy, dx, limit, out):
    """AND into ``out``: each blocked pixel's run along (dy, dx) is at most ``limit`` and off the edge."""
    rows, cols = free.shape
    done = np.zeros((rows, cols), dtype=np.bool_)
    for r in range(rows):
        for c in range(cols):
            if free[r, c] or done[r, c]:
                continue
            y, x = r, c  # walk back to the start of the run
            while 0 <= y - dy < rows and 0 <= x - dx < cols and not free[y - dy, x - dx]:
                y -= dy
                x -= dx
            ok = 0 <= y - dy < rows and 0 <= x - dx < cols
            n = 0
            yy, xx = y, x
            while 0 <= yy < rows and 0 <= xx < cols and not free[yy, xx]:
                n += 1
                yy += dy
                xx += dx
            ok = ok and 0 <= yy < rows and 0 <= xx < cols and n <= limit
            yy, xx = y, x
            while 0 <= yy < rows and 0 <= xx < cols and not free[yy, xx]:
                done[yy, xx] = True
                if not ok:
                    out[yy, xx] = False
                yy += dy
                xx += dx


@_jit
def _assign(labels, cand, extent):
    """Give each piece of ``cand`` that spans at most ``extent`` and touches one room that room's label."""
    rows, cols = labels.shape
    out = labels.copy()
    seen = np.zeros((rows, cols), dtype=np.bool_)
    qr = np.empty(rows * cols if rows * cols < 1 << 16 else 1 << 16, dtype=np.int64)
    qc = np.empty_like(qr)
    for r0 in range(rows):
        for c0 in range(cols):
            if not cand[r0, c0] or seen[r0, c0]:
                continue
            # breadth-first search of the piece; the queue grows when needed
            seen[r0, c0] = True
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
                        elif cand[yy, xx] and not seen[yy, xx]:
                            seen[yy, xx] = True
                            if tail == qr.shape[0]:
                                qr = np.concatenate((qr, np.empty_like(qr)))
                                qc = np.concatenate((qc, np.empty_like(qc)))
                            qr[tail] = yy
                            qc[tail] = xx
                            tail += 1
            if rooms_seen == 1 and rmax - rmin < extent and cmax - cmin < extent:
                for j in range(tail):
                    out[qr[j], qc[j]] = room
    return out


def assign_furniture(labels, free, *, pixel_size, run_m=RUN_M, extent_m=EXTENT_M):
    """Room labels with the furniture of each room labelled as the room (see the module notes).

    Parameters
    ----------
    labels : ndarray of int32, shape (rows, cols)
        Room labels, 0 on blocked pixels.
    free : ndarray of bool, shape (rows, cols)
    pixel_size : float
        Side of a pixel in metres.

    Returns
    -------
    ndarray of int32, shape (rows, cols)
        ``labels`` with the furniture pixels labelled; ``labels`` is not changed.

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
    cand = ~free
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        _bounded(free, dy, dx, limit, cand)
    if not cand.any():
        return labels
    return _assign(labels, cand, max(1, int(round(extent_m / pixel_size))))
