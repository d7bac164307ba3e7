"""The compiled passes of the component tree against plain transcriptions.

The kernels are tuned for speed (vectorised row passes, bands of rows in
parallel, unsigned indices, segments of constant height step, slopes
remembered from the row above); the references below are the
straightforward sequential algorithms they replace, and both must agree bit
for bit:

* ``_kernels.kernel_basins``: labels, kernel numbering, heights, sizes and
  representative pixels (ties between pixels equally near a kernel's
  centroid go to the first one in the breadth-first order of the kernel);
* ``_kernels.basin_tables``: the histogram of (basin, height) entries with
  their bounding boxes and the list of basin boundary pairs, whatever the
  number of bands and the room for pairs (a band that runs out of room
  takes the pairs from a pass of their own);
* ``tree._contacts`` against a dictionary of the highest level per contact,
  and ``_kernels.group_pixels`` against a search for the 8-connected pieces
  of each key's pixels.
"""

from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from indoortopo.topology import _kernels, tree
from indoortopo import synthetic
from indoortopo.topology.pyramid import contraction_pyramid

FLAT = 8


def _reference_basins(hp):
    rows, cols = hp.shape
    hf = hp.ravel().astype(np.int64)
    n = rows * cols
    off = [-cols, -cols + 1, 1, cols + 1, cols, cols - 1, -1, -cols - 1]
    code = np.full(n, 9, dtype=np.int64)
    flat = []
    for r in range(1, rows - 1):
        for c in range(1, cols - 1):
            i = r * cols + c
            v = hf[i]
            if v == 0:
                continue
            k = next((k for k in range(8) if hf[i + off[k]] > v), FLAT)
            code[i] = k
            if k == FLAT:
                flat.append(i)
    labels = np.zeros(n, dtype=np.int32)
    seeds = []
    for i in flat:
        for k in range(8):
            q = i + off[k]
            if code[q] < FLAT and hf[q] == hf[i]:
                seeds.append((i, k))
                break
    queue = deque()
    for i, k in seeds:
        code[i] = k
        queue.append(i)
    while queue:
        i = queue.popleft()
        for k in range(8):
            q = i + off[k]
            if code[q] == FLAT and hf[q] == hf[i]:
                code[q] = (k + 4) % 8
                queue.append(q)
    heights, sizes, reps = [], [], []
    for i0 in flat:
        if code[i0] != FLAT or labels[i0] != 0:
            continue
        nk = len(heights) + 1
        labels[i0] = nk
        order = [i0]
        head = 0
        while head < len(order):
            i = order[head]
            head += 1
            for k in range(8):
                q = i + off[k]
                if code[q] == FLAT and labels[q] == 0 and hf[q] == hf[i0]:
                    labels[q] = nk
                    order.append(q)
        mr = sum(q // cols for q in order) / len(order)
        mc = sum(q % cols for q in order) / len(order)
        best, arg = 1e300, order[0]
        for q in order:
            d = (q // cols - mr) ** 2 + (q % cols - mc) ** 2
            if d < best:
                best, arg = d, q
        heights.append(hf[i0])
        sizes.append(len(order))
        reps.append((arg // cols, arg % cols))
    for i0 in range(n):
        if labels[i0] != 0 or code[i0] == 9:
            continue
        chain = []
        i = i0
        while labels[i] == 0:
            chain.append(i)
            i += off[code[i]]
        labels[chain] = labels[i]
    return (labels.reshape(rows, cols), np.array(heights, dtype=np.int32),
            np.array(sizes, dtype=np.int64), np.array(reps, dtype=np.int64).reshape(-1, 2))


def _assert_same_basins(free):
    hp = contraction_pyramid(free)._padded
    got = _kernels.kernel_basins(hp)
    ref = _reference_basins(hp)
    for g, r in zip(got, ref):
        assert g.dtype == r.dtype
        np.testing.assert_array_equal(g, r)



# forward neighbours E, SW, S, SE as (row, col) steps
_FWD = [(0, 1), (1, -1), (1, 0), (1, 1)]


def _reference_tables(lp, hp, offset):
    rows, cols = lp.shape
    ne = int(offset[-1])
    table = np.empty((5, ne), dtype=np.int64)
    table[0] = 0
    table[1] = rows
    table[2] = cols
    table[3] = -1
    table[4] = -1
    rr, cc = np.nonzero(lp)
    e = offset[lp[rr, cc] - 1] + hp[rr, cc] - 1
    np.add.at(table[0], e, 1)
    np.minimum.at(table[1], e, rr)
    np.minimum.at(table[2], e, cc)
    np.maximum.at(table[3], e, rr)
    np.maximum.at(table[4], e, cc)
    found = []  # (first pixel, direction, p, q)
    for k, (dr, dc) in enumerate(_FWD):
        la = lp[1:-1, 1:-1]
        lb = lp[1 + dr:rows - 1 + dr, 1 + dc:cols - 1 + dc]
        r, c = np.nonzero((la != 0) & (lb != 0) & (la != lb))
        i = (r + 1) * cols + (c + 1)
        j = (r + 1 + dr) * cols + (c + 1 + dc)
        small = la[r, c] < lb[r, c]
        found.append((i, np.full(i.size, k), np.where(small, i, j), np.where(small, j, i)))
    first, k, p, q = (np.concatenate(x).astype(np.int64) for x in zip(*found))
    order = np.argsort(first * 4 + k)
    p, q = p[order], q[order]
    lf, hf = lp.ravel(), hp.ravel()
    return table, lf[p], lf[q], np.minimum(hf[p], hf[q]), p, q


def _inputs(free):
    hp = contraction_pyramid(free)._padded
    lab, kh, _, _ = _kernels.kernel_basins(hp)
    offset = np.zeros(kh.shape[0] + 1, dtype=np.int64)
    np.cumsum(kh, out=offset[1:])
    return lab, hp, offset


def _assert_same(free, runs=((1, None), (2, None), (3, None), (2, 0), (3, 5))):
    lab, hp, offset = _inputs(free)
    ref = _reference_tables(lab, hp, offset)
    for nthreads, cap in runs:
        got = _kernels.basin_tables(lab, hp, offset, nthreads, cap)
        for g, r in zip(got, ref):
            assert g.dtype == r.dtype
            np.testing.assert_array_equal(g, r)


def _reference_contacts(a, b, lvl, nk):
    best = {}
    for x, y, v in zip(a.tolist(), b.tolist(), lvl.tolist()):
        best[x, y] = max(best.get((x, y), v), v)
    keys = sorted(best)
    return (np.array([x for x, _ in keys], dtype=np.int64).reshape(-1),
            np.array([y for _, y in keys], dtype=np.int64).reshape(-1),
            np.array([best[k] for k in keys], dtype=lvl.dtype).reshape(-1))


def _assert_same_contacts(free):
    lab, hp, offset = _inputs(free)
    _, a, b, lvl, _, _ = _kernels.basin_tables(lab, hp, offset, 2)
    got = tree._contacts(a, b, lvl, offset.shape[0] - 1)
    for g, r in zip(got, _reference_contacts(a, b, lvl, offset.shape[0] - 1)):
        assert g.dtype == r.dtype
        np.testing.assert_array_equal(g, r)


@settings(max_examples=150, deadline=None)
@given(arrays(bool, st.tuples(st.integers(1, 30), st.integers(1, 30))))
def test_random_masks(free):
    if free.any():
        _assert_same_basins(free)
        _assert_same(free)
        _assert_same_contacts(free)


@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (7, 1), (3, 3), (40, 90)])
def test_open_rectangles(shape):
    _assert_same_basins(np.ones(shape, dtype=bool))
    _assert_same(np.ones(shape, dtype=bool))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_office_plans(seed):
    plan = synthetic.office_floor((200, 260), seed=seed, furniture=0.3, noise=0.01)
    _assert_same_basins(plan.free)
    _assert_same(plan.free, runs=((1, None), (2, None), (3, None), (2, 100)))
    _assert_same_contacts(plan.free)


def _reference_pieces(keys, pix, cols):
    piece = np.empty(keys.size, dtype=np.int64)
    n = 0
    for key in dict.fromkeys(keys.tolist()):
        idx = np.flatnonzero(keys == key)
        rc = [divmod(int(v), cols) for v in pix[idx]]
        comp = [-1] * idx.size
        for s in range(idx.size):
            if comp[s] >= 0:
                continue
            comp[s] = n
            stack = [s]
            while stack:
                u = stack.pop()
                for w in range(idx.size):
                    if comp[w] < 0 and max(abs(rc[u][0] - rc[w][0]), abs(rc[u][1] - rc[w][1])) == 1:
                        comp[w] = n
                        stack.append(w)
            n += 1
        piece[idx] = comp
    return piece


@settings(max_examples=100, deadline=None)
@given(st.integers(3, 9), st.lists(st.tuples(st.integers(0, 3), st.integers(0, 9), st.integers(0, 9)),
                                   max_size=60))
def test_group_pixels(cols, entries):
    # pixels off the first and last columns, as in a padded array
    entries = sorted({(k, r * cols + 1 + c % (cols - 2)) for k, r, c in entries})
    keys = np.array([k for k, _ in entries], dtype=np.int64)
    pix = np.array([p for _, p in entries], dtype=np.int64)
    got = _kernels.group_pixels(keys, pix, cols)
    assert got.dtype == np.int64
    np.testing.assert_array_equal(got, _reference_pieces(keys, pix, cols))
