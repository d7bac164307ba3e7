"""Doors drawn where they are (issue 19 section 2): door lines across the opening, borders along them."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import ndimage

from door_metrics import border_points, door_errors, hausdorff_to_segment
from indoortopo.topology import _doorways
from indoortopo import synthetic
from indoortopo.io import floorplan_from_array
from indoortopo.topology.jobs import rooms_job
from indoortopo.topology.pyramid import contraction_pyramid
from indoortopo.topology.rooms import rooms_from_basins, segment_rooms
from indoortopo.topology.tree import component_tree

EIGHT = np.ones((3, 3), dtype=bool)


def _offices():
    for seed in (0, 1, 2):
        yield synthetic.office_floor((400, 600), seed=seed)


@pytest.mark.parametrize("scaled", [True, False], ids=["rooms job", "no pixel size"])
def test_generated_offices_doors_within_tolerance(scaled):
    n = 0
    for plan in _offices():
        size = plan.pixel_size if scaled else None
        rooms = rooms_job(floorplan_from_array(plan.free, pixel_size=size)).rooms
        e = door_errors(rooms, plan)
        assert (e["match"] >= 0).all(), f"seed {plan.seed}: true doors without a computed door"
        worst = {k: float(e[k].max()) for k in ("angle", "length", "border")}
        assert worst["angle"] <= 5.0, (plan.seed, worst)
        assert worst["length"] <= 1.5, (plan.seed, worst)
        assert worst["border"] <= 1.5, (plan.seed, worst)
        n += len(plan.doors)
    assert n > 60  # the check saw doors


def test_two_rooms_border_is_the_wall_middle():
    # wall columns 9 and 10, door rows 4..8: the line runs down x = 10 from row 4 to
    # row 9, the left room gets column 9 of the opening, the right one column 10
    plan = synthetic.two_rooms_and_door(room=(9, 7), wall=2, door=5)
    rooms = segment_rooms(plan.free, method="paper")
    assert rooms.doors.ends.tolist() == [[[4.0, 10.0], [9.0, 10.0]]]
    cols = np.arange(plan.free.shape[1])[None, :]
    expected = np.where(plan.free, np.where(cols < 10, 1, 2), 0)
    assert (rooms.labels == expected).all()
    assert rooms.area.tolist() == [68, 68]
    d = rooms.doors
    # door pixels: the opening's two columns, one in each room
    assert sorted(map(tuple, d.pixels.tolist())) == [(r, c) for r in range(4, 9) for c in (9, 10)]
    assert d.n_pixels.tolist() == [10] and d.center.tolist() == [[6.5, 10.0]]


def test_door_beside_a_wall_corner_runs_across_not_into_the_corner():
    # a room (rows 1..20, cols 1..20) above a corridor (rows 25..40) behind a wall of
    # rows 21..24; the door (cols 3..12) starts two pixels from the room's left wall
    free = np.zeros((42, 40), dtype=bool)
    free[1:21, 1:21] = True
    free[25:41, 1:39] = True
    free[21:25, 3:13] = True
    rooms = segment_rooms(free)
    assert rooms.doors.count == 1
    assert rooms.doors.ends.tolist() == [[[23.0, 3.0], [23.0, 13.0]]]
    labels = rooms.labels
    top, bottom = labels[10, 10], labels[30, 10]
    assert top != bottom
    assert (labels[21:23, 3:13] == top).all() and (labels[23:25, 3:13] == bottom).all()


@st.composite
def _two_rooms(draw):
    rr, rc = draw(st.integers(8, 24)), draw(st.integers(8, 20))
    return synthetic.two_rooms_and_door(
        room=(rr, rc), wall=draw(st.integers(1, 4)), door=draw(st.integers(2, min(rr, rc) - 4)))


@settings(max_examples=40, deadline=None)
@given(_two_rooms())
def test_two_rooms_line_and_border_match_the_opening(plan):
    rooms = segment_rooms(plan.free, method="paper")
    assert rooms.count == 2 and rooms.doors.count == 1
    (a, b), = rooms.doors.ends
    (ta, tb), = plan.door_lines
    assert abs(a[1] - b[1]) < 1e-9  # vertical, like the opening
    assert abs(abs(b[0] - a[0]) - abs(tb[0] - ta[0])) <= 1.5
    pts = border_points(rooms.labels, 1, 2, (ta + tb) / 2, np.hypot(*(tb - ta)) + 4)
    assert hausdorff_to_segment(pts, a, b) <= 1.5


def _plain(free):
    """Rooms of the merge method without the doorway step (rooms_from_basins alone)."""
    from indoortopo.topology._methods import merge_kernels

    p = contraction_pyramid(free)
    tree = component_tree(p)
    return p, rooms_from_basins(p, tree, merge_kernels(p, tree), method="merge")


_FREE = arrays(bool, st.tuples(st.integers(3, 24), st.integers(3, 24))).filter(np.any)


@settings(max_examples=60, deadline=None)
@given(_FREE)
def test_doorway_invariants(free):
    p, before = _plain(free)
    after = segment_rooms(free)
    # the same rooms, doors and graph; the rooms still partition the free pixels
    assert after.count == before.count
    assert ((after.labels > 0) == free).all()
    assert after.area.sum() == after.walkable.sum() == free.sum()
    assert after.area.tolist() == np.bincount(after.labels.ravel(), minlength=after.count + 1)[1:].tolist()
    assert after.adjacency.tolist() == before.adjacency.tolist()
    assert np.array_equal(after.doors.ends, before.doors.ends)
    # a pixel changes only between the two rooms of a door, near its line, at most its clearance high
    d = after.doors
    for r, c in zip(*np.nonzero(after.labels != before.labels)):
        pair = {int(before.labels[r, c]), int(after.labels[r, c])}
        mid = d.ends.mean(axis=1)
        near = np.hypot(*(mid - (r + 0.5, c + 0.5)).T) <= d.length_pixels() + 2
        ok = [k for k in np.flatnonzero(near) if {int(d.room_a[k]), int(d.room_b[k])} == pair]
        assert ok and p.height[r, c] <= max(d.clearance[k] for k in ok)
    # rooms that were one piece still are; every door pixel borders the door's other room
    for i in range(1, after.count + 1):
        if ndimage.label(before.labels == i, EIGHT)[1] == 1:
            assert ndimage.label(after.labels == i, EIGHT)[1] == 1
    lab = np.pad(after.labels, 1)
    for (r, c), k in zip(d.pixels.tolist(), d.pixel_door.tolist()):
        own, pair = lab[r + 1, c + 1], (d.room_a[k], d.room_b[k])
        assert own in pair
        other = pair[1] if own == pair[0] else pair[0]
        assert (lab[r:r + 3, c:c + 3] == other).any()
    assert d.n_pixels.tolist() == np.bincount(d.pixel_door, minlength=d.count).tolist()


@settings(max_examples=30, deadline=None)
@given(_FREE)
def test_straighten_is_idempotent_and_leaves_its_input(free):
    p, before = _plain(free)
    copy = before.labels.copy()
    labels, gain, doors = _doorways.straighten(before.labels, free, p._padded, before.doors, before.count)
    assert np.array_equal(before.labels, copy)  # not in place: the input is untouched
    assert gain.sum() == 0
    again, gain2, _ = _doorways.straighten(labels, free, p._padded, doors, before.count)
    assert np.array_equal(again, labels) and not gain2.any()


@pytest.mark.parametrize("speck", [(18, 5), (19, 14), (22, 7)], ids=["room", "room, right", "doorway"])
def test_door_line_ends_in_walls_not_on_a_speck(speck):
    # the room, wall and corridor of the corner test, the door at cols 6..15, a blocked
    # speck of one pixel near the opening: the line still runs from jamb to jamb
    free = np.zeros((42, 40), dtype=bool)
    free[1:21, 1:21] = True
    free[25:41, 1:39] = True
    free[21:25, 6:16] = True
    free[speck] = False
    rooms = segment_rooms(free)
    assert rooms.doors.count == 1
    (a, b), = rooms.doors.ends
    assert a[0] == b[0] and sorted([a[1], b[1]]) == [6.0, 16.0]
    assert 21.0 <= a[0] <= 25.0  # across the wall's thickness
