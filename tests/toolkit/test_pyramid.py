import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from indoortopo.errors import ArgumentError, FloorplanError
from indoortopo.topology.pyramid import contraction_pyramid, degree_map, height_map, threshold_components

from naive import height as naive_height

plans = arrays(bool, st.tuples(st.integers(1, 14), st.integers(1, 14)))


def test_height_of_a_hand_made_room():
    free = np.zeros((7, 8), dtype=bool)
    free[1:6, 1:7] = True
    free[3, 0] = True  # a door to the image edge
    expected = np.array([
        [0, 0, 0, 0, 0, 0, 0, 0],
        [0, 1, 1, 1, 1, 1, 1, 0],
        [0, 1, 2, 2, 2, 2, 1, 0],
        [1, 1, 2, 3, 3, 2, 1, 0],
        [0, 1, 2, 2, 2, 2, 1, 0],
        [0, 1, 1, 1, 1, 1, 1, 0],
        [0, 0, 0, 0, 0, 0, 0, 0],
    ], dtype=np.int32)
    np.testing.assert_array_equal(height_map(free), expected)


def test_image_edge_counts_as_blocked():
    np.testing.assert_array_equal(height_map(np.ones((1, 4), bool)), [[1, 1, 1, 1]])
    np.testing.assert_array_equal(height_map(np.ones((3, 3), bool))[1, 1], 2)


def test_degree_counts_free_neighbours():
    free = np.array([[1, 1, 0], [1, 1, 1], [0, 0, 1]], dtype=bool)
    expected = np.array([[3, 4, 0], [3, 5, 3], [0, 0, 2]], dtype=np.uint8)
    np.testing.assert_array_equal(degree_map(free), expected)


@settings(max_examples=150, deadline=None)
@given(plans)
def test_height_equals_literal_peeling(free):
    assume(free.any())
    np.testing.assert_array_equal(height_map(free), naive_height(free))


@settings(max_examples=60, deadline=None)
@given(plans, st.integers(0, 4))
def test_layers_and_components(free, tau):
    assume(free.any())
    p = contraction_pyramid(free)
    h = naive_height(free)
    np.testing.assert_array_equal(p.layer(tau), h > tau)
    comps = threshold_components(p.height, tau)
    assert set(np.unique(comps.labels[p.layer(tau)])) == set(range(1, comps.count + 1))
    assert (comps.labels[~p.layer(tau)] == 0).all()


def test_components_split_at_a_door():
    free = np.zeros((7, 13), dtype=bool)
    free[1:6, 1:6] = free[1:6, 7:12] = True
    free[3, 6] = True
    p = contraction_pyramid(free)
    assert p.components(0).count == 1
    assert p.components(1).count == 2
    assert p.components(2).count == 2
    assert p.components(3).count == 0
    assert p.levels == 3


def test_bad_inputs():
    with pytest.raises(FloorplanError, match="no free"):
        contraction_pyramid(np.zeros((3, 3), bool))
    with pytest.raises(FloorplanError, match="2-D"):
        contraction_pyramid(np.ones((2, 3, 3), bool))
    with pytest.raises(FloorplanError, match="boolean"):
        contraction_pyramid(np.full((3, 3), 255, np.uint8))
    with pytest.raises(ArgumentError, match="tau must be >= 0"):
        contraction_pyramid(np.ones((3, 3), bool)).layer(-1)
    with pytest.raises(ArgumentError, match="integer"):
        contraction_pyramid(np.ones((3, 3), bool)).components(1.5)


def test_integer_masks_are_accepted():
    np.testing.assert_array_equal(height_map(np.ones((3, 3), np.uint8)), height_map(np.ones((3, 3), bool)))


@settings(max_examples=40, deadline=None)
@given(
    shape=st.tuples(st.integers(128, 400), st.integers(1, 40)),
    blocked=st.sampled_from([0.0, 0.002, 0.02, 0.2]),
    seed=st.integers(0, 2**32 - 1),
    strips=st.integers(2, 5),
)
def test_heights_in_strips_equal_one_pass(shape, blocked, seed, strips):
    # The parallel height pass cuts the rows into strips (one per thread)
    # and passes distances across the cuts; any number of strips must give
    # the heights of one sequential pass and of scipy's chessboard transform.
    from scipy import ndimage

    from indoortopo.topology import _kernels

    free = np.random.default_rng(seed).random(shape) >= blocked
    fp = _kernels.pad(free)
    one = _kernels.chessboard_height(fp, 1)
    np.testing.assert_array_equal(_kernels.chessboard_height(fp, strips), one)
    ring = np.zeros((shape[0] + 2, shape[1] + 2), dtype=bool)
    ring[1:-1, 1:-1] = free
    np.testing.assert_array_equal(one, ndimage.distance_transform_cdt(ring, metric="chessboard"))


def test_heights_in_strips_of_one_open_hall():
    # A hall wider than a strip: distances must cross several cuts.
    from scipy import ndimage

    from indoortopo.topology import _kernels

    free = np.ones((390, 300), dtype=bool)
    free[200, 150] = free[5, 7] = free[389, 20] = False
    fp = _kernels.pad(free)
    ring = fp.astype(bool)
    expected = ndimage.distance_transform_cdt(ring, metric="chessboard")
    for strips in (1, 2, 3, 6):
        np.testing.assert_array_equal(_kernels.chessboard_height(fp, strips), expected)
