"""Scans: unknown space read from occupancy grids, ray fragments, the island property, turned plans."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from indoortopo.topology import _scans
from indoortopo import io, synthetic
from indoortopo.errors import ArgumentError, FloorplanError
from indoortopo.topology.jobs import rooms_job
from indoortopo.topology.rooms import segment_rooms

from test_io import ROS_IMAGE, ros_map, write_test_raster

ROSE2 = Path(__file__).resolve().parents[3] / "shared" / "data" / "rooms" / "rose2-dev"
EIGHT = np.ones((3, 3), dtype=bool)


# ---------------------------------------------------------------------------
# reading unknown space
# ---------------------------------------------------------------------------


def test_ros_yaml_unknown_between_the_thresholds(tmp_path):
    fp = io.read_floorplan(ros_map(tmp_path))
    # p = (255 - v) / 255: 205 -> 0.196 (not < free_thresh, <= occupied_thresh 0.65): unknown;
    # 0, 49, 50 -> p >= 0.80: occupied; 254, 255 free.
    np.testing.assert_array_equal(fp.unknown, [[False, True, False, False], [False, False, False, False]])
    assert "unknown where occupancy <= occupied_thresh=0.65" in fp.source


def test_ros_yaml_unknown_negate1(tmp_path):
    fp = io.read_floorplan(ros_map(tmp_path, negate=1))
    # p = v / 255: 50 -> 0.19608 unknown; 205, 254, 255 occupied; 0, 49 free.
    np.testing.assert_array_equal(fp.unknown, [[False, False, False, False], [False, True, False, False]])


def test_ros_yaml_unknown_off(tmp_path):
    assert io.read_floorplan(ros_map(tmp_path), unknown=None).unknown is None


def _scan_png(tmp_path, grey=205, name="scan.png"):
    img = np.full((40, 50), grey, np.uint8)
    img[5:35, 5:45] = 0
    img[6:34, 6:44] = 254
    path = tmp_path / name
    write_test_raster(path, img, driver="PNG")
    return path, img


@pytest.mark.parametrize("grey", [205, 127, 128])
def test_png_auto_detects_the_unknown_grey(tmp_path, grey):
    path, img = _scan_png(tmp_path, grey)
    fp = io.read_floorplan(path)
    np.testing.assert_array_equal(fp.unknown, img == grey)
    assert "(auto)" in fp.source
    assert not (fp.unknown & fp.free).any()


def test_png_explicit_unknown_value_and_off(tmp_path):
    path, img = _scan_png(tmp_path, 90)
    assert io.read_floorplan(path).unknown is None  # 90 is not a grey the auto rule looks for
    np.testing.assert_array_equal(io.read_floorplan(path, unknown=90).unknown, img == 90)
    assert io.read_floorplan(_scan_png(tmp_path, 205, "b.png")[0], unknown=None).unknown is None


def test_png_without_unknown_grey(tmp_path):
    img = np.zeros((30, 30), np.uint8)
    img[3:27, 3:27] = 255
    img[10, 3:27] = 200
    write_test_raster(tmp_path / "p.png", img, driver="PNG")
    assert io.read_floorplan(tmp_path / "p.png").unknown is None


def test_unknown_option_is_checked(tmp_path):
    path, _ = _scan_png(tmp_path)
    with pytest.raises(ArgumentError, match="unknown must be 'auto', None or the grey value"):
        io.read_floorplan(path, unknown="grey")
    with pytest.raises(ArgumentError, match="unknown must be"):
        io.read_floorplan(path, unknown=True)


def test_floorplan_unknown_must_fit_and_not_overlap_free():
    free = np.zeros((3, 3), bool)
    free[1, 1] = True
    t = io.floorplan_from_array(free).transform
    with pytest.raises(FloorplanError, match="overlaps Floorplan.free"):
        io.Floorplan(free, t, None, "x", free.copy())
    with pytest.raises(FloorplanError, match="bool array of the plan's shape"):
        io.Floorplan(free, t, None, "x", np.zeros((2, 3), bool))


# ---------------------------------------------------------------------------
# rays and fragments
# ---------------------------------------------------------------------------


def ray_scan():
    """A 30 x 40 room in unknown space, with rays out of it and an isolated fragment."""
    free = np.zeros((60, 90), bool)
    blocked_wall = np.zeros_like(free)
    free[10:40, 10:50] = True
    blocked_wall[9:41, 9:51] = True
    blocked_wall[10:40, 10:50] = False
    # three one-pixel rays through gaps in the right wall into unknown space
    for r in (15, 25, 35):
        free[r, 50:80] = True
        blocked_wall[r, 50] = False
    free[50:53, 60:66] = True  # an isolated fragment, 18 px
    unknown = ~free & ~blocked_wall
    return free, unknown


def test_ray_fragment_unassigned_rays_merged():
    free, unknown = ray_scan()
    r = segment_rooms(free, unknown=unknown, pixel_size=0.05)
    assert "scan" in r.notes
    assert r.count == 1  # the rays join the room they come from
    assert (r.labels[free][:, ] > 0).sum() == free.sum() - 18
    assert (r.labels[50:53, 60:66] == 0).all()
    assert (r.labels[15, 50:80] == r.labels[20, 20]).all()
    assert r.unassigned == 18
    assert r.walkable.sum() + r.unassigned == free.sum()


def test_fragment_kept_without_unknown_neighbours():
    free, unknown = ray_scan()
    unknown[48:55, 58:68] = False  # the fragment is walled in: a tiny room, not a ray
    r = segment_rooms(free, unknown=unknown, pixel_size=0.05)
    assert r.unassigned == 0 and r.labels[51, 62] > 0


def unwalled_scan(walled):
    """ray_scan with a 0.6 m2 block of free space (12 x 20 px at 0.05 m) in unknown space, or walled in."""
    free, unknown = ray_scan()
    free[50:53, 60:66] = False
    free[44:56, 56:76] = True
    unknown[43:57, 55:77] = False if walled else ~free[43:57, 55:77]
    unknown[44:56, 56:76] = False
    return free, unknown


def test_unwalled_fragment_left_out(monkeypatch):
    free, unknown = unwalled_scan(walled=False)
    r = segment_rooms(free, unknown=unknown, pixel_size=0.05)
    assert r.count == 1 and r.unassigned == 240 and (r.labels[44:56, 56:76] == 0).all()
    assert r.walkable.sum() + r.unassigned == free.sum()
    monkeypatch.setattr(_scans, "UNWALLED_M2", None)  # without the rule: too large for a ray fragment, a room
    r = segment_rooms(free, unknown=unknown, pixel_size=0.05)
    assert r.count == 2 and r.unassigned == 0


def test_walled_speck_of_the_same_size_is_a_room():
    free, unknown = unwalled_scan(walled=True)
    r = segment_rooms(free, unknown=unknown, pixel_size=0.05)
    assert r.count == 2 and r.unassigned == 0 and (r.labels[44:56, 56:76] == r.labels[50, 60]).all()


def test_unwalled_fragments_by_border_share():
    # a 4 x 4 speck has 44 pairs (pixel, blocked 8-neighbour): 10 along each side, 1 at each corner
    free = np.zeros((10, 20), bool)
    free[2:6, 2:6] = True                      # walled all round: 0 of 44 unknown
    free[2:6, 12:16] = True
    unknown = np.zeros_like(free)
    unknown[1:7, 11] = True                    # the left side and its two corners: 12 of 44 unknown
    got = _scans.unwalled_fragments(free, unknown, 16, 0.25)
    assert got[2:6, 12:16].all() and got.sum() == 16
    assert not _scans.unwalled_fragments(free, unknown, 16, 0.3).any()
    unknown[1, 11:17] = True                   # and the top side with its right corner: 23 of 44
    assert _scans.unwalled_fragments(free, unknown, 16, 0.52).sum() == 16
    assert not _scans.unwalled_fragments(free, unknown, 16, 0.53).any()
    assert not _scans.unwalled_fragments(free, unknown, 15, 0.25).any()  # larger than the limit


def niche_scan():
    """A 3 x 4 m scanned room with a 0.8 x 0.9 m niche behind a 0.4 m gap in its right wall (0.05 m pixels)."""
    free = np.zeros((100, 120), bool)
    free[10:70, 10:90] = True
    free[30:46, 92:110] = True
    free[34:42, 90:92] = True
    return walled_scan(free, np.s_[0:0])


def test_niche_smaller_than_a_room_joins_it(monkeypatch):
    free, unknown = niche_scan()
    r = segment_rooms(free, unknown=unknown, pixel_size=0.05)
    assert r.count == 1 and (r.labels[free] == 1).all() and r.area.sum() == free.sum()
    monkeypatch.setattr(_scans, "ABSORB_M2", 0.5)  # the old limit keeps the niche apart
    r = segment_rooms(free, unknown=unknown, pixel_size=0.05)
    assert r.count == 2 and r.labels[38, 100] != r.labels[40, 50]
    assert _scans.islands(r, free) == 0


def test_scan_false_segments_as_a_drawing():
    free, unknown = ray_scan()
    r = segment_rooms(free, unknown=unknown, pixel_size=0.05, scan=False)
    assert r.notes == "" and r.unassigned == 0 and (r.labels[free] > 0).all()


def test_unknown_mask_checked():
    free, _ = ray_scan()
    with pytest.raises(ArgumentError, match="unknown must be a bool mask of the plan's shape"):
        segment_rooms(free, unknown=np.zeros((3, 3), bool))


# ---------------------------------------------------------------------------
# dotted walls
# ---------------------------------------------------------------------------


def test_line_gaps_closes_the_gaps_of_a_dotted_row():
    occ = np.zeros((5, 30), bool)
    occ[2, 0:30:3] = True  # a wall dotted every third pixel: gaps of 2
    free = ~occ
    got = _scans._line_gaps(occ, free, 2, 20, 0.3)
    want = np.zeros_like(occ)
    want[1:4, 1:27] = True  # the row and a pixel either side, between the first and the last dot
    want[:, 0:30:3] = False
    np.testing.assert_array_equal(got, want)
    assert not _scans._line_gaps(occ, free, 1, 20, 0.3).any()  # gaps wider than allowed
    assert not _scans._line_gaps(occ, free, 2, 29, 0.3).any()  # a run shorter than a wall
    assert not _scans._line_gaps(occ, free, 2, 20, 0.5).any()  # too sparse (10 of 28 pixels)


@pytest.mark.parametrize("seed", range(4))
def test_dotted_columns_are_the_rows_of_the_transpose(seed):
    rng = np.random.default_rng(seed)
    shape = (int(rng.integers(5, 90)), int(rng.integers(60, 200)))  # more than one block of 64 columns
    occ = rng.random(shape) < rng.uniform(0.1, 0.6)
    free = ~occ & (rng.random(shape) < 0.8)
    got = np.zeros(shape, dtype=bool)
    _scans._dotted_cols(occ, free, got, 3, 8, 0.3)
    want = _scans._line_gaps(np.ascontiguousarray(occ.T), np.ascontiguousarray(free.T), 3, 8, 0.3).T
    assert want.any()
    np.testing.assert_array_equal(got, want)


def walled_scan(free, line):
    """(free, unknown) of a scan: ``free`` walled in by a pixel of occupied space, and the blocked pixels of
    ``line`` (an index) occupied too; the rest is unknown."""
    wall = ndimage.binary_dilation(free, EIGHT) & ~free
    wall[line] = ~free[line]
    return free, ~free & ~wall


def dotted_wall_scan():
    """Two 2 x 2.5 m rooms (0.05 m pixels) split by a wall seen as dots every third pixel (0.1 m gaps)."""
    free = np.zeros((70, 110), bool)
    free[10:60, 10:100] = True
    free[10:60, 55] = np.arange(10, 60) % 3 != 0
    return walled_scan(free, np.s_[10:60, 55])


def test_dotted_wall_splits_a_scan(monkeypatch):
    free, unknown = dotted_wall_scan()
    r = segment_rooms(free, unknown=unknown, pixel_size=0.05)
    assert r.count == 2
    assert r.labels[30, 30] != r.labels[30, 80]
    assert (r.labels[10:60, 10:55] == r.labels[30, 30]).all() or \
        (r.labels[10:60, 10:54] == r.labels[30, 30]).all()
    assert (r.labels[free] > 0).all() and r.area.sum() == free.sum()
    assert _scans.islands(r, free) == 0 and r.doors.count >= 1
    monkeypatch.setattr(_scans, "WALL_GAP_M", None)  # without the rule the gaps join the halves
    assert segment_rooms(free, unknown=unknown, pixel_size=0.05).count == 1


def long_wall_scan():
    """A 6 m long room beside a 6 m corridor (0.05 m pixels); the wall between them is seen as 0.75 m pieces with
    0.75 m gaps (wider than a dotted wall's gaps, as wide as a door): half of it is occupied."""
    free = np.zeros((110, 140), bool)
    free[10:100, 10:130] = True                     # 4.5 x 6 m: the room (rows 10-69) and the corridor (71-99)
    free[70, 10:130] = (np.arange(10, 130) - 10) % 30 >= 15
    return walled_scan(free, np.s_[70, 10:130])


def test_long_wall_with_door_wide_gaps_splits_a_scan(monkeypatch):
    free, unknown = long_wall_scan()
    r = segment_rooms(free, unknown=unknown, pixel_size=0.05)
    assert r.count == 2
    assert r.labels[40, 70] != r.labels[85, 70]
    assert (r.labels[free] > 0).all() and r.area.sum() == free.sum()
    assert _scans.islands(r, free) == 0 and r.doors.count >= 1
    monkeypatch.setattr(_scans, "LONG_WALL_GAP_M", None)  # the dotted walls' 0.5 m gaps alone leave it open
    assert segment_rooms(free, unknown=unknown, pixel_size=0.05).count == 1


def desk_row_scan():
    """A 4.5 x 6 m room (0.05 m pixels) with a row of four 0.75 x 0.5 m desks across it from the left wall,
    0.6 m apart (a long wall to the scan rules: 62 % occupied, door-wide gaps), and a 1.2 m passage to the
    right wall."""
    free = np.zeros((110, 140), bool)
    free[10:100, 10:130] = True
    for c0 in (10, 37, 64, 91):
        free[50:60, c0:c0 + 15] = False
    return walled_scan(free, np.s_[50:60, 10:130])


def test_room_cut_by_a_desk_row_is_one_room(monkeypatch):
    free, unknown = desk_row_scan()
    r = segment_rooms(free, unknown=unknown, pixel_size=0.05)
    assert r.count == 1 and r.doors.count == 0
    assert (r.labels[free] == 1).all() and r.area.sum() == free.sum()
    monkeypatch.setattr(_scans, "OUTLINE_SHARE", None)  # the long wall alone cuts it in two at the desks
    r = segment_rooms(free, unknown=unknown, pixel_size=0.05)
    assert r.count == 2 and r.labels[30, 70] != r.labels[80, 70]
    assert _scans.islands(r, free) == 0


def two_halves_and_a_room():
    """Labels by hand: a 10 x 20 px room cut into halves 1 and 2 (a 10 px border), and room 3 behind a wall,
    joined to half 2 by a 2 px door."""
    free = np.zeros((14, 36), bool)
    free[2:12, 2:33] = True
    free[2:12, 22] = False
    free[6:8, 22] = True
    labels = np.zeros(free.shape, np.int32)
    labels[2:12, 2:12] = 1
    labels[2:12, 12:23] = 2
    labels[2:12, 23:33] = 3
    labels[~free] = 0
    return free, labels


def test_outline_perimeter_fills_the_clutter_inside_a_room():
    free, labels = two_halves_and_a_room()
    np.testing.assert_array_equal(_scans.outline_perimeter(labels, free, 3), [0, 36, 38, 36])
    free[5:7, 5:7] = False  # a 2 x 2 px desk inside half 1: its rim is not outline
    labels[~free] = 0
    np.testing.assert_array_equal(_scans.outline_perimeter(labels, free, 3), [0, 36, 38, 36])
    free[2:4, 15] = False  # a blocked piece against the outer wall is the wall's: its rim is outline
    labels[~free] = 0
    np.testing.assert_array_equal(_scans.outline_perimeter(labels, free, 3), [0, 36, 42, 36])  # 5 new, 1 gone


def test_merge_outlines_joins_the_halves_not_the_room_behind_the_door():
    from indoortopo.topology.pyramid import contraction_pyramid

    free, labels = two_halves_and_a_room()
    pairs = _scans.label_pairs(labels, contraction_pyramid(free)._padded)
    per = _scans.outline_perimeter(labels, free, 3)  # halves: border 10 of outline 36 (0.28); door 2 of 36
    lut = np.arange(4, dtype=np.int64)
    out = _scans.merge_outlines(lut, pairs, per, 0.15)
    assert out[0] == 0 and out[1] == out[2] and out[3] != out[2]
    assert (_scans.merge_outlines(lut, pairs, per, 0.3) == lut).all()  # 0.28 is under 0.3
    border = np.zeros(free.shape, bool)
    border[2:12, 11:13] = True
    # across an opening the openings cut, or along the gaps of a wall the scan rules found, they stay apart
    assert (_scans.merge_outlines(lut, pairs, per, 0.15, cuts=border) == lut).all()
    assert (_scans.merge_outlines(lut, pairs, per, 0.15, walls=border, open_share=0.04) == lut).all()
    assert _scans.merge_outlines(lut, pairs, per, 0.15, walls=border, open_share=0.0)[1] == out[2]


# ---------------------------------------------------------------------------
# turned plans
# ---------------------------------------------------------------------------


def turned_two_rooms(angle):
    """Two 3 m rooms joined by a 1 m door, drawn upright and turned by ``angle`` degrees."""
    up = np.zeros((120, 200), bool)
    up[30:90, 30:95] = True
    up[30:90, 100:165] = True
    up[50:70, 95:100] = True
    return _scans.turn(up, -angle), up


@pytest.mark.parametrize("angle", [12.0, 20.0, -25.0])
def test_dominant_angle_and_turn_back(angle):
    free, up = turned_two_rooms(angle)
    first, _ = _scans.dominant_angle(free)
    a, agreement = _scans.wall_angle(free)
    assert abs(a - angle) < 1.0 and agreement > 0.2
    assert abs(a - angle) <= abs(first - angle)
    assert abs(_scans.dominant_angle(_scans.turn(free, a))[0]) < 1.5


def test_turned_scan_two_rooms_one_door():
    free, _ = turned_two_rooms(20.0)
    unknown = ~ndimage.binary_dilation(free, EIGHT, iterations=2)
    r = segment_rooms(free, unknown=unknown, pixel_size=0.05)
    assert "segmented upright" in r.notes
    assert r.count == 2 and r.doors.count == 1
    assert (r.labels[free] > 0).all() and (r.labels[~free] == 0).all()
    # the door is the 1 m (20 px) opening
    assert 15 <= r.doors.length_pixels()[0] <= 25
    assert r.area.sum() == free.sum()


def test_sample_back_of_an_untouched_plan_is_the_identity():
    free, _ = turned_two_rooms(0.0)
    labels = ndimage.label(free)[0].astype(np.int32)
    np.testing.assert_array_equal(_scans.sample_back(labels, free, 0.0), labels)


# ---------------------------------------------------------------------------
# invariants: islands, partition, areas
# ---------------------------------------------------------------------------


def check_scan_invariants(r, free):
    labels = r.labels
    assert labels.shape == free.shape
    assert (labels[~free] == 0).all()  # no furniture on a scan by default: rooms are on free pixels
    np.testing.assert_array_equal(np.bincount(labels.ravel(), minlength=r.count + 1)[1:], r.area)
    assert (r.area > 0).all()
    assert r.walkable.sum() + r.unassigned == free.sum()
    assert (labels[r.rep[:, 0], r.rep[:, 1]] == np.arange(1, r.count + 1)).all()
    h = ndimage.distance_transform_cdt(free, metric="chessboard")
    assert (ndimage.maximum(h, labels, np.arange(1, r.count + 1)) == r.max_height).all()
    assert _scans.islands(r, free) == 0


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 10_000), angle=st.sampled_from([0.0, 3.0, 17.0, -31.0]),
       clutter=st.floats(0.0, 0.4))
