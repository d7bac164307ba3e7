"""The compiled basin labelling (``_kernels.kernel_basins``) against a plain transcription.

The compiled passes are tuned for speed (vectorised row passes, strips done
in parallel, unsigned indices); the reference below is the straightforward
sequential algorithm they replace.  Both must agree bit for bit: labels,
kernel numbering, heights, sizes and representative pixels (ties between
pixels equally near a kernel's centroid go to the first one in the
breadth-first order of the kernel).
"""

from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from indoortopo import _kernels, synthetic
from indoortopo.pyramid import contraction_pyramid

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


def _assert_same(free):
    hp = contraction_pyramid(free)._padded
    got = _kernels.kernel_basins(hp)
    ref = _reference_basins(hp)
    for g, r in zip(got, ref):
        assert g.dtype == r.dtype
        np.testing.assert_array_equal(g, r)


@settings(max_examples=150, deadline=None)
@given(arrays(bool, st.tuples(st.integers(1, 30), st.integers(1, 30))))
def test_random_masks(free):
    if free.any():
        _assert_same(free)


@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (7, 1), (3, 3), (40, 90)])
def test_open_rectangles(shape):
    _assert_same(np.ones(shape, dtype=bool))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_office_plans(seed):
    plan = synthetic.office_floor((200, 260), seed=seed, furniture=0.3, noise=0.01)
    _assert_same(plan.free)
