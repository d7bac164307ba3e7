"""The fast furniture passes against a plain transcription of the algorithm they replace.

``_reference`` is the earlier implementation written out pixel by pixel in
Python: every blocked pixel walks its four runs (row, column, both
diagonals) to their ends, and the candidates are searched for pieces in
row-major order exactly as before, including the order-dependent way the
rooms around a piece are counted.  The kernels must give bit-identical
labels and ``added``.
"""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays

from indoortopo.topology import _furniture
from indoortopo import synthetic

DIRECTIONS = ((0, 1), (1, 0), (1, 1), (1, -1))


def _short(free, r, c, dy, dx, limit):
    """Whether the run of blocked pixels along (dy, dx) through (r, c) is at most ``limit`` long with two free ends."""
    rows, cols = free.shape
    n = 1
    for s in (1, -1):
        y, x = r + s * dy, c + s * dx
        while 0 <= y < rows and 0 <= x < cols and not free[y, x]:
            n += 1
            y, x = y + s * dy, x + s * dx
        if not (0 <= y < rows and 0 <= x < cols):
            return False  # the run reaches the image edge
    return n <= limit


def _reference_candidates(free, limit):
    """The candidate pixels in row-major order: blocked, all four runs short."""
    rows, cols = free.shape
    return [(r, c) for r in range(rows) for c in range(cols)
            if not free[r, c] and all(_short(free, r, c, dy, dx, limit) for dy, dx in DIRECTIONS)]


def _reference(labels, free, *, pixel_size, run_m=_furniture.RUN_M, extent_m=_furniture.EXTENT_M, count=None):
    """``assign_furniture`` as it was, written out in Python."""
    limit = max(1, int(round(run_m / pixel_size)))
    extent = max(1, int(round(extent_m / pixel_size)))
    rows, cols = free.shape
    seeds = _reference_candidates(free, limit)
    seen = set(seeds)
    n = int(labels.max()) if count is None else count
    added = np.zeros(n + 1, dtype=np.int64)
    out = labels.copy()
    for seed in seeds:
        if seed not in seen:
            continue
        seen.discard(seed)
        queue, head = [seed], 0
        room, rooms_seen = 0, 0
        while head < len(queue):
            y, x = queue[head]
            head += 1
            for dy in (-1, 0, 1):
                for dx in (-1, 0, 1):
                    yy, xx = y + dy, x + dx
                    if not (0 <= yy < rows and 0 <= xx < cols):
                        continue
                    lab = labels[yy, xx]
                    if lab != 0 and lab != room:  # counts changes of room: 1 only if all are the same room
                        rooms_seen += 1
                        room = lab
                    elif (yy, xx) in seen:
                        seen.discard((yy, xx))
                        queue.append((yy, xx))
        rr, cc = np.array(queue).T
        if rooms_seen == 1 and np.ptp(rr) < extent and np.ptp(cc) < extent:
            added[room] += len(queue)
            out[rr, cc] = room
    return out if count is None else (out, added[1:])


def _check(labels, free, **kwargs):
    """Run both on the same input; the results are identical and ``labels`` is unchanged."""
    before = labels.copy()
    got = _furniture.assign_furniture(labels, free, **kwargs)
    np.testing.assert_array_equal(labels, before)
    want = _reference(before, free, **kwargs)
    if kwargs.get("count") is None:
        got, want = (got,), (want,)
    for g, w in zip(got, want):
        assert g.dtype == w.dtype and g.shape == w.shape
        np.testing.assert_array_equal(g, w)
    # in place: the same result, written into the array given
    mine = before.copy()
    again = _furniture.assign_furniture(mine, free, in_place=True, **kwargs)
    again = again if kwargs.get("count") is None else again[0]
    np.testing.assert_array_equal(again, got[0])
    np.testing.assert_array_equal(mine, got[0])
    return got


