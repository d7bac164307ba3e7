"""Cutting wide openings between wall ends into doors (segment_rooms(openings=True))."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays

from indoortopo.topology import _openings, rooms
from indoortopo.errors import ArgumentError

PX = 0.05  # metres per pixel: the defaults are in metres


def cubicles():
    """A 2 m corridor (rows 1-40) above four open 2 m x 2 m cubicles (rows 41-80).

    The cubicles' side walls (2 px) stand free below the corridor: each
    cubicle opens onto the corridor along its whole width, so the free space
    does not narrow between them.
    """
    free = np.zeros((90, 302), dtype=bool)
    free[1:41, 1:300] = True
    free[41:81, 60:230] = True
    for c in range(60, 230, 42):
        free[41:81, c:c + 2] = False
    return free


INTERIORS = [(slice(41, 81), slice(c + 2, c + 42)) for c in range(60, 228, 42)]


def test_open_cubicles_become_rooms_with_doors():
    free = cubicles()
    plain = rooms.segment_rooms(free, pixel_size=PX, openings=False)
    cut = rooms.segment_rooms(free, pixel_size=PX, openings=True)
    # without the cut a cubicle has no kernel of its own, so it is not a room
    assert plain.count < 5
    assert cut.count == 5
    owners = []
    for rs, cs in INTERIORS:
        lab = cut.labels[rs, cs]
        values, counts = np.unique(lab, return_counts=True)
        assert counts.max() >= 0.95 * lab.size
        owners.append(values[counts.argmax()])
    corridor = np.unique(cut.labels[1:41, 1:300], return_counts=True)
    corridor_room = corridor[0][corridor[1].argmax()]
    assert len(set(owners) | {corridor_room}) == 5
    # every free pixel has a room, and the areas add up to the free area
    assert ((cut.labels > 0) == free).all()
    assert cut.area.sum() == free.sum()
    assert np.array_equal(np.bincount(cut.labels.ravel())[1:], cut.area)
    # each cubicle has one door to the corridor, measured on the plan itself: about 2 m wide
    pairs = {tuple(sorted(p)) for p in zip(cut.doors.room_a.tolist(), cut.doors.room_b.tolist())}
    for o in owners:
        assert tuple(sorted((o, corridor_room))) in pairs
    widths = cut.doors.length_pixels() * PX
    assert np.all((widths > 1.5) & (widths < 2.2))


def test_an_l_shaped_room_is_not_cut():
    free = np.zeros((90, 90), dtype=bool)
    free[1:89, 1:40] = True
    free[50:89, 1:89] = True
    r = rooms.segment_rooms(free, pixel_size=PX, openings=True)
    assert r.count == 1


def test_doors_wider_than_the_corridor_become_doors_and_the_corridor_stays_whole():
    # a 1 m corridor (rows 41-60) between two rooms, with 1.2 m doors facing each other:
    # the doors are wider than the corridor, so the free space does not narrow at them
    free = np.zeros((102, 202), dtype=bool)
    free[1:40, 1:201] = True
    free[41:61, 1:201] = True
    free[62:101, 1:201] = True
    free[40, 90:114] = free[61, 90:114] = True
    plain = rooms.segment_rooms(free, pixel_size=PX, openings=False)
    cut = rooms.segment_rooms(free, pixel_size=PX, openings=True)
    assert plain.count == 2  # the corridor runs into a room through its wide door
    assert cut.count == 3
    corridor, above, below = cut.labels[50, 5], cut.labels[20, 5], cut.labels[80, 5]
    assert len({corridor, above, below}) == 3
    # not split between the doors (a few pixels at the door gaps go to the rooms)
    assert (cut.labels[41:61, 1:201] == corridor).mean() > 0.99
    assert cut.doors.count == 2


def test_chords_are_the_shortest_across_each_opening():
    cut, chords = _openings.cut_openings(cubicles(), pixel_size=PX)
    along_rows = chords[chords[:, 0] == 0]
    assert len(along_rows) == 4  # one per cubicle opening
    assert np.all(along_rows[:, 3] - along_rows[:, 2] + 1 == 40)
    # the cut leaves a quarter of the opening open, in its middle
    for _, y, a, b in along_rows.tolist():
        gap = np.flatnonzero(cut[y, a:b + 1])
        assert 8 <= gap.size <= 12 and abs(gap.mean() - (b - a) / 2) <= 1


def test_openings_need_the_pixel_size():
    with pytest.raises(ArgumentError, match="openings=True needs the pixel size in metres"):
        rooms.segment_rooms(cubicles(), openings=True)
    with pytest.raises(ArgumentError, match="needs a method with the pixel_size option"):
        rooms.segment_rooms(cubicles(), method="paper", openings=True)


def test_cli_rooms_with_openings(tmp_path, capsys):
    import geopandas as gpd
    from PIL import Image

    from indoortopo.cli import main

    plan = tmp_path / "cubicles.png"
    Image.fromarray(cubicles().astype(np.uint8) * 255).save(plan)
    out = tmp_path / "rooms.gpkg"
    # a PNG without a world file is in pixels: refused before any output
    assert main(["rooms", str(plan), "-o", str(out), "--openings", "-q"]) == 2
    assert "openings needs a plan in metres" in capsys.readouterr().err
    assert not out.exists()
    assert main(["rooms", str(plan), "-o", str(out), "--openings", "--pixel-size", "0.05", "-q"]) == 0
    assert len(gpd.read_file(out, layer="rooms")) == 5


def test_virtual_walls_leave_the_middle_open():
    # a row chord of 12 px (columns 3..14) keeps 3 px open around its middle column 8;
    # a column chord of 4 px keeps 1 px
    rr, cc = _openings.virtual_walls(np.array([[0, 5, 3, 14], [1, 7, 20, 23]]))
    assert rr.tolist() == [5] * 9 + [20, 22, 23]
    assert cc.tolist() == [3, 4, 5, 6, 10, 11, 12, 13, 14] + [7, 7, 7]
    assert [a.size for a in _openings.virtual_walls(np.empty((0, 4), np.int64))] == [0, 0]


@settings(max_examples=100, deadline=None)
@given(arrays(bool, st.tuples(st.integers(1, 9), st.integers(1, 40))), st.data())
def test_word_counts_equal_direct_counts(free, data):
    flat, words = _openings._words(free)
    rows, cols = free.shape
    y = data.draw(st.integers(0, rows - 1))
    a = data.draw(st.integers(-3, cols + 3))
    b = data.draw(st.integers(-3, cols + 3))
    lo, hi = max(a, 0), min(b, cols)
    assert _openings._all_free(flat, words, cols, cols, y, a, b) == (lo < hi and bool(free[y, lo:hi].all()))
    if 0 <= a <= b <= cols:
        assert _openings._free_in(flat, words, y * cols + a, y * cols + b) == free[y, a:b].sum()
        for value in (True, False):
            stop = _openings._skip(flat, words, y * cols + a, y * cols + b, value) - y * cols
            run = np.flatnonzero(free[y, a:b] != value)
            assert stop == (a + run[0] if run.size else b)
    t = np.empty(free.shape[::-1], dtype=bool)
    _openings._transpose_into(free, t)  # the big-endian fallback of _transposed
    np.testing.assert_array_equal(t, free.T)


def test_openings_and_furniture_are_the_default_in_metres():
    from indoortopo.io import floorplan_from_array
    from indoortopo.topology.jobs import rooms_job

    free = cubicles()
    both = rooms.segment_rooms(free, pixel_size=PX, openings=True, furniture=True)
    default = rooms.segment_rooms(free, pixel_size=PX)
    assert default.count == 5 and np.array_equal(default.labels, both.labels)
    # without a scale there is nothing to measure openings by: the plain merge method
    assert rooms.segment_rooms(free).count < 5
    assert rooms.segment_rooms(free, method="paper").count < 5
    assert rooms_job(floorplan_from_array(free, pixel_size=PX)).rooms.count == 5
    assert rooms_job(floorplan_from_array(free)).rooms.count < 5
    assert rooms_job(floorplan_from_array(free, pixel_size=PX), openings=False).rooms.count < 5


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 89), st.integers(0, 301), st.integers(1, 3), st.integers(1, 3)),
                max_size=40))
def test_specks_of_the_cut_plan_come_from_the_plans_components(blobs):
    """The cut plan's specks (merge fills them) equal a fresh search of the cut plan."""
    from indoortopo.topology import _methods, clean

    free = cubicles()
    for r, c, h, w in blobs:  # specks anywhere, also touching the openings' chords
        free[r:r + h, c:c + w] = False
    cut, chords, blocked = _openings.cut_plan(free, pixel_size=PX)
    rr, cc = _openings.virtual_walls(chords)
    for area in (0.0025, 0.25, 1.0):
        shared = _methods.cut_specks(blocked, rr, cc, pixel_size=PX, specks_m2=area, persistence=1)
        fresh = clean._blocked_specks(cut, pixel_size=PX, max_area_m2=area)
        if shared.shape == (0, 0):  # none: cut_specks paints no raster
            assert not fresh.any()
        else:
            np.testing.assert_array_equal(shared, fresh)
    assert _methods.cut_specks(blocked, rr, cc, pixel_size=None) is None


@pytest.mark.parametrize("seed", range(3))
def test_specks_of_cut_office_plans_come_from_the_plans_components(seed):
    from indoortopo.topology import _methods, clean
    from indoortopo import synthetic

    free = synthetic.office_floor((300, 400), seed=seed, furniture=0.6, pillars=1.0, noise=1.0).free
    cut, chords, blocked = _openings.cut_plan(free, pixel_size=PX)
    rr, cc = _openings.virtual_walls(chords)
    shared = _methods.cut_specks(blocked, rr, cc, pixel_size=PX)
    np.testing.assert_array_equal(shared, clean._blocked_specks(cut, pixel_size=PX, max_area_m2=0.25))
    assert chords.shape[0] and shared.any()
