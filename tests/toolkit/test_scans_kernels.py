"""The scan steps' compiled kernels against the numpy code they replaced (small random plans).

Each reference below is the step's former implementation, kept literally:
the kernels must give the same results, bit for bit.
"""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from indoortopo.topology import _scans


def outline_perimeter_numpy(labels, free, n):
    """The former :func:`_scans.outline_perimeter` (numpy passes over the box)."""
    out = np.zeros(n + 1, dtype=np.int64)
    rr, cc = np.nonzero(labels.any(axis=1))[0], np.nonzero(labels.any(axis=0))[0]
    if not rr.size:
        return out
    box = np.s_[max(0, rr[0] - 1):rr[-1] + 2, max(0, cc[0] - 1):cc[-1] + 2]
    lab = np.ascontiguousarray(labels[box], dtype=np.int32)
    blocked = ~np.asarray(free, dtype=bool)[box]
    comp, m = ndimage.label(blocked)
    rows, cols = lab.shape
    count = np.zeros(m + 1)
    total = np.zeros(m + 1)
    square = np.zeros(m + 1)
    for a, b in ((np.s_[1:, :], np.s_[:-1, :]), (np.s_[:-1, :], np.s_[1:, :]),
                 (np.s_[:, 1:], np.s_[:, :-1]), (np.s_[:, :-1], np.s_[:, 1:])):
        sel = blocked[a] & ~blocked[b]
        k = comp[a][sel]
        v = lab[b][sel].astype(np.float64)
        count += np.bincount(k, minlength=m + 1)
        total += np.bincount(k, weights=v, minlength=m + 1)
        square += np.bincount(k, weights=v * v, minlength=m + 1)
    edge = np.zeros(m + 1, dtype=bool)
    edge[np.r_[comp[0], comp[-1], comp[:, 0], comp[:, -1]]] = True
    hole = (count > 0) & (count * square == total * total) & (total > 0) & ~edge
    hole[0] = False
    owner = np.zeros(m + 1, dtype=np.int32)
    owner[hole] = np.rint(total[hole] / count[hole]).astype(np.int32)
    filled = np.where(comp > 0, owner[comp], lab)
    pad = np.pad(filled, 1)
    inner = np.ones(filled.shape, dtype=bool)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr or dc:
                inner &= pad[1 + dr:1 + dr + rows, 1 + dc:1 + dc + cols] == filled
    rim = (filled > 0) & ~inner
    return np.bincount(filled[rim], minlength=n + 1)[:n + 1].astype(np.int64)


def random_rooms(seed, shape, density, n_rooms):
    """A random free mask and room labels on it: blocks of rooms, some free pixels unlabelled."""
    rng = np.random.default_rng(seed)
    free = rng.random(shape) > density
    blocks = rng.integers(0, n_rooms + 1, size=(shape[0] // 4 + 1, shape[1] // 4 + 1))
    labels = np.kron(blocks, np.ones((4, 4), dtype=np.int64))[:shape[0], :shape[1]].astype(np.int32)
    labels[~free] = 0
    return free, labels


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), rows=st.integers(1, 30), cols=st.integers(1, 30),
       density=st.sampled_from([0.05, 0.2, 0.4, 0.7]), n_rooms=st.integers(0, 6))
def test_outline_perimeter_is_the_numpy_one(seed, rows, cols, density, n_rooms):
    free, labels = random_rooms(seed, (rows, cols), density, n_rooms)
    for n in (n_rooms, max(0, n_rooms - 2)):  # a smaller n drops the higher rooms, as bincount()[:n + 1] did
        np.testing.assert_array_equal(_scans.outline_perimeter(labels, free, n),
                                      outline_perimeter_numpy(labels, free, n))


def test_outline_perimeter_fills_clutter_in_a_room_not_at_its_wall():
    free = np.ones((12, 12), dtype=bool)
    free[0], free[-1], free[:, 0], free[:, -1] = False, False, False, False
    free[5:7, 5:7] = False  # clutter inside room 1
    labels = np.where(free, 1, 0).astype(np.int32)
    # the room is 10 x 10 inside the wall: its outline is its 36 border pixels, the clutter's rim is not
    np.testing.assert_array_equal(_scans.outline_perimeter(labels, free, 1), [0, 36])
    labels[1:11, 6:11] = np.where(free[1:11, 6:11], 2, 0)  # the clutter now borders rooms 1 and 2: a wall
    got = _scans.outline_perimeter(labels, free, 2)
    np.testing.assert_array_equal(got, outline_perimeter_numpy(labels, free, 2))
    assert got[1] > 20 and got[2] > 20