@st.composite
def plans(draw):
    """A blocked/free mask (random pixels, boxes, lines, a margin or none) and room labels on the free pixels."""
    rows, cols = draw(st.integers(1, 24)), draw(st.integers(1, 24))
    density = draw(st.sampled_from([0.0, 0.1, 0.3, 0.6, 0.9]))
    seed = draw(st.integers(0, 2 ** 32 - 1))
    rng = np.random.default_rng(seed)
    blocked = rng.random((rows, cols)) < density
    for _ in range(draw(st.integers(0, 6))):  # boxes (furniture, wall pieces), often touching the edge
        r0, c0 = rng.integers(0, rows), rng.integers(0, cols)
        blocked[r0:r0 + rng.integers(1, 8), c0:c0 + rng.integers(1, 8)] = True
    for _ in range(draw(st.integers(0, 3))):  # diagonal lines
        r0, c0, n, dx = rng.integers(0, rows), rng.integers(0, cols), rng.integers(1, 12), rng.choice([-1, 1])
        for k in range(n):
            if 0 <= r0 + k < rows and 0 <= c0 + dx * k < cols:
                blocked[r0 + k, c0 + dx * k] = True
    if draw(st.booleans()):
        blocked[[0, -1], :] = blocked[:, [0, -1]] = True  # a closed outer wall
    free = ~blocked
    rooms = draw(st.integers(1, 4))
    how = draw(st.sampled_from(["bands", "blocks", "pixels"]))
    if how == "bands":
        labels = 1 + np.arange(cols)[None, :] * rooms // cols + 0 * np.arange(rows)[:, None]
    elif how == "blocks":
        labels = 1 + (np.arange(rows)[:, None] // 5 + np.arange(cols)[None, :] // 7) % rooms
    else:
        labels = rng.integers(1, rooms + 1, (rows, cols))
    labels = np.where(free, labels, 0).astype(np.int32)
    return labels, free


@settings(deadline=None, max_examples=100)
@given(plans(), st.sampled_from([0.25, 0.4, 0.5, 0.7, 1.0]), st.floats(0.2, 4.0), st.floats(0.2, 6.0),
       st.booleans())
def test_equal_to_the_reference(plan, pixel_size, run_m, extent_m, with_count):
    labels, free = plan
    count = int(labels.max()) + 1 if with_count else None  # one room more than drawn: it gains nothing
    _check(labels, free, pixel_size=pixel_size, run_m=run_m, extent_m=extent_m, count=count)


@settings(deadline=None, max_examples=100)
@given(arrays(bool, st.tuples(st.integers(1, 16), st.integers(1, 16))), st.integers(1, 6), st.integers(1, 8),
       st.integers(1, 3))
def test_equal_to_the_reference_on_random_masks(free, limit, extent, rooms):
    labels = np.where(free, 1 + np.arange(free.size).reshape(free.shape) % rooms, 0).astype(np.int32)
    _check(labels, free, pixel_size=1.0, run_m=limit, extent_m=extent, count=rooms)


@settings(deadline=None, max_examples=100)
@given(plans(), st.integers(1, 6), st.integers(1, 30))
def test_candidates_in_any_number_of_bands(plan, limit, chunks):
    _, free = plan
    cand = np.zeros(free.shape, dtype=bool)
    first, last = np.full((2, free.shape[0]), -5)
    total = _furniture.candidates(np.ascontiguousarray(free), limit, cand, first, last, chunks)
    want = _reference_candidates(free, limit)
    assert total == len(want)
    assert list(zip(*map(np.ndarray.tolist, np.nonzero(cand)))) == want
    for r in range(free.shape[0]):
        cols = [c for rr, c in want if rr == r]
        assert (first[r], last[r]) == ((cols[0], cols[-1] + 1) if cols else (free.shape[1], 0))


@pytest.mark.parametrize("kwargs", [dict(furniture=0.8), dict(furniture=0.5, noise=0.5, pillars=0.5), dict()])
def test_equal_on_office_plans(kwargs):
    from indoortopo.topology.rooms import segment_rooms

    free = synthetic.office_floor((120, 160), seed=4, pixel_size=0.1, **kwargs).free
    labels = segment_rooms(free, pixel_size=0.1).labels
    out, added = _check(labels, free, pixel_size=0.1, count=int(labels.max()))
    if kwargs:
        assert added.sum() > 0
    # the plan's own pixel size, and a coarser one (limits of a few pixels)
    _check(labels, free, pixel_size=0.25)
    _check(labels, free, pixel_size=0.5, run_m=1.0, extent_m=2.0, count=int(labels.max()))


def test_non_contiguous_inputs():
    free = synthetic.office_floor((120, 160), seed=5, pixel_size=0.1, furniture=0.8).free
    from indoortopo.topology.rooms import segment_rooms

    labels = segment_rooms(free, pixel_size=0.1).labels
    _check(np.asfortranarray(labels), np.asfortranarray(free), pixel_size=0.1)
    _check(labels[:, 3:-5], free[:, 3:-5], pixel_size=0.1)  # cols not a multiple of 8, strided rows
