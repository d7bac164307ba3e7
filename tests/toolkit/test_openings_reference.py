"""The fast chord search of ``_openings.cut_openings`` against a plain transcription of the first one.

The reference below is the search as it was first written (walls labelled
in full, columns searched as the rows of the transposed mask with their own
prefix sums), in plain Python: ``cut_openings`` must give the same cut and
the same chords, in the same order.
"""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays
from scipy import ndimage

from indoortopo.topology import _openings, _runs
from indoortopo import synthetic


def _walls(free, min_pixels):
    """True on the blocked pixels that are walls: 8-connected blocked components on the edge or >= min_pixels."""
    lab, n = ndimage.label(~free, structure=np.ones((3, 3), dtype=bool))
    area = np.bincount(lab.ravel(), minlength=n + 1)
    wall = area >= min_pixels
    wall[np.unique(np.r_[lab[0], lab[-1], lab[:, 0], lab[:, -1]])] = True
    return wall[lab]


def _ref_accept(f, pre, y, x1, x2, reach, depth, beyond, front):
    rows, cols = f.shape

    def all_free(yy, a, b):
        a, b = max(a, 0), min(b, cols)
        return a < b and int(pre[yy, b]) - int(pre[yy, a]) == b - a

    def share(yy, a, b):
        return (int(pre[yy, b]) - int(pre[yy, a])) / max(b - a, 1)

    n = x2 - x1 + 1
    for side in (-1, 1):
        if not all(any(0 <= y + side * k < rows and f[y + side * k, jx] for k in range(1, reach + 1))
                   for jx in (x1 - 1, x2 + 1)):
            continue
        far = max(reach, int(beyond * n))
        if not all(0 <= y + side * k < rows and all_free(y + side * k, x1 - far, x1)
                   and all_free(y + side * k, x2 + 1, x2 + 1 + far) and share(y + side * k, x1, x2 + 1) > 0.9
                   for k in range(reach + 1, reach + 1 + max(1, int(front * n)))):
            continue
        for d in range(1, 4 * n):
            y2 = y - side * d
            if not 0 <= y2 < rows:
                break
            if share(y2, x1, x2 + 1) < 0.3:
                if d > depth * n:
                    return True
                break
            if all_free(y2, x1 - reach, x1) and all_free(y2, x2 + 1, x2 + 1 + reach):
                if d <= reach:
                    return True
                break
    return False


def _ref_chords(f, wall, lmin, lmax, reach, depth):
    """Accepted chords along the rows of ``f`` (``wall`` in the same orientation), in scan order."""
    pre = np.zeros((f.shape[0], f.shape[1] + 1), dtype=np.int64)
    pre[:, 1:] = np.cumsum(f, axis=1)
    out = []
    for y in range(f.shape[0]):
        edges = np.flatnonzero(np.diff(np.r_[0, f[y].astype(np.int8), 0]))
        for x1, x in zip(edges[::2], edges[1::2]):
            x2 = x - 1
            n = x2 - x1 + 1
            if n < lmin or n > lmax or x1 == 0 or x2 == f.shape[1] - 1:
                continue
            if wall[y, x1 - 1] and wall[y, x2 + 1] and _ref_accept(
                    f, pre, y, x1, x2, reach, depth, _openings.BEYOND, _openings.FRONT):
                out.append((y, x1, x2))
    return out


def _ref_shortest(chords, reach):
    keep = []
    for i, (y, a1, a2) in enumerate(chords):
        keep.append(not any(
            j != i and abs(yj - y) <= reach and b2 >= a1 and b1 <= a2
            and (b2 - b1 < a2 - a1 or (b2 - b1 == a2 - a1 and j < i))
            for j, (yj, b1, b2) in enumerate(chords)))
    return [c for c, k in zip(chords, keep) if k]


