import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import ndimage

from indoortopo.errors import ArgumentError
from indoortopo.topology.pyramid import contraction_pyramid
from indoortopo.topology.rooms import rooms_from_basins, segment_rooms
from indoortopo.topology.tree import component_tree

import naive


def two_rooms(door_rows=(3, 4, 5)):
    free = np.zeros((9, 19), dtype=bool)
    free[1:8, 1:9] = True
    free[1:8, 10:18] = True
    free[list(door_rows), 9] = True
    return free


def test_two_rooms_one_door_by_hand():
    rooms = segment_rooms(two_rooms())
    assert rooms.count == 2
    left, right = rooms.labels[4, 2], rooms.labels[4, 16]
    assert {int(left), int(right)} == {1, 2}
    # every pixel left of the door column is the left room
    assert (rooms.labels[1:8, 1:9] == left).all() and (rooms.labels[1:8, 10:18] == right).all()
    d = rooms.doors
    assert d.count == 1 and (d.room_a[0], d.room_b[0]) == (1, 2)
    # the door line runs across the 3-pixel opening (rows 3..5, i.e. from y=3 to y=6)
    ends = np.sort(d.ends[0][:, 0])
    np.testing.assert_allclose(ends, [3.0, 6.0])
    np.testing.assert_allclose(d.length_pixels(), [3.0])
    assert rooms.adjacency.tolist() == [[1, 2, 0]]
    assert rooms.door_count().tolist() == [1, 1]
    assert rooms.area.sum() == two_rooms().sum()
    assert rooms.max_height.tolist() == [4, 4]
    for i in range(2):
        r, c = rooms.rep[i]
        assert rooms.labels[r, c] == i + 1


def test_two_doors_between_the_same_rooms_are_two_doors():
    free = two_rooms(door_rows=(1, 2, 6, 7))
    rooms = segment_rooms(free)
    assert rooms.count == 2
    assert rooms.doors.count == 2
    assert rooms.door_count().tolist() == [2, 2]
    np.testing.assert_allclose(sorted(rooms.doors.length_pixels()), [2.0, 2.0])


def test_single_room_has_no_door():
    free = np.zeros((6, 6), bool)
    free[1:5, 1:5] = True
    rooms = segment_rooms(free)
    assert rooms.count == 1 and rooms.doors.count == 0
    assert rooms.adjacency.shape == (0, 3)


def test_custom_assignment_merges_basins():
    p = contraction_pyramid(two_rooms())
    tree = component_tree(p)
    merged = rooms_from_basins(p, tree, np.zeros(tree.n_kernels, dtype=int))
    assert merged.count == 1 and merged.doors.count == 0
    assert (merged.labels[two_rooms()] == 1).all()
    with pytest.raises(ArgumentError, match="one entry per kernel"):
        rooms_from_basins(p, tree, [0, 1, 2])


def test_unknown_method():
    with pytest.raises(ArgumentError, match="method must be one of 'paper'"):
        segment_rooms(two_rooms(), method="magic")


@settings(max_examples=60, deadline=None)
@given(arrays(bool, st.tuples(st.integers(2, 14), st.integers(2, 14))))
def test_partition_invariants(free):
    assume(free.any())
    p = contraction_pyramid(free)
    tree = component_tree(p)
    rooms = segment_rooms(p, tree=tree, method="paper")
    # every free pixel is in exactly one room, blocked pixels in none
    assert ((rooms.labels > 0) == free).all()
    assert rooms.area.sum() == free.sum()
    # paper method: one room per kernel, each containing its maximal component
    ref = naive.tree(free)
    leaves, maximal = naive.kernels_and_maximal(ref)
    assert rooms.count == len(leaves)
    seen = set()
    for m in maximal:
        labs = {int(rooms.labels[r, c]) for r, c in ref[m][1]}
        assert len(labs) == 1
        seen |= labs
    assert len(seen) == rooms.count
    # rooms are 8-connected, doors join different rooms that touch
    for i in range(1, rooms.count + 1):
        assert ndimage.label(rooms.labels == i, np.ones((3, 3)))[1] == 1
    d = rooms.doors
    assert (d.room_a < d.room_b).all()
    for k in range(d.count):
        px = d.pixels[d.pixel_door == k]
        assert set(rooms.labels[px[:, 0], px[:, 1]].tolist()) == {d.room_a[k], d.room_b[k]}
