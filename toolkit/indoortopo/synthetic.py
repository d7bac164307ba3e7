"""Synthetic floorplans with known ground truth, for tests and benchmarks.

:func:`office_floor` draws a random office floor of any size: corridors,
rectangular rooms behind walls, doors, and optionally furniture, pillars and
sensor-like noise.  Sizes are given in metres and converted with
``pixel_size``, so the same call at a finer resolution gives the same building
with more pixels.  :func:`two_rooms_and_door` and :func:`corridor_loop` are
tiny fixed plans (pixel units) whose topology is known by construction.

Everything is a pure function of its arguments (a :class:`numpy.random.Generator`
seeded with ``seed``); nothing is read from or written to disk.
"""

import math
import numbers
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from .errors import ArgumentError

__all__ = ["sample_plan", "sample_transform", "sample_path", "SAMPLE_CRS", "SAMPLE_ORIGIN", "SyntheticPlan", "office_floor", "two_rooms_and_door", "corridor_loop", "offices_along_corridor"]

_EIGHT = np.ones((3, 3), dtype=bool)

#: Fraction of rooms that get a second door into a neighbouring room.
_EXTRA_DOOR_FRACTION = 0.2
#: Relative spread of door widths (uniform in 1 -+ this).
_DOOR_SPREAD = 0.2
#: Length of the blocks between cross corridors, in mean room sizes.
_BLOCK_ROOMS = (4.0, 8.0)
#: Noise: blocked specks per free pixel, flip probability per boundary pixel
#: (each side of a wall/free boundary), wall gaps per room, all times ``noise``.
_SPECK_DENSITY = 0.002
_RAGGED_FLIP = 0.1
_GAPS_PER_ROOM = 0.05
#: Widest wall gap opened by noise (exclusive), metres.
_GAP_MAX = 0.3


@dataclass(frozen=True, eq=False)
class SyntheticPlan:
    """A synthetic floorplan and its ground truth.

    Attributes
    ----------
    free : numpy.ndarray of bool, shape (rows, cols)
        True where walkable, after furniture, pillars and noise.  The plan
        border (one pixel at least) is always blocked.
    labels : numpy.ndarray of int32, shape (rows, cols)
        Ground-truth region of every free pixel: ``1 .. len(kinds)``; 0 exactly
        where ``free`` is False (walls, furniture, pillars, noise specks).
        Each label's pixels form one 8-connected region.
    kinds : tuple of str
        ``kinds[i - 1]`` is ``"room"`` or ``"corridor"`` for label ``i``.
    doors : numpy.ndarray of int64, shape (d, 4)
        One row per door cut through a wall: ``row0, col0, row1, col1``, the
        inclusive pixel bounds of the opening (across the whole wall
        thickness).  Wall gaps made by noise are not doors and are not listed.
    door_labels : numpy.ndarray of int64, shape (d, 2)
        The two regions each door joins: ``(label the door pixels carry,
        label on the other side)``.
    door_lines : numpy.ndarray of float64, shape (d, 2, 2)
        The true door line of each door: two (row, col) points in continuous
        pixel coordinates (pixel ``(r, c)`` covers ``[r, r + 1) x [c, c + 1)``,
        as :attr:`indoortopo.topology.rooms.Doors.ends`), from one wall end of the
        opening straight across to the other, halfway through the wall.
        Its length is the door's width in pixels.
    pixel_size : float
        Metres per pixel.
    seed : int
        Seed the plan was drawn with.

    Notes
    -----
    The arrays are read-only; copy them before editing.
    """

    free: np.ndarray
    labels: np.ndarray
    kinds: tuple
    doors: np.ndarray
    door_labels: np.ndarray
    pixel_size: float
    seed: int
    door_lines: np.ndarray

    @property
    def n_rooms(self):
        """Number of labels of kind ``"room"``."""
        return self.kinds.count("room")


# --------------------------------------------------------------------------
# argument checks


def _check_real(name, value, *, low=None, high=None, low_open=False):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ArgumentError(f"{name} must be a finite number, got {value!r}")
    value = float(value)
    if low is not None and (value <= low if low_open else value < low):
        op = ">" if low_open else ">="
        raise ArgumentError(f"{name} must be {op} {low}, got {value!r}")
    if high is not None and value > high:
        raise ArgumentError(f"{name} must be <= {high}, got {value!r}")
    return value


def _check_int(name, value, *, low):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ArgumentError(f"{name} must be an integer, got {value!r}")
    value = int(value)
    if value < low:
        raise ArgumentError(f"{name} must be >= {low}, got {value!r}")
    return value


def _check_pair(name, value, check):
    try:
        a, b = value
    except (TypeError, ValueError):
        raise ArgumentError(f"{name} must be a pair of numbers, got {value!r}") from None
    return check(f"{name}[0]", a), check(f"{name}[1]", b)


def _px(metres, pixel_size):
    """Metres to a whole number of pixels (at least 1)."""
    return max(1, int(round(metres / pixel_size)))


# --------------------------------------------------------------------------
# 1-D partitions


