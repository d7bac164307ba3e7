"""Room methods beyond the paper's: merge_kernels (method="merge")."""

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st
from hypothesis.extra.numpy import arrays

from indoortopo import synthetic
from indoortopo.topology._methods import merge_kernels
from indoortopo.errors import ArgumentError
from indoortopo.evaluate import evaluate
from indoortopo.topology.pyramid import contraction_pyramid
from indoortopo.topology.rooms import METHODS, segment_rooms
from indoortopo.topology.tree import component_tree


def two_rooms(door_rows=1):
    """Two 9 x 9 rooms side by side, joined through a wall at column 10."""
    free = np.zeros((11, 21), dtype=bool)
    free[1:10, 1:10] = free[1:10, 11:20] = True
    free[5 - door_rows // 2:5 - door_rows // 2 + door_rows, 10] = True
    return free


def test_registered():
    assert METHODS["merge"] is merge_kernels


def test_door_keeps_two_rooms():
    # peaks 5 and 5, pass 1: a narrow door, no rule applies
    rooms = segment_rooms(two_rooms(), method="merge")
    assert rooms.count == 2 and rooms.doors.count == 1


def test_wide_opening_merges():
    # a 7-row opening: pass 4 = 0.8 of both peaks (5) and within 1 layer
    free = two_rooms(door_rows=7)
    assert segment_rooms(free, method="paper").count == 2
    assert segment_rooms(free, method="merge").count == 1
    # every rule off: the paper's result
    off = segment_rooms(free, method="merge", persistence=0, saddle_low=None, pocket=None)
    assert off.count == 2


def test_saddle_rule_alone():
    free = two_rooms(door_rows=5)  # pass 3, peaks 5: 0.6 of the peaks, 2 layers below
    p = contraction_pyramid(free)
    tree = component_tree(p)
    assert int(tree.edges[0, 2]) == 3
    kw = dict(persistence=0, pocket=None)
    assert len(set(merge_kernels(p, tree, saddle_low=0.6, saddle_high=0.6, **kw))) == 1
    assert len(set(merge_kernels(p, tree, saddle_low=0.61, saddle_high=0.0, **kw))) == 2


def test_pocket_rule():
    free = two_rooms(door_rows=1)
    free[1:10, 11:20] = False
    free[4:7, 11:20] = True  # a 3-wide dead end: peak 2 next to a room of peak 5
    p = contraction_pyramid(free)
    tree = component_tree(p)
    peaks = sorted(tree.peak[tree.kernels].tolist())
    assert peaks == [2, 5]
    kw = dict(persistence=0, saddle_low=None)
    assert len(set(merge_kernels(p, tree, pocket=0.4, **kw))) == 1
    assert len(set(merge_kernels(p, tree, pocket=0.3, **kw))) == 2


def test_contact_rule():
    free = two_rooms(door_rows=3)
    p = contraction_pyramid(free)
    tree = component_tree(p)
    kw = dict(persistence=0, saddle_low=None, pocket=None)
    assert len(set(merge_kernels(p, tree, **kw))) == 2
    # the boundary (3 pixels each side, over a perimeter of about 36) is ~8 %
    assert len(set(merge_kernels(p, tree, contact=0.05, **kw))) == 1
    assert len(set(merge_kernels(p, tree, contact=0.2, **kw))) == 2


def test_specks_filled_only_with_pixel_size():
    free = np.zeros((11, 31), dtype=bool)
    free[1:10, 1:30] = True
    free[4:7, 14:17] = False  # a pillar: 9 px = 0.0225 m2 at 0.05 m, splits the room in two
    paper = segment_rooms(free, method="paper")
    assert paper.count == 2
    rooms = segment_rooms(free, method="merge", pixel_size=0.05, persistence=0, saddle_low=None,
                          pocket=None, furniture=False)
    assert rooms.count == 1
    assert (rooms.labels[~free] == 0).all() and (rooms.labels[free] == 1).all()
    small = segment_rooms(free, method="merge", pixel_size=0.05, specks_m2=0.02, persistence=0,
                          saddle_low=None, pocket=None)
    assert small.count == paper.count


@pytest.mark.parametrize("option, value, match", [
    ("persistence", -1, "persistence must be an integer"),
    ("persistence", 1.5, "persistence must be an integer"),
    ("saddle_low", 1.5, r"saddle_low must be in \[0, 1\]"),
    ("pocket", "x", "pocket must be a number"),
    ("contact", -0.1, r"contact must be in \[0, 1\]"),
])
def test_bad_options(option, value, match):
    with pytest.raises(ArgumentError, match=match):
        segment_rooms(two_rooms(), method="merge", **{option: value})


def test_unknown_options():
    with pytest.raises(ArgumentError, match="method 'merge' has no option 'speck'"):
        segment_rooms(two_rooms(), method="merge", speck=1)
    with pytest.raises(ArgumentError, match="method 'merge' has no option '_specks'"):  # private
        segment_rooms(two_rooms(), method="merge", _specks=None)
    with pytest.raises(ArgumentError, match="method 'paper' has no option 'pocket'.*none"):
        segment_rooms(two_rooms(), method="paper", pocket=0.2)


def test_noise_robustness():
    clean = synthetic.office_floor((240, 320), seed=3)
    noisy = synthetic.office_floor((240, 320), seed=3, noise=1.0)
    assert (clean.free != noisy.free).sum() > 500
    ref = segment_rooms(clean.free, method="merge", pixel_size=clean.pixel_size)
    got = segment_rooms(noisy.free, method="merge", pixel_size=noisy.pixel_size)
    assert evaluate(got, ref).mean_iou >= 0.9
    assert evaluate(ref, clean.labels).mean_iou >= 0.9
    # the paper's method splits rooms at every speck
    assert evaluate(segment_rooms(noisy.free, method="paper"), ref).mean_iou < 0.9


@settings(max_examples=40, deadline=None)
@given(arrays(bool, st.tuples(st.integers(2, 16), st.integers(2, 16))),
       st.sampled_from([None, 0.05, 0.5]))
def test_partition_invariants(free, pixel_size):
    assume(free.any())
    p = contraction_pyramid(free)
    tree = component_tree(p)
    room = merge_kernels(p, tree, pixel_size=pixel_size)
    assert room.shape == (tree.n_kernels,)
    rooms = segment_rooms(p, tree=tree, method="merge", pixel_size=pixel_size, openings=False,
                          furniture=False)
    paper = segment_rooms(p, tree=tree, method="paper")
    assert ((rooms.labels > 0) == free).all()
    # the defaults (openings and furniture in metres) still label every free pixel, and the
    # areas count the labelled pixels (furniture included)
    default = segment_rooms(p, method="merge", pixel_size=pixel_size)
    assert (default.labels[free] > 0).all()
    assert default.area.tolist() == np.bincount(default.labels.ravel(), minlength=default.count + 1)[1:].tolist()
    assert rooms.count == len(set(room.tolist())) <= paper.count
    # merging only unites the paper's rooms
    pairs = {(int(a), int(b)) for a, b in zip(paper.labels[free], rooms.labels[free])}
    assert len({a for a, _ in pairs}) == len(pairs)