def reference_cut_openings(free, pixel_size, min_width_m=_openings.MIN_WIDTH_M, max_width_m=_openings.MAX_WIDTH_M,
                           reach_m=_openings.REACH_M, wall_area_m2=_openings.WALL_AREA_M2, depth=_openings.DEPTH):
    """``cut_openings`` as first written, in plain Python (slow)."""
    free = np.asarray(free, dtype=bool)
    lmin = max(2, int(round(min_width_m / pixel_size)))
    lmax = max(lmin, int(round(max_width_m / pixel_size)))
    reach = max(1, int(round(reach_m / pixel_size)))
    wall = _walls(free, max(1, int(round(wall_area_m2 / pixel_size ** 2))))
    rows = []
    for vertical, f, w in ((0, free, wall), (1, free.T.copy(), wall.T.copy())):
        rows += [(vertical,) + c for c in _ref_shortest(_ref_chords(f, w, lmin, lmax, reach, depth), reach)]
    chords = np.array(rows, dtype=np.int64).reshape(-1, 4)
    cut = free.copy()
    rr, cc = _openings.virtual_walls(chords)
    cut[rr, cc] = False
    return cut, chords


def assert_same(free, pixel_size, **kw):
    cut, chords = _openings.cut_openings(free, pixel_size=pixel_size, **kw)
    ref_cut, ref_chords = reference_cut_openings(free, pixel_size, **kw)
    assert chords.dtype == np.int64 and chords.shape[1] == 4
    np.testing.assert_array_equal(chords, ref_chords)
    np.testing.assert_array_equal(cut, ref_cut)
    return chords


@st.composite
def walled_plans(draw):
    """A blocked frame with random wall rectangles, free rooms carved in them, gaps and specks."""
    rows, cols = draw(st.integers(3, 70)), draw(st.integers(3, 70))
    free = np.ones((rows, cols), dtype=bool)
    if draw(st.booleans()):
        free[[0, -1]] = free[:, [0, -1]] = False
    boxes = st.tuples(st.integers(0, rows - 1), st.integers(0, cols - 1), st.integers(1, 40), st.integers(1, 40))
    for r, c, h, w in draw(st.lists(boxes, max_size=8)):  # walls
        free[r:r + h, c:c + w] = False
    for r, c, h, w in draw(st.lists(boxes, max_size=8)):  # rooms, doors and gaps
        free[r:r + h, c:c + w] = True
    for r, c, h, w in draw(st.lists(boxes, max_size=6)):  # thin walls
        if h < w:
            free[r, c:c + w] = False
        else:
            free[r:r + h, c] = False
    flips = draw(st.lists(st.tuples(st.integers(0, rows - 1), st.integers(0, cols - 1)), max_size=20))
    for r, c in flips:  # specks and holes
        free[r, c] = not free[r, c]
    return free


