"""The two rooms' border in a doorway drawn along the door line (behind :func:`indoortopo.rooms.segment_rooms`).

The watershed of the chessboard heights splits a doorway where the ascents
part, which is rarely the door: on the plateau of equal heights around an
opening the border zig-zags or runs diagonally, reaching up to a door's width
into either room.  A person draws the border along the door line, from one
wall end to the other.  :func:`straighten` does that after segmentation: for
each door, the pixels of its two rooms near the door line are given the
room on their side of the line.

Per door, with ``L`` the door line's length and ``R = L + 2`` pixels:

* the *side* of a pixel is the sign of the offset of its centre from the
  line (a centre on the line counts as the positive side);
* the room of a side is the one of the two with more pixels on that side
  within ``R`` of the line's midpoint; when both sides have the same room
  the door is left as it is;
* on each side, the pixels of the other room that are 8-connected, through
  such pixels on that side, to one within one pixel of the line are given
  the side's room, unless they reach farther than ``R`` from the midpoint
  (then the other room really extends there, and that side is left as it
  is).

Only free pixels of the door's two rooms change, so each room keeps the
pixels of the plan it had or gained, the rooms still partition what they
claimed and the doors (their rooms, lines and clearances) stay as they
are; the door pixels within ``R + 1`` of a changed door's midpoint are
found again.
"""

import numba as nb
import numpy as np

__all__ = []

_jit = nb.njit(cache=True, nogil=True)


@_jit
def _flood(labels, free, r0, c0, seen, qr, qc, mr, mc, nr, nc, ar, ac, ur, uc, length, radius,
           wrong, positive):
    """Pixels of room ``wrong`` on one side of the door line joined to it: their count, or -1 past ``radius``.

    The pixels are left in ``qr, qc``; ``seen`` (the window at ``r0, c0``)
    marks those visited.
    """
    h, w = seen.shape
    n = 0
    for r in range(h):
        for c in range(w):
            y, x = r + r0, c + c0
            if labels[y, x] != wrong or not free[y, x]:
                continue
            py, px = y + 0.5 - ar, x + 0.5 - ac
            s = py * nr + px * nc
            t = py * ur + px * uc
            if (s >= 0.0) == positive and abs(s) <= 1.0 and -0.5 <= t <= length + 0.5:
                seen[r, c] = 1
                qr[n] = y
                qc[n] = x
                n += 1
    head = 0
    while head < n:
        y, x = qr[head], qc[head]
        head += 1
        if (y + 0.5 - mr) ** 2 + (x + 0.5 - mc) ** 2 > radius * radius:
            return -1
        for dy in range(-1, 2):
            for dx in range(-1, 2):
                yy, xx = y + dy, x + dx
                r, c = yy - r0, xx - c0
                if r < 0 or c < 0 or r >= h or c >= w or seen[r, c]:
                    continue
                if labels[yy, xx] != wrong or not free[yy, xx]:
                    continue
                if ((yy + 0.5 - ar) * nr + (xx + 0.5 - ac) * nc >= 0.0) != positive:
                    continue
                seen[r, c] = 1
                qr[n] = yy
                qc[n] = xx
                n += 1
    return n


@_jit
def _window(shape, mr, mc, radius):
    """Rows and columns ``r0 .. r1 - 1, c0 .. c1 - 1`` within ``radius`` + 1 of (mr, mc), clipped."""
    r0 = max(0, int(np.floor(mr - radius)) - 1)
    c0 = max(0, int(np.floor(mc - radius)) - 1)
    r1 = min(shape[0], int(np.ceil(mr + radius)) + 2)
    c1 = min(shape[1], int(np.ceil(mc + radius)) + 2)
    return r0, c0, r1, c1


