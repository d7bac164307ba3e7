"""Cleaning steps on a free mask: indoortopo.topology.clean."""

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st
from hypothesis.extra.numpy import arrays
from scipy import ndimage

import naive
from indoortopo.topology import _runs, clean
from indoortopo.errors import ArgumentError, FloorplanError


def room(shape=(12, 12)):
    free = np.zeros(shape, dtype=bool)
    free[1:-1, 1:-1] = True
    return free


def test_remove_specks_hand_made():
    free = np.zeros((12, 16), dtype=bool)
    free[1:9, 1:9] = True
    free[3:5, 3:5] = False      # blocked speck of 4 px
    free[6, 6] = False          # blocked speck of 1 px
    free[10:12, 12:14] = True   # free speck of 4 px touching the edge
    free[2, 13] = True          # free speck of 1 px
    # 4 px at 0.1 m = 0.04 m2
    out = clean.remove_specks(free, pixel_size=0.1, max_area_m2=0.04)
    expect = np.zeros_like(free)
    expect[1:9, 1:9] = True
    assert (out == expect).all()
    # 0.03 m2 removes only the 1-pixel specks
    out = clean.remove_specks(free, pixel_size=0.1, max_area_m2=0.03)
    assert not out[3:5, 3:5].any() and out[6, 6]
    assert out[10:12, 12:14].all() and not out[2, 13]
    # the input is not changed
    assert not free[6, 6]


def test_remove_specks_scale():
    free = room((20, 20))
    free[8:12, 8:12] = False  # 16 px
    # the same 0.16 m2 pillar at 0.1 m per pixel ...
    assert clean.remove_specks(free, pixel_size=0.1, max_area_m2=0.16)[8:12, 8:12].all()
    assert not clean.remove_specks(free, pixel_size=0.1, max_area_m2=0.15)[8:12, 8:12].any()
    # ... is 64 times the area at 0.8 m per pixel
    assert clean.remove_specks(free, pixel_size=0.8, max_area_m2=16 * 0.64)[8:12, 8:12].all()


def test_remove_specks_switches_and_edges():
    free = room()
    free[0, 5] = True           # the outer wall touches the edge: never filled
    free[5, 5] = False
    free[:, 0] = False
    out = clean.remove_specks(free, pixel_size=1.0, max_area_m2=1.0, blocked=False)
    assert not out[5, 5]
    out = clean.remove_specks(free, pixel_size=1.0, max_area_m2=1000.0, walkable=False)
    assert out[5, 5] and not out[0, 0] and not out[:, 0].any()
    # removing every free speck would leave nothing: kept
    tiny = np.zeros((5, 5), dtype=bool)
    tiny[2, 2] = True
    assert (clean.remove_specks(tiny, pixel_size=1.0, max_area_m2=1.0) == tiny).all()


def test_close_gaps_hand_made():
    free = np.ones((9, 15), dtype=bool)
    free[:, 7] = False
    free[1, 7] = True           # 1-pixel gap
    free[4:8, 7] = True         # 4-pixel door
    out = clean.close_gaps(free, pixel_size=0.05, max_width_m=0.1)  # r = 1: gaps <= 2 px
    assert not out[1, 7]
    assert out[4:8, 7].all()
    # everything else unchanged
    changed = out != free
    assert changed.sum() == 1
    # the image edge counts as blocked: a 2-px gap between a wall end and the edge closes,
    edge = np.ones((9, 9), dtype=bool)
    edge[2:, 4] = False
    out = clean.close_gaps(edge, pixel_size=0.05, max_width_m=0.1)
    assert not out[0:2, 4].any() and (out[:, :4] == edge[:, :4]).all()
    # a 3-px one does not
    edge[2, 4] = True
    assert (clean.close_gaps(edge, pixel_size=0.05, max_width_m=0.1) == edge).all()