@st.composite
def cubicle_plans(draw):
    """Corridors with rows of cubicles and rooms along them, open or with doors, and some noise."""
    rows, cols = draw(st.integers(10, 60)), draw(st.integers(10, 60))
    free = np.zeros((rows, cols), dtype=bool)
    r = draw(st.integers(1, rows // 2))
    width = draw(st.integers(2, 14))
    free[r:r + width, 1:cols - 1] = True  # the corridor
    for side in (-1, 1):
        depth = draw(st.integers(0, 16))
        if side < 0:
            top, bottom = max(r - depth - 1, 1), r - 1  # the front wall is row r - 1
        else:
            top, bottom = r + width + 1, min(r + width + 1 + depth, rows - 1)
        front = r - 1 if side < 0 else r + width
        c = 1
        while c < cols - 1:
            w = draw(st.integers(2, 16))
            inner = slice(c, min(c + w, cols - 1))
            free[top:bottom, inner] = True
            a = draw(st.integers(c - 1, c + w))  # the opening in the front wall: columns a..b
            b = draw(st.integers(a, c + w + 1))
            if 0 <= front < rows:
                free[front, max(a, 1):min(b + 1, cols - 1)] = True
            c += w + draw(st.integers(1, 2))  # the wall between two cubicles
    flips = draw(st.lists(st.tuples(st.integers(0, rows - 1), st.integers(0, cols - 1)), max_size=10))
    for y, x in flips:  # specks, furniture and holes
        free[y, x] = not free[y, x]
    boxes = st.tuples(st.integers(0, rows - 1), st.integers(0, cols - 1), st.integers(1, 4), st.integers(1, 4))
    for y, x, h, w in draw(st.lists(boxes, max_size=3)):
        free[y:y + h, x:x + w] = draw(st.booleans())
    return free.T.copy() if draw(st.booleans()) else free


@settings(deadline=None, max_examples=100)
@given(cubicle_plans(), st.integers(2, 6), st.integers(0, 10), st.integers(1, 3), st.sampled_from([0.0, 0.5, 0.9, 2.0]),
       st.sampled_from([1.0, 2.0, 5.0]))
def test_cubicles_give_the_reference_chords(free, lmin, extra, reach, depth, wall_area):
    # sizes in pixels at 1 m per pixel
    assert_same(free, 1.0, min_width_m=lmin, max_width_m=lmin + extra, reach_m=reach, wall_area_m2=wall_area,
                depth=depth)


@settings(deadline=None, max_examples=100)
@given(walled_plans(), st.sampled_from([0.05, 0.1, 0.2, 0.25]), st.sampled_from([0.02, 0.1, 0.5, 1.0]),
       st.booleans())
def test_random_plans_give_the_reference_chords(free, pixel_size, wall_area_m2, transpose):
    # at 0.1-0.25 m per pixel the widths are 2-15 pixels, the reach 1-4 and the walls 1-100 pixels
    if transpose:
        free = free.T.copy()
    assert_same(free, pixel_size, wall_area_m2=wall_area_m2)


@settings(deadline=None, max_examples=100)
@given(walled_plans(), st.integers(2, 6), st.integers(0, 10), st.integers(1, 3), st.sampled_from([0.0, 0.5, 0.9, 2.0]))
def test_random_plans_and_sizes_give_the_reference_chords(free, lmin, extra, reach, depth):
    # sizes in pixels at 1 m per pixel: chords of lmin..lmin + extra pixels, walls of at least 2 pixels
    assert_same(free, 1.0, min_width_m=lmin, max_width_m=lmin + extra, reach_m=reach, wall_area_m2=2.0,
                depth=depth)


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("options", [{}, {"furniture": 1.0}, {"furniture": 0.5, "pillars": 1.0, "noise": 1.0}])
@pytest.mark.parametrize("shape", [(300, 400), (420, 260)])
def test_office_plans_give_the_reference_chords(seed, options, shape):
    free = synthetic.office_floor(shape, seed=seed, **options).free
    chords = assert_same(free, 0.05)
    if not options and shape == (300, 400):
        assert len(chords)  # the test is not empty


def test_office_plan_at_a_coarser_resolution_gives_the_reference_chords():
    free = synthetic.office_floor((240, 320), seed=4, pixel_size=0.1, furniture=1.0, noise=0.5).free
    assert_same(free, 0.1)


@settings(deadline=None, max_examples=100)
@given(arrays(bool, st.tuples(st.integers(1, 40), st.integers(1, 40)), elements=st.booleans()),
       st.integers(0, 30))
def test_walls_from_runs_are_the_large_blocked_components(free, limit):
    ys, xs = np.nonzero(~free)
    expected = _walls(free, limit + 1)[ys, xs]
    got = _runs.components(free, False).large_at(ys, xs, limit, keep_edge=True)
    np.testing.assert_array_equal(got, expected)


@settings(deadline=None, max_examples=100)
@given(arrays(bool, st.tuples(st.integers(1, 40), st.integers(1, 40))), st.integers(0, 7))
def test_transposed_words(free, offset):
    raw = np.zeros(free.size + offset, dtype=np.uint8)  # also masks that do not start on a word
    mask = raw[offset:].view(bool).reshape(free.shape)
    mask[:] = free
    flat, words, stride = _openings._transposed(mask)
    assert stride % 8 == 0 and stride >= free.shape[0]
    np.testing.assert_array_equal(flat.reshape(free.shape[1], stride)[:, :free.shape[0]].view(bool), free.T)