def ray_fragments_numpy(free, unknown, max_pixels):
    """The former :func:`_scans.ray_fragments` (component sizes by bincount, the small ones' pixels searched)."""
    comp, n = ndimage.label(free, structure=np.ones((3, 3), dtype=bool))
    size = np.bincount(comp.ravel(), minlength=n + 1)
    small = size <= max_pixels
    small[0] = False
    hit = np.zeros(n + 1, dtype=bool)
    for r, c in zip(*np.nonzero(small[comp])):
        if unknown[max(0, r - 1):r + 2, max(0, c - 1):c + 2].any():
            hit[comp[r, c]] = True
    return hit[comp]


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), rows=st.integers(1, 25), cols=st.integers(1, 25),
       density=st.sampled_from([0.3, 0.5, 0.7]), max_pixels=st.integers(0, 12))
def test_ray_fragments_is_the_numpy_one(seed, rows, cols, density, max_pixels):
    rng = np.random.default_rng(seed)
    free = rng.random((rows, cols)) > density
    unknown = ~free & (rng.random((rows, cols)) < 0.5)
    np.testing.assert_array_equal(_scans.ray_fragments(free, unknown, max_pixels),
                                  ray_fragments_numpy(free, unknown, max_pixels))


def test_ray_fragments_only_small_pieces_by_unknown_space():
    free = np.zeros((8, 12), dtype=bool)
    free[1:3, 1:3] = True  # 4 px next to unknown space: a fragment
    free[5:7, 1:3] = True  # 4 px, no unknown neighbour: kept
    free[1:7, 6:11] = True  # 30 px next to unknown space: too large
    unknown = np.zeros_like(free)
    unknown[0, 0] = unknown[0, 8] = True
    want = np.zeros_like(free)
    want[1:3, 1:3] = True
    np.testing.assert_array_equal(_scans.ray_fragments(free, unknown, 4), want)
    np.testing.assert_array_equal(_scans.ray_fragments(free, unknown, 3), np.zeros_like(free))


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), rows=st.integers(1, 40), cols=st.integers(1, 150),
       density=st.sampled_from([0.005, 0.05, 0.3]), gap=st.integers(0, 4), run=st.integers(1, 12))
def test_dotted_cols_are_the_rows_of_the_transposed_plan(seed, rows, cols, density, gap, run):
    # blocks of 64 columns that skip the rows with no occupied pixel in their band, against the row kernel
    rng = np.random.default_rng(seed)
    occ = rng.random((rows, cols)) < density
    free = ~occ & (rng.random((rows, cols)) < 0.8)
    got = np.zeros((rows, cols), dtype=bool)
    _scans._dotted_cols(occ, free, got, gap, run, 0.3)
    want = np.zeros((cols, rows), dtype=bool)
    _scans._dotted_rows(np.ascontiguousarray(occ.T), np.ascontiguousarray(free.T), want, gap, run, 0.3)
    np.testing.assert_array_equal(got, want.T)


def test_turn_codes_turns_each_mask():
    rng = np.random.default_rng(3)
    free = rng.random((30, 47)) < 0.5
    occupied = ~free & (rng.random((30, 47)) < 0.5)
    code = _scans.turn(free.view(np.uint8) | (occupied.view(np.uint8) << 1), 17.5)
    assert code.dtype == np.uint8
    np.testing.assert_array_equal(code == 1, _scans.turn(free, 17.5))
    np.testing.assert_array_equal(code == 2, _scans.turn(occupied, 17.5))
    assert _scans.turn(free, 17.5).dtype == np.bool_


def angle_sums_numpy(free):
    """The sums of :func:`_scans._angle_sums`, per row, from a literal loop over the non-uniform 3 x 3 blocks."""
    import math

    f = free.astype(np.float64)
    rows, cols = f.shape
    acc = np.zeros((rows, 3))
    for r in range(1, rows - 1):
        for c in range(1, cols - 1):
            block = f[r - 1:r + 2, c - 1:c + 2]
            if (block == block[1, 1]).all():
                continue
            gx = block[0, 2] + 2.0 * block[1, 2] + block[2, 2] - block[0, 0] - 2.0 * block[1, 0] - block[2, 0]
            gy = block[2, 0] + 2.0 * block[2, 1] + block[2, 2] - block[0, 0] - 2.0 * block[0, 1] - block[0, 2]
            w = math.hypot(gx, gy)
            if w > 0.0:
                t = 4.0 * math.atan2(gy, gx)
                acc[r] += (w * math.cos(t), w * math.sin(t), w)
    return acc


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), rows=st.integers(1, 20), cols=st.integers(1, 20),
       density=st.sampled_from([0.1, 0.5, 0.9]))
def test_angle_sums_skip_only_uniform_blocks(seed, rows, cols, density):
    free = np.random.default_rng(seed).random((rows, cols)) < density
    np.testing.assert_array_equal(_scans._angle_sums(free.view(np.uint8)), angle_sums_numpy(free))