def test_scan_invariants_on_generated_plans(seed, angle, clutter):
    plan = synthetic.office_floor((220, 300), seed=seed, furniture=clutter, noise=clutter / 4)
    free = _scans.turn(plan.free, angle) if angle else plan.free
    unknown = ~ndimage.binary_dilation(free, EIGHT, iterations=3)
    r = segment_rooms(free, unknown=unknown, pixel_size=0.05)
    check_scan_invariants(r, free)


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 10_000), furniture=st.floats(0.0, 0.5))
def test_no_island_on_generated_drawings(seed, furniture):
    plan = synthetic.office_floor((200, 260), seed=seed, furniture=furniture)
    r = segment_rooms(plan.free, pixel_size=0.05)
    assert _scans.islands(r, plan.free) == 0


def test_islands_counts_a_missing_door():
    free = np.zeros((9, 19), bool)
    free[1:8, 1:9] = free[1:8, 10:18] = True
    free[3:6, 9] = True
    r = segment_rooms(free)
    assert _scans.islands(r, free) == 0
    from dataclasses import replace
    no_doors = replace(r, doors=replace(r.doors, room_a=r.doors.room_a[:0], room_b=r.doors.room_b[:0]))
    assert _scans.islands(no_doors, free) == 1


def test_rooms_job_on_a_scan_reports_the_kind(tmp_path):
    free, unknown = ray_scan()
    img = np.where(free, 254, np.where(unknown, 205, 0)).astype(np.uint8)
    write_test_raster(tmp_path / "s.png", img, driver="PNG")
    plan = io.read_floorplan(tmp_path / "s.png", pixel_size=0.05)
    messages = []
    res = rooms_job(plan, progress=lambda f, m: messages.append(m))
    assert any("the plan is a scan" in m for m in messages)
    assert any("ray fragments left unassigned" in m for m in messages)
    area = res.layers["rooms"].area.sum()
    assert area + res.rooms.unassigned * 0.05 ** 2 == pytest.approx(plan.free_area)