def _split(total, n, lo, hi, rng):
    """``n`` integer lengths summing to ``total``, each about uniform in [lo, hi].

    Lengths are drawn uniformly and then nudged (in proportion to their slack)
    until they sum to ``total``; they stay inside [lo, hi] (up to rounding)
    whenever ``n * lo <= total <= n * hi``, else all are scaled alike.
    """
    s = rng.uniform(lo, hi, n)
    d = total - s.sum()
    slack = hi - s if d > 0 else s - lo
    room = slack.sum()
    if room > 0 and room >= abs(d):
        s = s + d * slack / room
    else:
        s = s * (total / s.sum())
    edges = np.rint(np.concatenate(([0.0], np.cumsum(s)))).astype(np.int64)
    edges[-1] = total
    return np.diff(edges)


def _count(total, gap, lo, hi):
    """Number of segments in [lo, hi] with ``gap`` between them filling ``total``.

    Picks the count whose mean segment length is closest to ``(lo + hi) / 2``.
    """
    mean = 0.5 * (lo + hi)
    est = (total + gap) / (mean + gap)
    nmax = max(1, int((total + gap) // (lo + gap)))
    nmin = max(1, min(nmax, int(math.ceil((total + gap) / (hi + gap)))))
    cands = {min(max(n, nmin), nmax) for n in (int(math.floor(est)), int(math.ceil(est)))}
    return min(sorted(cands), key=lambda n: abs((total - (n - 1) * gap) / n - mean))


# --------------------------------------------------------------------------
# office floor


class _Builder:
    """Geometry of one office floor; ids: room i >= 0, corridor j -> -1 - j."""

    def __init__(self, rng, w, cw, lo, hi):
        self.rng, self.w, self.cw, self.lo, self.hi = rng, w, cw, lo, hi
        self.rooms = []  # (r0, r1, c0, c1), half-open interiors
        self.corridors = []  # (r0, r1, c0, c1)
        self.corr_ifaces = []  # per room: interfaces to corridors
        self.neighbours = []  # interfaces between two rooms
        # interface: (id_before, id_after, orient, f0, f1, a0, a1): orient "h" =
        # wall rows [f0, f1) along cols [a0, a1), "v" = wall cols [f0, f1)
        # along rows [a0, a1); "before" is the side with smaller indices.

    def corridor(self, r0, r1, c0, c1):
        self.corridors.append((r0, r1, c0, c1))
        return -len(self.corridors)

    def strip(self, r0, r1, c0, c1, *, above=None, below=None, left=None, right=None):
        """Split the band rows [r0, r1) x cols [c0, c1) into a row of rooms."""
        w = self.w
        n = _count(c1 - c0, w, self.lo, self.hi)
        widths = _split(c1 - c0 - (n - 1) * w, n, self.lo, self.hi, self.rng)
        ids = []
        c = c0
        for i, width in enumerate(widths):
            rid = len(self.rooms)
            e = c + int(width)
            self.rooms.append((r0, r1, c, e))
            ifs = []
            if above is not None:
                ifs.append((above, rid, "h", r0 - w, r0, c, e))
            if below is not None:
                ifs.append((rid, below, "h", r1, r1 + w, c, e))
            if i == 0 and left is not None:
                ifs.append((left, rid, "v", c - w, c, r0, r1))
            if i == n - 1 and right is not None:
                ifs.append((rid, right, "v", e, e + w, r0, r1))
            self.corr_ifaces.append(ifs)
            if i > 0:
                self.neighbours.append((rid - 1, rid, "v", c - w, c, r0, r1))
            ids.append(rid)
            c = e + w
        return ids


def _layout(rows, cols, w, cw, lo, hi, rng):
    """Corridors and rooms of a floor whose main corridors run along the columns."""
    b = _Builder(rng, w, cw, lo, hi)
    inner = rows - 2 * w
    # k main corridors; room rows: one along each outer wall, two (back to
    # back) between consecutive corridors, so 2k rows of depth in [lo, hi].
    # Consecutive main corridors are joined by cross corridors, at least one;
    # a floor too narrow for one gets a single main corridor.
    mean = 0.5 * (lo + hi)
    gap = cw + 2 * w
    narrow = cols - 2 * w < 2 * lo + gap
    best, k = None, 1
    while True:
        v = inner - k * (cw + 2 * w) - (k - 1) * w
        if k > 1 and (narrow or v < 2 * k * lo):
            break
        err = abs(v / (2 * k) - mean)
        if best is None or err < best[0]:
            best = (err, k, v)
        k += 1
    _, k, v = best
    depths = [int(d) for d in _split(v, 2 * k, lo, hi, rng)]
    # rows of the main corridors
    r = w + depths[0] + w
    main = []
    for i in range(k):
        main.append(b.corridor(r, r + cw, w, cols - w))
        r += cw + w
        if i < k - 1:
            r += depths[1 + 2 * i] + w + depths[2 + 2 * i] + w
    b.strip(w, w + depths[0], w, cols - w, below=main[0])
    blo, bhi = (f * mean for f in _BLOCK_ROOMS)
    for i in range(k - 1):
        t0 = b.corridors[-1 - main[i]][1] + w
        t1 = t0 + depths[1 + 2 * i]
        b0 = t1 + w
        b1 = b0 + depths[2 + 2 * i]
        # blocks separated by cross corridors running from corridor i to i + 1
        nb = max(2, _count(cols - 2 * w, gap, blo, bhi))
        span = cols - 2 * w - (nb - 1) * gap
        lengths = _split(span, nb, blo if span >= nb * blo else lo, bhi, rng)
        c = w
        left = None
        for j, length in enumerate(lengths):
            e = c + int(length)
            right = b.corridor(t0 - w, b1 + w, e + w, e + w + cw) if j < nb - 1 else None
            top = b.strip(t0, t1, c, e, above=main[i], left=left, right=right)
            bottom = b.strip(b0, b1, c, e, below=main[i + 1], left=left, right=right)
            for a in top:
                ac0, ac1 = b.rooms[a][2:]
                for d in bottom:
                    dc0, dc1 = b.rooms[d][2:]
                    o0, o1 = max(ac0, dc0), min(ac1, dc1)
                    if o1 > o0:
                        b.neighbours.append((a, d, "h", t1, b0, o0, o1))
            left = right
            c = e + w + cw + w
    last = b.corridors[-1 - main[-1]][1] + w
    b.strip(last, last + depths[-1], w, cols - w, above=main[-1])
    return b


def _door_rect(iface, width, margin, rng):
    """Inclusive (row0, col0, row1, col1) of an opening of ``width`` in a wall."""
    _, _, orient, f0, f1, a0, a1 = iface
    span = a1 - a0
    m = margin if span - 2 * margin >= 1 else 0
    width = max(1, min(width, span - 2 * m))
    p = int(rng.integers(a0 + m, a1 - m - width + 1))
    if orient == "h":
        return (f0, p, f1 - 1, p + width - 1)
    return (p, f0, p + width - 1, f1 - 1)


def _furnish(labels, rooms, room_doors, fraction, pixel_size, door_px, rng):
    """Block furniture boxes inside a ``fraction`` of the rooms (in place)."""
    n = len(rooms)
    chosen = np.sort(rng.choice(n, size=int(round(fraction * n)), replace=False))
    clear = max(2, _px(0.6, pixel_size))
    for i in chosen:
        r0, r1, c0, c1 = rooms[i]
        h, wd = r1 - r0, c1 - c0
        keep = np.zeros((h, wd), dtype=bool)  # in front of doors
        for dr0, dc0, dr1, dc1 in room_doors[i]:
            keep[
                max(0, dr0 - r0 - door_px) : max(0, dr1 - r0 + 1 + door_px),
                max(0, dc0 - c0 - door_px) : max(0, dc1 - c0 + 1 + door_px),
            ] = True
        occ = np.zeros((h, wd), dtype=bool)
        area = h * wd * pixel_size**2
        want = int(rng.integers(1, max(1, min(6, int(area // 10))) + 1))
        placed = 0
        for _ in range(3 * want):
            if placed == want:
                break
            bh = _px(rng.uniform(0.5, 1.5), pixel_size)
            bw = _px(rng.uniform(0.5, 1.5), pixel_size)
            y = int(rng.integers(0, max(1, h - bh + 1)))
            x = int(rng.integers(0, max(1, wd - bw + 1)))
            if bh > h - clear - 1 or bw > wd - clear - 1:
                continue
            # against a wall, or at least `clear` away from it
            if y < clear:
                y = 0
            elif h - (y + bh) < clear:
                y = h - bh
            if x < clear:
                x = 0
            elif wd - (x + bw) < clear:
                x = wd - bw
            if keep[y : y + bh, x : x + bw].any():
                continue
            if occ[max(0, y - clear) : y + bh + clear, max(0, x - clear) : x + bw + clear].any():
                continue
            occ[y : y + bh, x : x + bw] = True
            if ndimage.label(~occ, _EIGHT)[1] != 1:
                occ[y : y + bh, x : x + bw] = False
                continue
            placed += 1
        labels[r0:r1, c0:c1][occ] = 0


def _add_pillars(labels, corridors, fraction, pixel_size, rng):
    """Small square pillars in the middle of main corridors (in place)."""
    step = _px(7.5, pixel_size)
    clear = max(2, _px(0.6, pixel_size))
    for r0, r1, c0, c1 in corridors:
        n = max(0, (c1 - c0) // step)
        hits = rng.random(n) < fraction
        sizes = rng.uniform(0.3, 0.5, n)
        jitter = rng.integers(-(step // 4), step // 4 + 1, n)
        for i in np.flatnonzero(hits):
            p = _px(sizes[i], pixel_size)
            if (r1 - r0) - p < 2 * clear:
                continue
            y = r0 + ((r1 - r0) - p) // 2
            x = c0 + step // 2 + i * step + int(jitter[i]) - p // 2
            x = min(max(x, c0 + clear), c1 - clear - p)
            labels[y : y + p, x : x + p] = 0


def _windows(shape, flat, radius):
    """Row and column indices of the (2 radius + 1)^2 windows around ``flat``."""
    rows, cols = shape
    r, c = np.divmod(flat, cols)
    off = np.arange(-radius, radius + 1)
    rr = np.clip(r[:, None, None] + off[None, :, None], 0, rows - 1)
    cc = np.clip(c[:, None, None] + off[None, None, :], 0, cols - 1)
    return tuple(np.broadcast_arrays(rr, cc))


def _add_noise(labels, ifaces, noise, pixel_size, n_rooms, rng):
    """Wall gaps, ragged walls and specks (in place on ``labels``)."""
    rows, cols = labels.shape
    # 1. small gaps through walls (noise, so not listed as doors)
    max_gap = int(math.ceil(_GAP_MAX / pixel_size)) - 1
    n_gaps = int(rng.poisson(noise * _GAPS_PER_ROOM * n_rooms))
    if max_gap >= 1 and ifaces and n_gaps:
        for k in rng.integers(0, len(ifaces), n_gaps):
            lab_a, lab_b, orient, f0, f1, a0, a1 = ifaces[k]
            gw = int(rng.integers(1, max_gap + 1))
            if a1 - a0 < gw + 2:
                continue
            p = int(rng.integers(a0 + 1, a1 - gw))
            half = f0 + (f1 - f0 + 1) // 2
            # only through intact wall, with free space on both sides
            if orient == "h":
                if labels[f0:f1, p : p + gw].any() or not labels[[f0 - 1, f1], p : p + gw].all():
                    continue
                labels[f0:half, p : p + gw] = lab_a
                labels[half:f1, p : p + gw] = lab_b
            else:
                if labels[p : p + gw, f0:f1].any() or not labels[p : p + gw, [f0 - 1, f1]].all():
                    continue
                labels[p : p + gw, f0:half] = lab_a
                labels[p : p + gw, half:f1] = lab_b
    # 2. ragged walls: flip pixels on either side of each wall/free boundary
    free = labels > 0
    has_free = np.zeros_like(free)
    has_blocked = np.zeros_like(free)
    for dst, src in (
        ((slice(1, None),), (slice(None, -1),)),
        ((slice(None, -1),), (slice(1, None),)),
        ((slice(None), slice(1, None)), (slice(None), slice(None, -1))),
        ((slice(None), slice(None, -1)), (slice(None), slice(1, None))),
    ):
        has_free[dst] |= free[src]
        has_blocked[dst] |= ~free[src]
    bump = has_free & ~free
    bump[[0, -1], :] = False
    bump[:, [0, -1]] = False
    dent = has_blocked & free
    del has_free, has_blocked
    p = noise * _RAGGED_FLIP
    cand = np.flatnonzero(bump)
    cand = cand[rng.random(cand.size) < p]
    dents = np.flatnonzero(dent)
    dents = dents[rng.random(dents.size) < p]
    del bump, dent
    if cand.size:
        # free a wall pixel only when a single region lies within 2 pixels,
        # so that no wall is ever opened between two regions
        win = labels[_windows(labels.shape, cand, 2)].reshape(cand.size, -1)
        hi = win.max(axis=1)
        lo = np.where(win > 0, win, np.iinfo(np.int32).max).min(axis=1)
        ok = (hi > 0) & (hi == lo)
        new_labels = hi[ok]
        cand = cand[ok]
    flat = labels.reshape(-1)
    flat[dents] = 0
    if cand.size:
        # skip wall pixels whose free neighbours were all just dented
        near = (labels[_windows(labels.shape, cand, 1)] > 0).reshape(cand.size, -1).any(axis=1)
        flat[cand[near]] = new_labels[near]
    # 3. isolated specks where the 3x3 neighbourhood is all free
    n = int(rng.binomial(rows * cols, min(1.0, noise * _SPECK_DENSITY)))
    if n:
        specks = rng.integers(0, rows * cols, n)
        win = labels[_windows(labels.shape, specks, 1)].reshape(n, -1)
        flat[specks[(win > 0).all(axis=1)]] = 0


def _problems(labels):
    """Bounding boxes (slices) of extra free components and split labels."""
    bad = []
    comp, n = ndimage.label(labels > 0, _EIGHT)
    if n > 1:
        main = int(np.argmax(np.bincount(comp.reshape(-1))[1:])) + 1
        bad += [sl for j, sl in enumerate(ndimage.find_objects(comp), 1) if j != main]
    del comp
    for j, sl in enumerate(ndimage.find_objects(labels), 1):
        if sl is None:
            bad.append((slice(None), slice(None)))
        elif ndimage.label(labels[sl] == j, _EIGHT)[1] != 1:
            bad.append(sl)
    return bad


def _repair(labels, base, radius):
    """Undo noise near every disconnection until the plan is sound again."""
    rows, cols = labels.shape
    for it in range(6):
        bad = _problems(labels)
        if not bad:
            return
        grow = radius << it
        for rs, cs in bad:
            r0, r1, _ = rs.indices(rows)
            c0, c1, _ = cs.indices(cols)
            win = (slice(max(0, r0 - grow), r1 + grow), slice(max(0, c0 - grow), c1 + grow))
            labels[win] = base[win]
    labels[...] = base


def office_floor(
    shape=(600, 800),
    *,
    seed=0,
    pixel_size=0.05,
    room_size=(3.0, 7.0),
    corridor_width=2.0,
    door_width=0.9,
    wall_thickness=0.2,
    furniture=0.0,
    pillars=0.0,
    noise=0.0,
):
    """Draw a random office floor with ground-truth rooms, corridors and doors.

    Parameters
    ----------
    shape : tuple of int
        ``(rows, cols)`` of the raster.
    seed : int, optional
        Seed of the :class:`numpy.random.Generator`; equal arguments give
        identical plans.
    pixel_size : float, optional
        Metres per pixel.  All other sizes are in metres.
    room_size : tuple of float, optional
        ``(min, max)`` side length of a room, metres.
    corridor_width : float, optional
        Width of every corridor, metres.
    door_width : float, optional
        Mean door width, metres; each door varies by up to +-20 %.  Must be
        less than ``room_size[0]``.
    wall_thickness : float, optional
        Thickness of every wall, including the outer wall along the border.
    furniture : float, optional
        Fraction in [0, 1] of the rooms that get furniture: 1 to 6 blocked
        boxes of 0.5-1.5 m, kept clear of doors.
    pillars : float, optional
        Fraction in [0, 1] of the pillar slots (one per 7.5 m of each main
        corridor) that hold a 0.3-0.5 m square pillar in mid-corridor.
    noise : float, optional
        Strength in [0, 1] of sensor-like noise: blocked specks (about
        ``0.002 * noise`` per free pixel), ragged walls (each pixel on either
        side of a wall/free boundary flips with probability ``0.1 * noise``)
        and a few wall gaps narrower than 0.3 m (about ``0.05 * noise`` per
        room).

    Returns
    -------
    SyntheticPlan
        The plan; ``free.shape == shape``.

    Raises
    ------
    ArgumentError
        If an argument is out of range, or ``shape`` is too small for a
        corridor with a row of rooms on each side at this ``pixel_size``.

    Notes
    -----
    Layout.  Main corridors run along the longer side of the raster, spanning
    the floor between the outer walls.  One row of rooms lines each outer
    wall; between two consecutive main corridors lie two rows of rooms back
    to back, cut into blocks of about 4-8 room sizes by cross corridors that
    join the two main corridors.  Room depths and widths are drawn in
    ``room_size`` and nudged so that rooms tile each row exactly, with a wall
    of ``wall_thickness`` between any two spaces.  Each room has exactly one
    door into a corridor it touches; about 20 % of the rooms get a second door
    into a neighbouring room.  The free space is one 8-connected component,
    with or without furniture, pillars and noise.

    Ground truth.  Labels ``1 .. n_rooms`` are rooms (row by row), then come
    the corridors: each main corridor is one label (its crossings included),
    each cross-corridor segment between two main corridors is another.  The
    pixels of a door opening carry the label of the room it opens into; a
    door between two rooms carries the smaller of the two labels.  Labels are
    zero exactly where the final plan is blocked: furniture, pillars and
    specks are unlabelled, and pixels freed by noise take the label of the
    region they join (a wall gap is split across the wall between its two
    sides).  Noise that would disconnect the free space or a label's region
    is undone locally.

    With the defaults there are about ``0.75 * area / (5 m)**2`` rooms
    (corridors and walls take the rest of the area): a 200 m x 200 m floor,
    ``office_floor((4000, 4000))``, has about 1200 rooms, 90 corridor labels
    and 1400 doors; it takes about 0.1 s to draw, or 2 s with furniture,
    pillars and noise (mostly the connectivity checks).

    Examples
    --------
    >>> plan = office_floor((300, 400), seed=1, pixel_size=0.1)
    >>> plan.free.shape, plan.labels.dtype.name
    ((300, 400), 'int32')
    >>> bool(((plan.labels > 0) == plan.free).all())
    True
    >>> plan.kinds.count("corridor") >= 1 and plan.n_rooms == len(plan.kinds) - plan.kinds.count("corridor")
    True
    """
    try:
        rows, cols = shape
    except (TypeError, ValueError):
        raise ArgumentError(f"shape must be a pair (rows, cols), got {shape!r}") from None
    rows = _check_int("shape[0]", rows, low=1)
    cols = _check_int("shape[1]", cols, low=1)
    seed = _check_int("seed", seed, low=0)
    pixel_size = _check_real("pixel_size", pixel_size, low=0.0, low_open=True)
    room_lo, room_hi = _check_pair(
        "room_size", room_size, lambda n, v: _check_real(n, v, low=0.0, low_open=True)
    )
    if room_lo > room_hi:
        raise ArgumentError(f"room_size must be (min, max) with min <= max, got {room_size!r}")
    corridor_width = _check_real("corridor_width", corridor_width, low=0.0, low_open=True)
    door_width = _check_real("door_width", door_width, low=0.0, low_open=True)
    if door_width >= room_lo:
        raise ArgumentError(
            f"door_width ({door_width} m) must be less than room_size[0] ({room_lo} m); "
            "use narrower doors or larger rooms"
        )
    wall_thickness = _check_real("wall_thickness", wall_thickness, low=0.0, low_open=True)
    furniture = _check_real("furniture", furniture, low=0.0, high=1.0)
    pillars = _check_real("pillars", pillars, low=0.0, high=1.0)
    noise = _check_real("noise", noise, low=0.0, high=1.0)

    w = _px(wall_thickness, pixel_size)
    cw = _px(corridor_width, pixel_size)
    lo = _px(room_lo, pixel_size)
    hi = max(lo, _px(room_hi, pixel_size))
    if lo < 3:
        raise ArgumentError(
            f"pixel_size {pixel_size} m is too coarse for rooms of {room_lo} m "
            "(fewer than 3 pixels); use a smaller pixel_size or larger room_size"
        )
    short, long_ = sorted((rows, cols))
    need_short = 2 * lo + cw + 4 * w
    need_long = lo + 2 * w
    if short < need_short or long_ < need_long:
        raise ArgumentError(
            f"shape {tuple(shape)} is too small for one corridor with rooms on both sides "
            f"at pixel_size {pixel_size} m: the shorter side needs at least {need_short} "
            f"pixels and the longer at least {need_long}; use a larger shape or pixel_size"
        )

    rng = np.random.default_rng(seed)
    flip = rows > cols  # build with main corridors along the columns
    R, C = (cols, rows) if flip else (rows, cols)
    b = _layout(R, C, w, cw, lo, hi, rng)
    n_rooms = len(b.rooms)

    def lab(i):
        return i + 1 if i >= 0 else n_rooms - i

    labels = np.zeros((R, C), dtype=np.int32)
    for i, (r0, r1, c0, c1) in enumerate(b.rooms):
        labels[r0:r1, c0:c1] = i + 1
    for j, (r0, r1, c0, c1) in enumerate(b.corridors):
        labels[r0:r1, c0:c1] = n_rooms + j + 1

    # doors: one into a corridor for every room, then some between rooms
    margin = max(1, _px(0.1, pixel_size))
    widths = np.maximum(
        1, np.rint(door_width * rng.uniform(1 - _DOOR_SPREAD, 1 + _DOOR_SPREAD, 2 * n_rooms) / pixel_size)
    ).astype(np.int64)
    doors, door_labels, along = [], [], []
    room_doors = [[] for _ in range(n_rooms)]
    for i, ifs in enumerate(b.corr_ifaces):
        iface = ifs[int(rng.integers(len(ifs)))]
        rect = _door_rect(iface, int(widths[i]), margin, rng)
        other = iface[0] if iface[1] == i else iface[1]
        doors.append(rect)
        along.append(iface[2] == "h")
        door_labels.append((i + 1, lab(other)))
        room_doors[i].append(rect)
    adjacent = [[] for _ in range(n_rooms)]
    for k, (a, d, *_) in enumerate(b.neighbours):
        adjacent[a].append(k)
        adjacent[d].append(k)
    used = set()
    extra = rng.random(n_rooms) < _EXTRA_DOOR_FRACTION
    for i in np.flatnonzero(extra):
        ks = [k for k in adjacent[i] if k not in used]
        if not ks:
            continue
        k = ks[int(rng.integers(len(ks)))]
        used.add(k)
        a, d = b.neighbours[k][:2]
        rect = _door_rect(b.neighbours[k], int(widths[n_rooms + i]), margin, rng)
        doors.append(rect)
        along.append(b.neighbours[k][2] == "h")
        door_labels.append((min(a, d) + 1, max(a, d) + 1))
        room_doors[a].append(rect)
        room_doors[d].append(rect)
    for (r0, c0, r1, c1), (la, _) in zip(doors, door_labels):
        labels[r0 : r1 + 1, c0 : c1 + 1] = la

    if furniture > 0:
        _furnish(labels, b.rooms, room_doors, furniture, pixel_size, _px(door_width, pixel_size), rng)
    if pillars > 0:
        main = [c for c in b.corridors if c[2] == w and c[3] == C - w]
        _add_pillars(labels, main, pillars, pixel_size, rng)
    if noise > 0:
        base = labels.copy()
        ifaces = [
            (lab(f[0]), lab(f[1])) + tuple(f[2:])
            for f in (b.neighbours + [f for ifs in b.corr_ifaces for f in ifs])
        ]
        _add_noise(labels, ifaces, noise, pixel_size, n_rooms, rng)
        _repair(labels, base, w + 2)
        del base

    doors = np.array(doors, dtype=np.int64).reshape(-1, 4)
    door_labels = np.array(door_labels, dtype=np.int64).reshape(-1, 2)
    along = np.array(along, dtype=bool)
    if flip:
        labels = np.ascontiguousarray(labels.T)
        doors = doors[:, [1, 0, 3, 2]]
        along = ~along
    kinds = ("room",) * n_rooms + ("corridor",) * len(b.corridors)
    return _plan(labels, kinds, doors, door_labels, pixel_size, seed, along)


def _door_lines(doors, along):
    """True door lines (d, 2, 2) of openings ``doors`` (d, 4) through walls.

    ``along[i]`` is True when door ``i``'s wall runs along the columns (the
    opening spans columns ``col0 .. col1`` and the wall rows ``row0 .. row1``),
    False when it runs along the rows.  The line crosses the opening halfway
    through the wall, from edge to edge of the opening's pixels.
    """
    r0, c0, r1, c1 = (doors[:, k].astype(np.float64) for k in range(4))
    mid_r, mid_c = (r0 + r1 + 1) / 2, (c0 + c1 + 1) / 2
    start = np.stack([np.where(along, mid_r, r0), np.where(along, c0, mid_c)], axis=1)
    stop = np.stack([np.where(along, mid_r, r1 + 1), np.where(along, c1 + 1, mid_c)], axis=1)
    return np.stack([start, stop], axis=1).reshape(-1, 2, 2)


def _plan(labels, kinds, doors, door_labels, pixel_size, seed, along):
    free = labels > 0
    door_lines = _door_lines(doors, np.asarray(along, dtype=bool).reshape(-1))
    for a in (free, labels, doors, door_labels, door_lines):
        a.flags.writeable = False
    return SyntheticPlan(
        free=free,
        labels=labels,
        kinds=tuple(kinds),
        doors=doors,
        door_labels=door_labels,
        pixel_size=float(pixel_size),
        seed=int(seed),
        door_lines=door_lines,
    )


# --------------------------------------------------------------------------
# small fixtures


def two_rooms_and_door(*, room=(20, 30), wall=2, door=4):
    """Two equal rooms side by side, joined by one door in the shared wall.

    Parameters
    ----------
    room : tuple of int, optional
        ``(rows, cols)`` of each room's interior, pixels.
    wall : int, optional
        Wall thickness, pixels (outer wall and shared wall).
    door : int, optional
        Door width, pixels, at most ``room[0]``; the door is centred on the
        shared wall.

    Returns
    -------
    SyntheticPlan
        ``free.shape == (room[0] + 2 * wall, 2 * room[1] + 3 * wall)``; label 1
        is the left room (the door pixels included), label 2 the right room.
        ``pixel_size`` is 1.0 and ``seed`` 0.

    Notes
    -----
    Expected topology: two rooms, one door between them.  The door opening is
    rows ``wall + (room[0] - door) // 2`` onwards (``door`` rows) and the
    ``wall`` columns of the shared wall.

    Examples
    --------
    >>> plan = two_rooms_and_door(room=(4, 5), wall=1, door=2)
    >>> print("\\n".join("".join(str(v) for v in row) for row in plan.labels))
    0000000000000
    0111110222220
    0111111222220
    0111111222220
    0111110222220
    0000000000000
    >>> plan.doors.tolist(), plan.door_labels.tolist()
    ([[2, 6, 3, 6]], [[1, 2]])
    >>> plan.door_lines.tolist()  # from row 2 to row 4, halfway through column 6
    [[[2.0, 6.5], [4.0, 6.5]]]
    """
    rr, rc = _check_pair("room", room, lambda n, v: _check_int(n, v, low=1))
    wall = _check_int("wall", wall, low=1)
    door = _check_int("door", door, low=1)
    if door > rr:
        raise ArgumentError(f"door ({door}) must be at most room[0] ({rr}); use a narrower door")
    labels = np.zeros((rr + 2 * wall, 2 * rc + 3 * wall), dtype=np.int32)
    labels[wall : wall + rr, wall : wall + rc] = 1
    labels[wall : wall + rr, 2 * wall + rc : 2 * wall + 2 * rc] = 2
    d0 = wall + (rr - door) // 2
    labels[d0 : d0 + door, wall + rc : 2 * wall + rc] = 1
    doors = np.array([[d0, wall + rc, d0 + door - 1, 2 * wall + rc - 1]], dtype=np.int64)
    return _plan(labels, ("room", "room"), doors, np.array([[1, 2]], dtype=np.int64), 1.0, 0, [False])


def corridor_loop(*, n_corridors=2, room=(30, 20), corridor=6, length=40, wall=2, door=None):
    """Two rooms joined by one or two parallel corridors around a blocked block.

    Parameters
    ----------
    n_corridors : {1, 2}, optional
        2: corridors along the top and the bottom of the block (two routes
        between the rooms, the free space has one hole); 1: only the top one.
    room : tuple of int, optional
        ``(rows, cols)`` of each room's interior, pixels.  ``room[0]`` must
        exceed ``n_corridors * corridor``.
    corridor : int, optional
        Corridor width, pixels.
    length : int, optional
        Corridor length between the two rooms' walls, pixels.
    wall : int, optional
        Wall thickness, pixels.
    door : int, optional
        Width of the door at each corridor end, pixels, centred on the
        corridor; default the whole corridor width.

    Returns
    -------
    SyntheticPlan
        ``free.shape == (room[0] + 2 * wall, 2 * room[1] + length + 4 * wall)``.
        Label 1 is the left room, 2 the right room, 3 the top corridor and 4
        the bottom corridor (``n_corridors=2``).  Door pixels carry the room's
        label.  ``pixel_size`` is 1.0 and ``seed`` 0.

    Notes
    -----
    Expected topology: rooms 1 and 2 are each joined to every corridor by one
    door (doors listed as 1-3, 2-3, then 1-4, 2-4); with two corridors the
    region graph is the cycle 1-3-2-4-1, with one corridor the path 1-3-2.
    The top corridor occupies the room's first ``corridor`` rows and the
    bottom one its last ``corridor`` rows.

    Examples
    --------
    >>> plan = corridor_loop(n_corridors=2, room=(5, 2), corridor=2, length=3, wall=1)
    >>> print("\\n".join("".join(str(v) for v in row) for row in plan.labels))
    00000000000
    01113332220
    01113332220
    01100000220
    01114442220
    01114442220
    00000000000
    >>> plan.door_labels.tolist()
    [[1, 3], [2, 3], [1, 4], [2, 4]]
    """
    if isinstance(n_corridors, bool) or n_corridors not in (1, 2):
        raise ArgumentError(f"n_corridors must be 1 or 2, got {n_corridors!r}")
    n_corridors = int(n_corridors)
    rr, rc = _check_pair("room", room, lambda n, v: _check_int(n, v, low=1))
    corridor = _check_int("corridor", corridor, low=1)
    length = _check_int("length", length, low=1)
    wall = _check_int("wall", wall, low=1)
    door = corridor if door is None else _check_int("door", door, low=1)
    if door > corridor:
        raise ArgumentError(f"door ({door}) must be at most corridor ({corridor})")
    if rr <= n_corridors * corridor:
        raise ArgumentError(
            f"room[0] ({rr}) must exceed n_corridors * corridor ({n_corridors * corridor}) "
            "so that a blocked block separates the corridors; use taller rooms"
        )
    w = wall
    labels = np.zeros((rr + 2 * w, 2 * rc + length + 4 * w), dtype=np.int32)
    ca = 2 * w + rc  # first corridor column
    cb = ca + length  # first column of the right room's wall
    labels[w : w + rr, w : w + rc] = 1
    labels[w : w + rr, cb + w : cb + w + rc] = 2
    tops = [w, w + rr - corridor][:n_corridors]
    doors, door_labels = [], []
    for j, t in enumerate(tops):
        labels[t : t + corridor, ca:cb] = 3 + j
        d0 = t + (corridor - door) // 2
        for room_label, c0 in ((1, w + rc), (2, cb)):
            labels[d0 : d0 + door, c0 : c0 + w] = room_label
            doors.append((d0, c0, d0 + door - 1, c0 + w - 1))
            door_labels.append((room_label, 3 + j))
    kinds = ("room", "room") + ("corridor",) * n_corridors
    return _plan(
        labels,
        kinds,
        np.array(doors, dtype=np.int64),
        np.array(door_labels, dtype=np.int64),
        1.0,
        0,
        [False] * len(doors),
    )


#: The bundled sample: origin (upper-left corner) and CRS of its GeoTIFF.
SAMPLE_ORIGIN = (413000.0, 5318000.0)
SAMPLE_CRS = "EPSG:25832"  # ETRS89 / UTM zone 32N


def offices_along_corridor(n_offices=3):
    """A 2 m corridor with ``n_offices`` offices along its south side, at 0.1 m pixels.

    The corridor is rows 1..20 (columns 1..127 for three offices); office
    ``i`` (0-based) is rows 23..44, columns ``15 + 30 i`` to ``36 + 30 i``,
    entered by a 0.9 m door (rows 21..22, columns ``22 + 30 i`` to
    ``30 + 30 i``).  Walking east along the corridor the doors are on the
    right, in order.  The plan of the guidance tests and examples.

    Returns
    -------
    ndarray of bool, shape (50, 40 + 30 * n_offices)
        Free mask (pixel size 0.1 m).

    Examples
    --------
    >>> free = offices_along_corridor()
    >>> free.shape, bool(free[22, 26]), bool(free[22, 20])
    ((50, 130), True, False)
    """
    n = _check_int("n_offices", n_offices, low=1)
    free = np.zeros((50, 40 + 30 * n), bool)
    free[1:21, 1:-2] = True
    for i in range(n):
        c0 = 15 + 30 * i
        free[23:45, c0:c0 + 22] = True
        free[21:23, c0 + 7:c0 + 16] = True
    return free


def sample_plan():
    """The synthetic office floor of the bundled sample (30 m x 45 m at 5 cm).

    ``scripts/make_sample.py`` writes it as ``indoortopo/data/sample_floor.tif``
    with the transform of :func:`sample_transform` in :data:`SAMPLE_CRS`.
    """
    return office_floor((600, 900), seed=7, pixel_size=0.05)


def sample_transform():
    """Affine transform of the bundled sample (5 cm pixels, north up)."""
    from affine import Affine
    x0, y0 = SAMPLE_ORIGIN
    return Affine(0.05, 0.0, x0, 0.0, -0.05, y0)


def sample_path():
    """Path of the bundled sample GeoTIFF."""
    from pathlib import Path
    return Path(__file__).with_name("data") / "sample_floor.tif"