def test_close_gaps_width_below_two_pixels():
    free = room()
    free[5, 1:11] = False
    free[5, 5] = True
    out = clean.close_gaps(free, pixel_size=0.05, max_width_m=0.09)
    assert (out == free).all() and out is not free


def test_clean_free():
    free = room((20, 20))
    free[10, 10] = False
    free[:, 15] = False
    free[5, 15] = True
    out = clean.clean_free(free, pixel_size=0.05, max_gap_m=0.1)
    assert out[10, 10] and not out[5, 15]
    assert clean.clean_free(free, pixel_size=0.05)[5, 15]
    assert not clean.clean_free(free, pixel_size=0.05, max_area_m2=None)[10, 10]


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(pixel_size=0), ArgumentError, "pixel_size must be a finite number of metres > 0"),
    (dict(pixel_size="0.05"), ArgumentError, "pixel_size must be the size of a pixel in metres"),
    (dict(pixel_size=True), ArgumentError, "pixel_size must be the size"),
    (dict(pixel_size=0.05, max_area_m2=-1), ArgumentError, "max_area_m2 must be a finite number"),
    (dict(pixel_size=0.05, max_area_m2=float("nan")), ArgumentError, "max_area_m2"),
])
def test_remove_specks_errors(kwargs, error, match):
    with pytest.raises(error, match=match):
        clean.remove_specks(room(), **kwargs)


def test_close_gaps_errors():
    with pytest.raises(ArgumentError, match="max_width_m must be a finite number of metres"):
        clean.close_gaps(room(), pixel_size=0.05, max_width_m=float("inf"))
    with pytest.raises(FloorplanError, match="no free"):
        clean.close_gaps(np.zeros((3, 3), bool), pixel_size=0.05)


@settings(max_examples=50, deadline=None)
@given(arrays(bool, st.tuples(st.integers(1, 14), st.integers(1, 14))),
       st.floats(0.0, 20.0), st.floats(0.0, 4.0))
def test_invariants(free, area, width):
    assume(free.any())
    filled = clean.remove_specks(free, pixel_size=1.0, max_area_m2=area, walkable=False)
    assert (filled >= free).all()
    dropped = clean.remove_specks(free, pixel_size=1.0, max_area_m2=area, blocked=False)
    assert (dropped <= free).all() and dropped.any()
    closed = clean.close_gaps(free, pixel_size=1.0, max_width_m=width)
    assert (closed <= free).all() and closed.any()


def _small_by_labelling(mask, max_pixels, keep_edge):
    """Reference: label every component (naive.components), keep those of <= max_pixels."""
    comps = naive.components(mask)
    small = np.zeros(mask.shape, dtype=bool)
    for pixels in comps:
        rr, cc = np.array(sorted(pixels)).T
        edge = (rr == 0).any() or (cc == 0).any() or (rr == mask.shape[0] - 1).any() or (cc == mask.shape[1] - 1).any()
        if len(pixels) <= max_pixels and not (keep_edge and edge):
            small[rr, cc] = True
    return small


@settings(max_examples=200, deadline=None)
@given(arrays(bool, st.tuples(st.integers(1, 16), st.integers(1, 16))),
       st.integers(0, 40), st.booleans())
def test_small_components_equal_labelling(mask, max_pixels, keep_edge):
    got = clean._small_components(mask, max_pixels, keep_edge=keep_edge)
    np.testing.assert_array_equal(got, _small_by_labelling(mask, max_pixels, keep_edge))
    got = clean._small_components(~mask, max_pixels, keep_edge=keep_edge, value=False)
    np.testing.assert_array_equal(got, _small_by_labelling(mask, max_pixels, keep_edge))