@pytest.mark.skipif(not ROSE2.is_dir(), reason=f"shared data {ROSE2} is absent")
def test_no_island_on_the_shared_scans():
    for path in sorted(ROSE2.glob("*_map[0-9]*.png"))[::4] + sorted((ROSE2 / "wild").glob("*.yaml"))[:4]:
        if path.name.endswith("_gt_colored.png"):
            continue
        fp = io.read_floorplan(path)
        r = segment_rooms(fp.free, unknown=fp.unknown, pixel_size=0.05)
        assert _scans.islands(r, fp.free) == 0, path.name


# ---------------------------------------------------------------------------
# command line
# ---------------------------------------------------------------------------


def _scan_file(tmp_path):
    free, unknown = ray_scan()
    img = np.where(free, 254, np.where(unknown, 205, 0)).astype(np.uint8)
    path = tmp_path / "scan.png"
    write_test_raster(path, img, driver="PNG")
    return path, free


def test_cli_scan_and_no_scan(tmp_path, capsys):
    from indoortopo import cli

    path, free = _scan_file(tmp_path)
    assert cli.main(["rooms", str(path), "--pixel-size", "0.05", "-o", str(tmp_path / "a.gpkg"),
                     "--labels", str(tmp_path / "a.tif")]) == 0
    assert "the plan is a scan" in capsys.readouterr().err
    assert cli.main(["rooms", str(path), "--pixel-size", "0.05", "-o", str(tmp_path / "b.gpkg"),
                     "--labels", str(tmp_path / "b.tif"), "--no-scan"]) == 0
    assert "the plan is a scan" not in capsys.readouterr().err
    import rasterio
    with rasterio.open(tmp_path / "a.tif") as a, rasterio.open(tmp_path / "b.tif") as b:
        la, lb = a.read(1), b.read(1)
    assert (la[free] == 0).sum() == 18 and (lb[free] > 0).all()  # the fragment: unassigned on a scan only
    assert cli.main(["rooms", str(path), "--pixel-size", "0.05", "-o", str(tmp_path / "c.gpkg"),
                     "--unknown", "none", "-q"]) == 0  # no unknown space read: a drawing


