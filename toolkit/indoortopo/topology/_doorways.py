"""The two rooms' border in a doorway drawn along the door line (behind :func:`indoortopo.topology.rooms.segment_rooms`).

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

from ._kernels import _chord, _ray_exit

__all__ = []

_jit = nb.njit(cache=True, nogil=True)

#: A door line must have free space on both sides, this many times its length
#: deep from its midpoint (a chord across a room's corner has half its length).
DEEP = 0.6
#: A door line ends in walls: this many pixels blocked on past each end (not a speck).
SOLID = 3
#: The door line is moved across itself to the middle of the lines through the
#: opening at most this much longer (pixels): halfway through the wall.
CENTRE_TOL = 0.5


@_jit
def _deep(fp, y, x, th, t1, t2, w):
    """The chord through (y, x) at angle ``th`` (half-lengths t1, t2) has space ``DEEP * w`` on both sides."""
    uy, ux = np.sin(th), np.cos(th)
    my, mx = y + (t1 - t2) / 2 * uy, x + (t1 - t2) / 2 * ux
    lim = DEEP * w
    return _ray_exit(fp, my, mx, -ux, uy, lim) >= lim and _ray_exit(fp, my, mx, ux, -uy, lim) >= lim


@_jit
def _solid(fp, y, x, uy, ux, t):
    """``SOLID`` points one pixel apart past distance ``t`` along the ray from (y, x) are blocked."""
    rows, cols = fp.shape
    for k in range(SOLID):
        r = int(np.floor(y + (t + 0.5 + k) * uy)) + 1
        c = int(np.floor(x + (t + 0.5 + k) * ux)) + 1
        if 0 <= r < rows and 0 <= c < cols and fp[r, c]:
            return False
    return True


@_jit
def _door_chord(fp, y, x, th, best, strict):
    """Length and half-lengths of the chord through (y, x) at ``th`` if shorter than ``best`` and a door.

    A door chord (with ``strict``) ends in solid walls (:func:`_solid`) and
    has deep space on both sides (:func:`_deep`).  Returns ``best`` as the
    length otherwise.
    """
    w, t1, t2 = _chord(fp, y, x, th, best - 1e-9)
    if w >= best - 1e-9:
        return best, 0.0, 0.0
    if strict:
        uy, ux = np.sin(th), np.cos(th)
        if not (_solid(fp, y, x, uy, ux, t1) and _solid(fp, y, x, -uy, -ux, t2)
                and _deep(fp, y, x, th, t1, t2, w)):
            return best, 0.0, 0.0
    return w, t1, t2


@_jit
def _ridge(hp, y, x):
    """Pixel (y, x) of padded heights is a ridge: higher than a neighbour and not lower than the opposite one."""
    h = hp[y, x]
    if h == 0:
        return False
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a, b = hp[y - dy, x - dx], hp[y + dy, x + dx]
        if h >= a and h >= b and (h > a or h > b):
            return True
    return False


@_jit
def _shortest(fp, y, x, nangles, best, arg_y, arg_x, ang, strict):
    """The shortest door chord through (y, x) over ``nangles`` directions, if shorter than ``best``."""
    step = np.pi / nangles
    for k in range(nangles):
        th = step * k
        w, _, _ = _door_chord(fp, y, x, th, best, strict)
        if w < best:
            best, arg_y, arg_x, ang = w, y, x, th
    return best, arg_y, arg_x, ang


@_jit
def _short_at(fp, my, mx, ux, uy, off, th, w):
    """The chord at ``th`` through the point ``off`` across from (my, mx) is free and at most ``CENTRE_TOL`` longer."""
    qy, qx = my - off * ux, mx + off * uy
    if not fp[int(np.floor(qy)) + 1, int(np.floor(qx)) + 1]:
        return False
    return _chord(fp, qy, qx, th, w + CENTRE_TOL + 1e-9)[0] <= w + CENTRE_TOL


@_jit
def _centred(fp, y, x, th, w):
    """The midpoint of the chord through (y, x) at ``th``, moved across to the middle of those as short.

    The chords are tried half a pixel apart until one is longer, and the
    last step is halved eight times on each side; the middle is rounded to
    1/16 pixel.
    """
    uy, ux = np.sin(th), np.cos(th)
    _, t1, t2 = _chord(fp, y, x, th, 1e300)
    my, mx = y + (t1 - t2) / 2 * uy, x + (t1 - t2) / 2 * ux
    lo = hi = 0.0
    for sign in (1.0, -1.0):
        good = 0.0
        while abs(good) <= w + 1 and _short_at(fp, my, mx, ux, uy, good + sign * 0.5, th, w):
            good += sign * 0.5
        bad = good + sign * 0.5
        for _ in range(8):
            half = (good + bad) / 2
            if _short_at(fp, my, mx, ux, uy, half, th, w):
                good = half
            else:
                bad = half
        if sign > 0:
            hi = good
        else:
            lo = good
    # to 1/16 pixel: a wall's middle is on the grid (np.rint rounds as np.round, which compiles decimals too)
    off = np.rint((lo + hi) * 8) / 16
    if _short_at(fp, my, mx, ux, uy, off, th, w):
        return my - off * ux, mx + off * uy
    return my, mx


@_jit
def door_lines(fp, hp, cy, cx, start, box, nangles, ends, d0, d1):
    """The door line of doors ``d0:d1`` into ``ends``: the shortest chord of the free space across its opening.

    Parameters
    ----------
    fp : ndarray of uint8, shape (rows + 2, cols + 2)
        Padded free mask the chords are measured on.
    hp : ndarray, shape (rows + 2, cols + 2)
        Padded heights of the plan that was segmented.
    cy, cx : ndarray of float64
        Candidate points of door ``d``: ``cy[start[d]:start[d + 1]]``, ... (the
        pixel centres of its saddle).
    start : ndarray of int64, shape (d + 1,)
    box : ndarray of int64, shape (d, 4)
        Rows and columns ``row0, col0, row1, col1`` (inclusive) around the
        door's pixels whose ridge pixels (:func:`_ridge`) are candidates too;
        ``row1 < row0`` for none.
    nangles : int
        Directions tried in [0, pi) before the best is refined to 1/16 step.

    ends : ndarray of float64, shape (d, 2, 2), zeroed
        Gets the ends (row, col) of each line; zeros stay where no chord was found.
    d0, d1 : int
        The doors to do (the caller runs bands of them in threads, see :mod:`indoortopo.topology._bands`).

    Notes
    -----
    A chord is a segment of free space through a candidate whose ends touch
    blocked pixels; it counts only when both ends go on into solid wall
    (``SOLID`` pixels, not a speck) and with free space ``DEEP`` times its
    length deep on both sides of its midpoint (not the cut across a room's
    corner); when no chord does, the shortest through the saddle is taken.
    The shortest runs across the opening from wall end to wall end; it is
    moved along its normal to the middle of the parallel chords at most
    ``CENTRE_TOL`` longer, which is halfway through the wall.  The watershed
    border of a door often runs beside the opening, so its saddle pixels
    alone may miss it; the ridge pixels of the heights around the border
    include the middle of the opening.
    """
    step = np.pi / nangles
    for d in range(d0, d1):
        best, arg_y, arg_x, ang = 1e300, -1.0, -1.0, 0.0
        strict = np.bool_(True)  # a variable: a literal argument would compile a specialisation of its own
        for j in range(start[d], start[d + 1]):
            best, arg_y, arg_x, ang = _shortest(fp, cy[j], cx[j], nangles, best, arg_y, arg_x, ang, strict)
        for y in range(box[d, 0], box[d, 2] + 1):
            for x in range(box[d, 1], box[d, 3] + 1):
                if _ridge(hp, y + 1, x + 1):
                    best, arg_y, arg_x, ang = _shortest(fp, y + 0.5, x + 0.5, nangles, best, arg_y, arg_x,
                                                        ang, strict)
        strict = arg_y >= 0
        if not strict:  # no chord ends in walls with space on both sides: the saddle's shortest
            for j in range(start[d], start[d + 1]):
                best, arg_y, arg_x, ang = _shortest(fp, cy[j], cx[j], nangles, best, arg_y, arg_x, ang, strict)
        if arg_y < 0:
            continue
        bw, th = best, ang
        for k in range(-16, 17):
            t = ang + step * k / 16.0
            w, _, _ = _door_chord(fp, arg_y, arg_x, t, bw, strict)
            if w < bw:
                bw, th = w, t
        qy, qx = _centred(fp, arg_y, arg_x, th, bw)
        _, t1, t2 = _chord(fp, qy, qx, th, 1e300)
        uy, ux = np.sin(th), np.cos(th)
        ends[d, 0, 0] = qy - t2 * uy
        ends[d, 0, 1] = qx - t2 * ux
        ends[d, 1, 0] = qy + t1 * uy
        ends[d, 1, 1] = qx + t1 * ux


@_jit
def _flood(labels, free, hp, top, r0, c0, seen, qr, qc, mr, mc, nr, nc, ar, ac, ur, uc, length, radius,
           wrong, positive):
    """Pixels of room ``wrong`` on one side of the door line joined to it: their count.

    -1 when they reach past ``radius`` or above height ``top`` (padded
    heights ``hp``): then the room really extends there.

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
        if (y + 0.5 - mr) ** 2 + (x + 0.5 - mc) ** 2 > radius * radius or hp[y + 1, x + 1] > top:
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
def _count(mark, value, comp, q):
    """Number of 8-connected pieces of ``mark == value`` (``comp`` and ``q``: scratch of its size)."""
    h, w = mark.shape
    comp[:] = 0
    k = 0
    for r in range(h):
        for c in range(w):
            if mark[r, c] != value or comp[r, c]:
                continue
            k += 1
            comp[r, c] = 1
            q[0] = r * w + c
            n, head = 1, 0
            while head < n:
                y, x = divmod(q[head], w)
                head += 1
                for yy in range(max(0, y - 1), min(h, y + 2)):
                    for xx in range(max(0, x - 1), min(w, x + 2)):
                        if mark[yy, xx] == value and not comp[yy, xx]:
                            comp[yy, xx] = 1
                            q[n] = yy * w + xx
                            n += 1
    return k