def test_small_components_large_limit_and_shapes():
    # a comb: one component whose teeth are each reached from the scan before the spine
    mask = np.zeros((9, 11), dtype=bool)
    mask[1:8:2, 1:10] = True
    mask[1:8, 9] = True
    assert mask.sum() == 39
    assert not clean._small_components(mask, 38, keep_edge=True).any()
    np.testing.assert_array_equal(clean._small_components(mask, 39, keep_edge=True), mask)
    big = np.zeros((1100, 1100), dtype=bool)
    big[:, 1:] = True  # 1.2 M pixels in one component
    big[5, 0] = True
    got = clean._small_components(big, 2 ** 21, keep_edge=False)
    np.testing.assert_array_equal(got, big)
    assert not clean._small_components(big, 2 ** 21, keep_edge=True).any()
    big[:, 1] = False  # cut off the pixel on column 0 and pull the rest off the edge
    big[[0, -1], :] = False
    big[:, -1] = False
    got = clean._small_components(big, 2 ** 21, keep_edge=True)
    assert not got[5, 0] and got.sum() == big.sum() - 1
    np.testing.assert_array_equal(clean._small_components(~big, 2 ** 21, keep_edge=True, value=False), got)


def _small_by_ndimage(mask, limit, value, keep_edge):
    """Reference: scipy's 8-connected labelling of ``mask == value``, components of <= limit pixels."""
    lab, n = ndimage.label(mask == value, structure=np.ones((3, 3), dtype=bool))
    small = np.bincount(lab.ravel(), minlength=n + 1) <= limit
    small[0] = False
    if keep_edge:
        small[np.unique(np.r_[lab[0], lab[-1], lab[:, 0], lab[:, -1]])] = False
    return small[lab]


@settings(max_examples=300, deadline=None)
@given(st.integers(1, 45), st.integers(1, 45), st.sampled_from([0.05, 0.3, 0.5, 0.6, 0.8, 0.97]),
       st.integers(0, 2 ** 32 - 1), st.sampled_from(["c", "transposed", "strided"]),
       st.one_of(st.integers(0, 12), st.integers(0, 3000)), st.booleans(), st.booleans())
def test_runs_small_components_equal_ndimage(rows, cols, density, seed, layout, limit, value, keep_edge):
    # widths of every remainder mod 8, dense and sparse masks, and views that are not C-contiguous
    rng = np.random.default_rng(seed)
    if layout == "c":
        mask = rng.random((rows, cols)) < density
    elif layout == "transposed":
        mask = (rng.random((cols, rows)) < density).T
    else:
        mask = (rng.random((2 * rows, 3 * cols)) < density)[1::2, ::3]
    assert mask.shape == (rows, cols)
    expected = _small_by_ndimage(mask, limit, value, keep_edge)
    got = _runs.small_components(mask, limit, value=value, keep_edge=keep_edge)
    assert got.dtype == bool and got.shape == mask.shape
    np.testing.assert_array_equal(got, expected)
    # the pixel test is its complement on the pixels of value
    ys, xs = np.nonzero(mask == value)
    large = _runs.components(mask, value).large_at(ys, xs, limit, keep_edge=keep_edge)
    np.testing.assert_array_equal(large, ~expected[ys, xs])
    # and the cleaning entry point agrees, for either value
    np.testing.assert_array_equal(clean._small_components(mask, limit, keep_edge=keep_edge, value=value), expected)


def test_runs_small_components_shapes():
    # one row, one column, all of one value, and runs that only touch diagonally
    for mask in (np.ones((1, 19), bool), np.zeros((23, 1), bool), np.eye(9, dtype=bool)[:, ::-1],
                 np.tile([True, False], (5, 9))):
        for value in (False, True):
            for keep_edge in (False, True):
                for limit in (0, 1, 5, 9, 100):
                    np.testing.assert_array_equal(
                        _runs.small_components(mask, limit, value=value, keep_edge=keep_edge),
                        _small_by_ndimage(mask, limit, value, keep_edge))
    diagonal = np.zeros((6, 6), bool)
    diagonal[[1, 2, 3, 4], [1, 2, 3, 4]] = True
    np.testing.assert_array_equal(_runs.small_components(diagonal, 4, value=True, keep_edge=True), diagonal)
    assert not _runs.small_components(diagonal, 3, value=True, keep_edge=True).any()