@_jit
def _straighten(labels, free, ends, room_a, room_b, gain, changed):
    """Relabel every door's doorway by the side of its line, in place (see the module notes)."""
    for d in range(ends.shape[0]):
        ar, ac = ends[d, 0, 0], ends[d, 0, 1]
        vr, vc = ends[d, 1, 0] - ar, ends[d, 1, 1] - ac
        length = np.hypot(vr, vc)
        if length < 1e-9:
            continue
        ur, uc = vr / length, vc / length
        nr, nc = -uc, ur
        mr, mc = ar + vr / 2, ac + vc / 2
        radius = length + 2.0
        a, b = room_a[d], room_b[d]
        r0, c0, r1, c1 = _window(labels.shape, mr, mc, radius)
        # which room is on which side: the majority of each half-disc
        na_pos = nb_pos = na_neg = nb_neg = 0
        for y in range(r0, r1):
            for x in range(c0, c1):
                lab = labels[y, x]
                if (lab != a and lab != b) or not free[y, x]:
                    continue
                py, px = y + 0.5, x + 0.5
                if (py - mr) ** 2 + (px - mc) ** 2 > radius * radius:
                    continue
                pos = (py - ar) * nr + (px - ac) * nc >= 0.0
                if lab == a:
                    if pos:
                        na_pos += 1
                    else:
                        na_neg += 1
                elif pos:
                    nb_pos += 1
                else:
                    nb_neg += 1
        if na_pos > nb_pos and nb_neg > na_neg:
            pos_room, neg_room = a, b
        elif nb_pos > na_pos and na_neg > nb_neg:
            pos_room, neg_room = b, a
        else:
            continue
        seen = np.zeros((r1 - r0, c1 - c0), dtype=np.uint8)
        qr = np.empty(seen.size, dtype=np.int64)
        qc = np.empty(seen.size, dtype=np.int64)
        for positive in (True, False):
            right, wrong = (pos_room, neg_room) if positive else (neg_room, pos_room)
            n = _flood(labels, free, r0, c0, seen, qr, qc, mr, mc, nr, nc, ar, ac, ur, uc,
                       length, radius, wrong, positive)
            if n <= 0:
                continue
            for j in range(n):
                labels[qr[j], qc[j]] = right
            gain[right - 1] += n
            gain[wrong - 1] -= n
            changed[d] = True


@_jit
def _border(labels, ends, room_a, room_b, which, start, out):
    """Door pixels (flat indices) near the midpoint of each door ``which[i]``; counts only when ``out`` is empty.

    A door pixel is a pixel of one of the door's rooms with an 8-neighbour
    of the other, within the window of :func:`_window` around the line's
    midpoint.  Door ``which[i]``'s pixels go to ``out[start[i]:]``.
    """
    rows, cols = labels.shape
    count = np.zeros(which.shape[0], dtype=np.int64)
    for i in range(which.shape[0]):
        d = which[i]
        mr = (ends[d, 0, 0] + ends[d, 1, 0]) / 2
        mc = (ends[d, 0, 1] + ends[d, 1, 1]) / 2
        radius = np.hypot(ends[d, 1, 0] - ends[d, 0, 0], ends[d, 1, 1] - ends[d, 0, 1]) + 2.0
        r0, c0, r1, c1 = _window(labels.shape, mr, mc, radius)
        a, b = room_a[d], room_b[d]
        for y in range(r0, r1):
            for x in range(c0, c1):
                lab = labels[y, x]
                if lab != a and lab != b:
                    continue
                other = b if lab == a else a
                hit = False
                for dy in range(-1, 2):
                    for dx in range(-1, 2):
                        yy, xx = y + dy, x + dx
                        if 0 <= yy < rows and 0 <= xx < cols and labels[yy, xx] == other:
                            hit = True
                if hit:
                    if out.shape[0]:
                        out[start[i] + count[i]] = y * cols + x
                    count[i] += 1
    return count