@_jit
def _keeps_pieces(labels, qr, qc, n, wrong, right):
    """Moving pixels ``qr, qc`` (n) from room ``wrong`` to ``right`` splits neither and leaves no island.

    Checked in the box of the pixels grown by 3: ``wrong`` keeps its number
    of pieces there and ``right`` gains none.
    """
    r0, c0, r1, c1 = qr[0], qc[0], qr[0], qc[0]  # loops, not qr[:n].min(): that compiles numpy's reductions
    for j in range(1, n):
        r0, c0, r1, c1 = min(r0, qr[j]), min(c0, qc[j]), max(r1, qr[j]), max(c1, qc[j])
    r0, c0 = max(0, r0 - 3), max(0, c0 - 3)
    r1, c1 = min(labels.shape[0], r1 + 4), min(labels.shape[1], c1 + 4)
    mark = np.zeros((r1 - r0, c1 - c0), dtype=np.uint8)
    for y in range(r0, r1):
        for x in range(c0, c1):
            lab = labels[y, x]
            mark[y - r0, x - c0] = 1 if lab == wrong else 2 if lab == right else 0
    comp = np.zeros(mark.shape, dtype=np.uint8)
    q = np.empty(mark.size, dtype=np.int64)
    one, two = np.int64(1), np.int64(2)  # variables: each literal argument would compile a _count of its own
    k_wrong, k_right = _count(mark, one, comp, q), _count(mark, two, comp, q)
    for j in range(n):
        mark[qr[j] - r0, qc[j] - c0] = 2
    return _count(mark, one, comp, q) == k_wrong and _count(mark, two, comp, q) <= k_right