def test_cli_bad_unknown_exits_2(tmp_path, capsys):
    from indoortopo import cli

    path, _ = _scan_file(tmp_path)
    assert cli.main(["rooms", str(path), "-o", str(tmp_path / "x.gpkg"), "--unknown", "grey", "-q"]) == 2
    assert "--unknown must be a grey value" in capsys.readouterr().err
    assert not (tmp_path / "x.gpkg").exists()


# ---------------------------------------------------------------------------
# narrow doors
# ---------------------------------------------------------------------------


def three_room_scan(gap):
    """Three 2 x 2 m rooms (0.05 m pixels) in unknown space: a 1 m door, then a ``gap``-pixel gap."""
    free = np.zeros((60, 150), bool)
    wall = np.zeros_like(free)
    wall[9:51, 9:141] = True
    for c0 in (10, 55, 100):
        free[10:50, c0:c0 + 40] = True
    free[20:40, 50:55] = True  # 1.0 m door
    free[27:27 + gap, 95:100] = True  # the gap, 5 px long
    base = io.floorplan_from_array(free, pixel_size=0.05)
    return io.Floorplan(base.free, base.transform, None, "three rooms", ~free & ~wall)


@pytest.mark.parametrize("gap, narrow", [(6, 1), (12, 0)])
def test_narrow_door_marked_and_reported(gap, narrow):
    plan = three_room_scan(gap)
    messages = []
    res = rooms_job(plan, progress=lambda f, m: messages.append(m))
    doors = res.layers["doors"]
    through_gap = doors[doors.geometry.centroid.x > 95 * 0.05]  # the gap's door, east of the wide one
    assert len(through_gap) == 1
    assert float(through_gap.width.iloc[0]) == pytest.approx(gap * 0.05)
    assert through_gap.narrow.tolist() == [narrow]
    assert doors.narrow.tolist() == (doors.width < 0.5).astype(int).tolist()
    report = [m for m in messages if "narrower than 0.5 m" in m]
    k = int(doors.narrow.sum())
    assert report == ([f"{k} of {len(doors)} doors narrower than 0.5 m: gaps in scanned walls or between clutter, "
                       "check them (doors layer field narrow = 1)"] if k else [])


def test_narrow_needs_the_pixel_size():
    from indoortopo.topology import vector

    res = rooms_job(three_room_scan(6))
    kw = {"transform": res.plan.transform, "crs": res.plan.crs}
    assert vector.door_layer(res.rooms, **kw).narrow.tolist() == [0] * res.rooms.doors.count
    assert vector.door_layer(res.rooms, pixel_size=0.05, **kw).narrow.tolist() == res.layers["doors"].narrow.tolist()
    assert res.rooms.doors.narrow(0.05, min_width_m=0.2).tolist() == [False] * res.rooms.doors.count