def straighten(labels, free, doors, count, *, in_place=False):
    """Room labels with every door's doorway split along its door line (see the module notes).

    Parameters
    ----------
    labels : ndarray of int32, shape (rows, cols)
        Room labels 1..n of the free pixels, 0 elsewhere.
    free : ndarray of bool, shape (rows, cols)
    doors : indoortopo.rooms.Doors
        The doors of ``labels``.
    count : int
        Number of rooms ``n``.
    in_place : bool, default False
        Relabel ``labels`` itself instead of a copy.

    Returns
    -------
    labels : ndarray of int32, shape (rows, cols)
        ``labels`` itself when no pixel changes (or ``in_place``), else a copy.
    gain : ndarray of int64, shape (n,)
        Pixels each room gained (negative: lost); they sum to zero.
    doors : Doors
        ``doors`` with the pixels (and so ``center`` and ``n_pixels``) of the
        changed doors found again.

    Examples
    --------
    The paper method splits a five pixels wide door in a wall two pixels
    thick diagonally; along the door line, the border runs straight down:

    >>> import numpy as np
    >>> from indoortopo import synthetic
    >>> from indoortopo.rooms import segment_rooms
    >>> plan = synthetic.two_rooms_and_door(room=(9, 7), wall=2, door=5)
    >>> rooms = segment_rooms(plan.free, method="paper")
    >>> rooms.doors.ends.tolist()
    [[[4.0, 9.5], [9.0, 9.5]]]
    >>> print("\\n".join("".join(str(v) for v in row[6:14]) for row in rooms.labels[3:10]))
    11100222
    11122222
    11122222
    11122222
    11122222
    11122222
    11100222
    """
    gain = np.zeros(count, dtype=np.int64)
    if doors.count == 0:
        return labels, gain, doors
    out = labels if in_place else labels.copy()
    changed = np.zeros(doors.count, dtype=np.bool_)
    free = np.ascontiguousarray(free, dtype=np.bool_)
    _straighten(out, free, doors.ends, doors.room_a, doors.room_b, gain, changed)
    if not changed.any():
        return labels, gain, doors
    return out, gain, _with_pixels(out, doors, np.flatnonzero(changed))


def _with_pixels(labels, doors, which):
    """``doors`` with the pixels of doors ``which`` near their lines found again in ``labels``."""
    from dataclasses import replace

    rows, cols = labels.shape
    count = _border(labels, doors.ends, doors.room_a, doors.room_b, which, np.zeros(0, np.int64),
                    np.zeros(0, np.int64))
    start = np.r_[0, np.cumsum(count)[:-1]].astype(np.int64)
    new = np.empty(int(count.sum()), dtype=np.int64)
    _border(labels, doors.ends, doors.room_a, doors.room_b, which, start, new)
    new_door = np.repeat(which, count)
    # old pixels of the changed doors outside their windows stay door pixels
    px, pd = doors.pixels, doors.pixel_door
    mid = doors.ends.mean(axis=1)
    radius = doors.length_pixels() + 2.0
    hit = np.zeros(doors.count, dtype=bool)
    hit[which] = True
    m = mid[pd]
    inside = ((px[:, 0] >= np.maximum(0, np.floor(m[:, 0] - radius[pd]) - 1))
              & (px[:, 0] < np.ceil(m[:, 0] + radius[pd]) + 2)
              & (px[:, 1] >= np.maximum(0, np.floor(m[:, 1] - radius[pd]) - 1))
              & (px[:, 1] < np.ceil(m[:, 1] + radius[pd]) + 2))
    keep = ~(hit[pd] & inside)
    door = np.r_[pd[keep], new_door]
    flat = np.r_[px[keep, 0] * cols + px[keep, 1], new]
    order = np.lexsort((flat, door))
    door, flat = door[order], flat[order]
    pixels = np.stack([flat // cols, flat % cols], axis=1).astype(np.int64)
    cnt = np.bincount(door, minlength=doors.count).astype(np.int64)
    with np.errstate(invalid="ignore", divide="ignore"):
        center = np.stack([np.bincount(door, pixels[:, 0], doors.count),
                           np.bincount(door, pixels[:, 1], doors.count)], axis=1) / cnt[:, None] + 0.5
    center = np.where(cnt[:, None] > 0, center, doors.center)
    return replace(doors, pixels=pixels, pixel_door=door.astype(np.int64), n_pixels=cnt, center=center)