@_jit
def _straighten(labels, free, hp, ends, room_a, room_b, clearance, gain, changed):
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
            n = _flood(labels, free, hp, clearance[d], r0, c0, seen, qr, qc, mr, mc, nr, nc, ar, ac, ur, uc,
                       length, radius, wrong, positive)
            if n <= 0 or not _keeps_pieces(labels, qr, qc, n, wrong, right):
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


def straighten(labels, free, heights, doors, count, *, in_place=False):
    """Room labels with every door's doorway split along its door line (see the module notes).

    Parameters
    ----------
    labels : ndarray of int32, shape (rows, cols)
        Room labels 1..n of the free pixels, 0 elsewhere.
    free : ndarray of bool, shape (rows, cols)
    heights : ndarray, shape (rows + 2, cols + 2)
        Padded heights of the segmented plan (``Pyramid._padded``); no pixel
        above a door's clearance moves (the kernels stay in their rooms).
    doors : indoortopo.topology.rooms.Doors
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
    The watershed splits a door five pixels wide in a wall two pixels thick
    (columns 9 and 10) diagonally; the door line runs down the wall's
    middle, and so does the border:

    >>> import numpy as np
    >>> from indoortopo import synthetic
    >>> from indoortopo.topology.rooms import segment_rooms
    >>> plan = synthetic.two_rooms_and_door(room=(9, 7), wall=2, door=5)
    >>> rooms = segment_rooms(plan.free, method="paper")
    >>> rooms.doors.ends.tolist()
    [[[4.0, 10.0], [9.0, 10.0]]]
    >>> print("\\n".join("".join(str(v) for v in row[6:14]) for row in rooms.labels[3:10]))
    11100222
    11112222
    11112222
    11112222
    11112222
    11112222
    11100222
    >>> rooms.area.tolist()
    [68, 68]
    """
    none = np.zeros(count, dtype=np.int64)
    if doors.count == 0:
        return labels, none, doors
    free = np.ascontiguousarray(free, dtype=np.bool_)
    active = np.ones(doors.count, dtype=bool)
    # A move must never take a door away: where the two rooms of a door no
    # longer touch near its line (it can happen where doorways overlap), the
    # doors involved keep their watershed border and the rest is done again.
    for _ in range(4):
        idx = np.flatnonzero(active)
        out = labels.copy()
        gain = np.zeros(count, dtype=np.int64)
        sub = np.zeros(idx.size, dtype=np.bool_)
        _straighten(out, free, heights, doors.ends[idx], doors.room_a[idx], doors.room_b[idx],
                    doors.clearance[idx], gain, sub)
        changed = np.zeros(doors.count, dtype=bool)
        changed[idx] = sub
        if not changed.any():
            break
        new = _with_pixels(out, doors, np.flatnonzero(changed))
        lost = new.n_pixels == 0
        if not lost.any():
            if in_place:
                labels[...] = out
                out = labels
            return out, gain, new
        rooms = np.zeros(count + 1, dtype=bool)
        rooms[doors.room_a[lost]] = rooms[doors.room_b[lost]] = True
        active &= ~(lost | (changed & (rooms[doors.room_a] | rooms[doors.room_b])))
    return labels, none, doors


@_jit
def _borders(labels, px, a, b):
    """Whether each pixel ``px`` (m, 2) is in room ``a`` or ``b`` and has an 8-neighbour in the other."""
    rows, cols = labels.shape
    out = np.zeros(px.shape[0], dtype=np.bool_)
    for i in range(px.shape[0]):
        r, c = px[i, 0], px[i, 1]
        own = labels[r, c]
        if own != a[i] and own != b[i]:
            continue
        other = b[i] if own == a[i] else a[i]
        for y in range(max(0, r - 1), min(rows, r + 2)):
            for x in range(max(0, c - 1), min(cols, c + 2)):
                if labels[y, x] == other:
                    out[i] = True
    return out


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
    # the other pixels stay door pixels where they still border the door's other room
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
    keep = ~(hit[pd] & inside) & _borders(labels, px, doors.room_a[pd].astype(np.int64), doors.room_b[pd].astype(np.int64))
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
