"""Furniture drawn into the room around it (segment_rooms(furniture=True))."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays

import naive
from indoortopo.topology import _furniture, rooms
from indoortopo import synthetic
from indoortopo.errors import ArgumentError

PX = 0.05  # metres per pixel: the defaults are in metres (2 m = 40 px, 3 m = 60 px)


def two_rooms():
    """Rooms 1 (cols 1-59) and 2 (cols 62-120) behind a 2 px wall, inside a blocked margin."""
    free = np.zeros((62, 130), dtype=bool)
    free[1:61, 1:60] = free[1:61, 62:121] = True
    labels = np.where(free, np.where(np.arange(130) < 61, 1, 2), 0).astype(np.int32)
    return free, labels


def test_table_against_the_wall_and_island_join_their_room():
    free, labels = two_rooms()
    free[10:30, 40:60] = False  # a 1 m x 1 m table against the wall between the rooms
    free[40:45, 80:90] = False  # a table standing free in room 2
    labels[~free] = 0
    out = _furniture.assign_furniture(labels, free, pixel_size=PX)
    expected = labels.copy()
    expected[10:30, 40:60] = 1
    expected[40:45, 80:90] = 2
    np.testing.assert_array_equal(out, expected)  # the walls, and the margin, stay 0
    assert labels[10, 40] == 0  # the input is not changed


def test_walls_between_rooms_and_large_pieces_stay_blocked():
    free, labels = two_rooms()
    free[10:20, 60:62] = free[30:45, 60:62] = True  # two doors: between them a 10 px wall stub,
    labels[10:20, 60:62] = labels[30:45, 60:62] = 1  # short in every direction, touching both rooms
    out = _furniture.assign_furniture(labels, free, pixel_size=PX)
    np.testing.assert_array_equal(out, labels)
    free, labels = two_rooms()
    free[10:40, 10:40] = False  # a 1.5 m table is furniture, but not with a 1 m extent or 1 m runs
    labels[~free] = 0
    assert (_furniture.assign_furniture(labels, free, pixel_size=PX)[10:40, 10:40] == 1).all()
    assert (_furniture.assign_furniture(labels, free, pixel_size=PX, extent_m=1.0)[10:40, 10:40] == 0).all()
    assert (_furniture.assign_furniture(labels, free, pixel_size=PX, run_m=1.0)[10:40, 10:40] == 0).all()


def _naive_furniture(labels, free, limit, extent):
    """Reference: runs walked pixel by pixel in the four directions, pieces by flood fill."""
    rows, cols = free.shape
    cand = ~free
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        for r, c in zip(*np.nonzero(~free)):
            n, ok = 1, True
            for s in (1, -1):
                y, x = r + s * dy, c + s * dx
                while 0 <= y < rows and 0 <= x < cols and not free[y, x]:
                    n += 1
                    y, x = y + s * dy, x + s * dx
                ok &= 0 <= y < rows and 0 <= x < cols
            if not ok or n > limit:
                cand[r, c] = False
    out = labels.copy()
    for piece in naive.components(cand):
        rr, cc = np.array(sorted(piece)).T
        near = {int(labels[y, x]) for r, c in piece for y in range(r - 1, r + 2) for x in range(c - 1, c + 2)
                if 0 <= y < rows and 0 <= x < cols and labels[y, x] != 0}
        if len(near) == 1 and np.ptp(rr) < extent and np.ptp(cc) < extent:
            out[rr, cc] = near.pop()
    return out


@settings(max_examples=60, deadline=None)
@given(arrays(bool, st.tuples(st.integers(3, 14), st.integers(3, 14))), st.integers(1, 5), st.integers(1, 6))
def test_equal_to_a_naive_reference(free, limit, extent):
    labels = np.where(free, 1 + (np.arange(free.shape[1]) >= free.shape[1] // 2), 0).astype(np.int32)
    got = _furniture.assign_furniture(labels, free, pixel_size=1.0, run_m=limit, extent_m=extent)
    expected = _naive_furniture(labels, free, limit, extent)
    np.testing.assert_array_equal(got, expected)
    # the candidates searched ahead in a thread of their own (as segment_rooms does) give the same
    ahead = _furniture.candidates_ahead(free, pixel_size=1.0, run_m=limit)
    got = _furniture.assign_furniture(labels, free, pixel_size=1.0, run_m=limit, extent_m=extent, _ahead=ahead)
    np.testing.assert_array_equal(got, expected)


def test_work_ahead_raises_in_the_waiting_thread():
    from indoortopo.topology import _bands

    result = _bands.ahead(int, "not a number")
    with pytest.raises(ValueError, match="invalid literal"):
        result()


def test_segment_rooms_with_furniture():
    plan = synthetic.office_floor((300, 400), seed=3, furniture=0.4)
    free = plan.free
    plain = rooms.segment_rooms(free, pixel_size=PX, furniture=False)
    drawn = rooms.segment_rooms(free, pixel_size=PX, furniture=True)
    np.testing.assert_array_equal(drawn.labels[free], plain.labels[free])  # the floor is the same
    added = drawn.labels[~free] != 0
    assert added.any()
    assert drawn.area.sum() == free.sum() + added.sum()
    np.testing.assert_array_equal(drawn.area, np.bincount(drawn.labels.ravel(), minlength=drawn.count + 1)[1:])
    # walkable: the free pixels of each room, which still add up to the free pixels
    np.testing.assert_array_equal(drawn.walkable, np.bincount(drawn.labels[free], minlength=drawn.count + 1)[1:])
    np.testing.assert_array_equal(plain.walkable, plain.area)
    # what it draws in is the generator's furniture (free on the same floor without it), not walls
    empty = synthetic.office_floor((300, 400), seed=3).free
    assert (free <= empty).all()
    assert empty[~free][added].mean() > 0.9
    both = rooms.segment_rooms(free, pixel_size=PX, furniture=True, openings=True)
    assert (both.labels[~free] != 0).any()


def test_furniture_needs_the_pixel_size():
    with pytest.raises(ArgumentError, match="furniture=True needs the pixel size in metres"):
        rooms.segment_rooms(two_rooms()[0], furniture=True)
    with pytest.raises(ArgumentError, match="furniture works with the merge method, not 'paper'"):
        rooms.segment_rooms(two_rooms()[0], method="paper", furniture=True)


def test_cli_rooms_over_furniture(tmp_path, capsys):
    import geopandas as gpd
    from PIL import Image

    from indoortopo.cli import main

    free = synthetic.office_floor((300, 400), seed=3, furniture=0.4).free
    plan = tmp_path / "furnished.png"
    Image.fromarray(free.astype(np.uint8) * 255).save(plan)
    out = tmp_path / "rooms.gpkg"
    # a PNG without a world file is in pixels: refused before any output
    assert main(["rooms", str(plan), "-o", str(out), "--furniture", "-q"]) == 2
    assert "furniture needs a plan in metres" in capsys.readouterr().err
    assert not out.exists()
    args = ["rooms", str(plan), "-o", str(out), "--pixel-size", "0.05", "-q"]
    assert main(args + ["--no-furniture"]) == 0
    plain = gpd.read_file(out, layer="rooms").area.sum()
    assert plain == pytest.approx(free.sum() * 0.05 ** 2)
    drawn = rooms.segment_rooms(free, pixel_size=PX, furniture=True)
    assert drawn.area.sum() > free.sum()
    for extra in ([], ["--furniture"]):  # on by default in metres
        assert main(args + extra) == 0
        layer = gpd.read_file(out, layer="rooms")
        assert layer.area.sum() == pytest.approx(drawn.area.sum() * 0.05 ** 2)
        assert layer.walkable.sum() == pytest.approx(plain)  # the free area, furniture or not
        assert (layer.walkable <= layer.area + 1e-9).all()
