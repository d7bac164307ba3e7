"""Turn-by-turn guidance: a hand-made plan of known layout, budgets, distances, outputs, CLI."""

import json
import re

import numpy as np
import pytest
from affine import Affine

from indoortopo import io, synthetic
from indoortopo.cli import main
from indoortopo.errors import ArgumentError, OutputPathError
from indoortopo.routing.guidance import (
    KINDS,
    guidance_dict,
    guidance_job,
    guidance_layer,
    guide,
    render_map,
    write_map,
)
from indoortopo.routing import Router

PIXEL = 0.1  # metres


def known_layout():
    """Room A, door, corridor east, right turn (south), door, room B; 0.1 m pixels.

    ::

        +------+
        |  A   |
        +--  --+--------------------+
        |      corridor (10 px)     |
        +--------------------+      |
                             |      |
                        +---   ---+
                        |    B    |
                        +---------+

    Doors are 4 px wide and 3 px deep (height 2); the corridor is 10 px wide
    (height 5), the rooms 24 x 24 px (height 12).
    """
    free = np.zeros((110, 80), dtype=bool)
    free[1:25, 1:25] = True            # room A
    free[25:28, 10:14] = True          # door A (bottom wall)
    free[28:38, 1:72] = True           # corridor, going east
    free[38:75, 62:72] = True          # corridor, going south after the right turn
    free[75:78, 65:69] = True          # door B (bottom end of the corridor)
    free[78:102, 55:79] = True         # room B
    return free


def centre(rc, pixel=1.0, rows=None):
    """Map point of pixel (row, col): identity frame, or a local y-up frame of ``pixel``."""
    if rows is None:
        return (rc[1] + 0.5, rc[0] + 0.5)
    return ((rc[1] + 0.5) * pixel, (rows - rc[0] - 0.5) * pixel)


A, B = (5, 5), (98, 75)


@pytest.fixture(scope="module")
def layout_plan():
    free = known_layout()
    return io.floorplan_from_array(free, pixel_size=PIXEL)


@pytest.fixture(scope="module")
def layout_job(layout_plan):
    rows = layout_plan.shape[0]
    return guidance_job(layout_plan, centre(A, PIXEL, rows), centre(B, PIXEL, rows))


# --------------------------------------------------------------------------- known layout


def test_known_layout_instructions_in_order(layout_job):
    segs = layout_job.segments
    assert list(segs.kind) == ["room", "door", "corridor", "door", "room"]
    g = layout_job.guidance
    assert [i.kind for i in g.instructions] == ["leave", "corridor", "turn", "arrive"]
    # out of room A heading south, east along the corridor is a left turn; then right (south)
    assert [i.direction for i in g.instructions] == ["", "left", "right", "straight"]
    assert [i.doors for i in g.instructions] == [1, 0, 1, 0]
    assert g.unit == "m"
    text = " ".join(i.text for i in g.instructions)
    marks = ["Leave the room through the door", "follow the corridor", "Turn right",
             "go through the door", "you have arrived"]
    pos = [text.find(m) for m in marks]
    assert -1 not in pos and pos == sorted(pos), text
    # the corridor east ends in the corner where it turns south; the one south ends at door B
    assert g.instructions[1].text.startswith("Turn left and follow the corridor to its end (")
    assert g.instructions[2].text.startswith("Turn right, follow the corridor to its end (")
    assert g.instructions[2].text.endswith(") and go through the door.")


def test_mirrored_layout_turns_the_other_way():
    free = known_layout()[:, ::-1]
    r = Router(free)  # identity transform: y points down, left/right as seen on the image
    cols = free.shape[1]
    route = r.route(centre((A[0], cols - 1 - A[1])), centre((B[0], cols - 1 - B[1])))
    g = guide(r, route)
    assert [i.kind for i in g.instructions] == ["leave", "corridor", "turn", "arrive"]
    assert [i.direction for i in g.instructions] == ["", "right", "left", "straight"]
    assert g.unit == "px"


def test_same_directions_in_pixel_and_map_frames(layout_job):
    free = known_layout()
    r = Router(free)
    g = guide(r, r.route(centre(A), centre(B)))
    assert [i.direction for i in g.instructions] == \
        [i.direction for i in layout_job.guidance.instructions]
    assert [i.length for i in g.instructions] == \
        pytest.approx([i.length / PIXEL for i in layout_job.guidance.instructions])


def test_distances_in_metres_add_up(layout_job):
    g, route = layout_job.guidance, layout_job.route
    assert g.length == pytest.approx(route.length)  # map units are metres here
    assert sum(i.length for i in g.instructions) == pytest.approx(route.length, rel=1e-2)
    d = [(i.dist_from, i.dist_to) for i in g.instructions]
    assert d[0][0] == 0 and d[-1][1] == pytest.approx(route.length)
    assert all(a[1] == b[0] for a, b in zip(d, d[1:]))
    # the corridor east is about 5.5 m from door A to the turn, then ~4.5 m south to door B
    assert 4.5 < g.instructions[1].length < 6.5


def test_budget_on_the_known_layout(layout_job):
    r, route = layout_job.router, layout_job.route
    counts = [guide(r, route, max_instructions=n).count for n in range(1, 7)]
    assert counts == [1, 2, 3, 4, 4, 4]
    one = guide(r, route, max_instructions=1)
    assert one.instructions[0].kind == "go"
    assert re.fullmatch(r"Go to the destination \(15 map units through 2 doors\); you have arrived\.",
                        one.instructions[0].text)
    # with 2 steps the narrowest split is a door (pyramid level 2 = door clearance)
    two = guide(r, route, max_instructions=2)
    assert two.level == 2 and two.instructions[1].level == 2


def test_straight_route_through_a_hall_has_no_turns():
    free = np.zeros((62, 92), dtype=bool)
    free[1:61, 1:91] = True
    r = Router(free, weighting="plain")  # a staircase of pixels between two far corners
    route = r.route(centre((3, 2)), centre((58, 88)))
    g = guide(r, route)
    assert g.count == 1 and g.instructions[0].turns == 0
    assert g.instructions[0].text.startswith("Walk ")


# --------------------------------------------------------------------------- budgets on an office


@pytest.fixture(scope="module")
def office_router():
    plan = synthetic.office_floor((300, 400), seed=1)
    return Router(plan.free, transform=Affine(0.05, 0, 0, 0, -0.05, 15.0))


def _pairs(router, k, seed):
    """``k`` random pairs of open pixels, plus a short pair and the two farthest corners."""
    rng = np.random.default_rng(seed)
    rr, cc = np.nonzero(router.pyramid.height >= 4)
    near = [int(np.argmin((rr - r) ** 2 + (cc - c) ** 2))
            for r, c in ((20, 20), (20, 45), (5, 5), (295, 395))]
    idx = [*near, *rng.choice(rr.size, size=2 * k, replace=False)]
    t = router.transform
    pts = [(t.c + (cc[i] + 0.5) * t.a, t.f + (rr[i] + 0.5) * t.e) for i in idx]
    return list(zip(pts[::2], pts[1::2]))


def test_counts_never_exceed_the_budget(office_router):
    lengths = []
    for a, b in _pairs(office_router, 5, seed=3):
        route = office_router.route(a, b)
        lengths.append(route.length)
        fine = guide(office_router, route, max_instructions=1000, metres_per_pixel=0.05)
        prev = 0
        for n in (1, 2, 3, 5, 8):
            g = guide(office_router, route, max_instructions=n, metres_per_pixel=0.05)
            assert g.count == min(n, fine.count) and g.count >= prev
            prev = g.count
            assert all(i.kind in KINDS for i in g.instructions)
            assert [i.step for i in g.instructions] == list(range(1, g.count + 1))
            assert sum(i.length for i in g.instructions) == pytest.approx(route.length, rel=1e-2)
            assert g.instructions[-1].text.endswith("you have arrived.")
            if n == 1:
                assert g.instructions[0].kind == "go"
    assert max(lengths) > 4 * min(lengths)  # routes of very different lengths


# --------------------------------------------------------------------------- outputs


def test_layer_text_json_and_maps(layout_job, tmp_path):
    g = layout_job.guidance
    layer = layout_job.layers["steps"]
    assert list(layer["step"]) == [1, 2, 3, 4]
    assert {"step", "kind", "direction", "length", "unit", "text", "doors", "turns"} <= set(layer)
    assert layer.geometry.length.sum() == pytest.approx(layout_job.route.length)
    out = io.write_layers(tmp_path / "steps.gpkg", layout_job.layers)
    import geopandas as gpd
    back = gpd.read_file(out[0], layer="steps")
    assert list(back["kind"]) == ["leave", "corridor", "turn", "arrive"]
    d = guidance_dict(g)
    io.write_json(tmp_path / "steps.json", d)
    loaded = json.loads((tmp_path / "steps.json").read_text())
    assert loaded["count"] == 4 and loaded["unit"] == "m"
    assert loaded["thresholds"]["theta"] == 3  # 1.25 x door clearance 2, rounded
    assert g.text.splitlines()[0].startswith("1. Leave the room")
    png = write_map(tmp_path / "map.png", layout_job.router, layout_job.route, g)
    assert png.read_bytes()[:4] == b"\x89PNG"
    svg = write_map(tmp_path / "map.svg", layout_job.router, layout_job.route, g)
    assert b"<svg" in svg.read_bytes()[:1000]
    with pytest.raises(OutputPathError, match=r"must end in \.png or \.svg"):
        write_map(tmp_path / "map.jpg", layout_job.router, layout_job.route, g)
    assert render_map(layout_job.router, layout_job.route, g, fmt="svg").startswith(b"<?xml")
    lay = guidance_layer(g, layout_job.route, transform=layout_job.plan.transform, crs=None)
    assert lay.crs is not None  # a local engineering CRS for the metric frame


def test_bad_arguments(layout_job):
    r, route = layout_job.router, layout_job.route
    for bad in (0, -1, True, 2.5, "5"):
        with pytest.raises(ArgumentError, match="max_instructions must be an integer >= 1"):
            guide(r, route, max_instructions=bad)
    with pytest.raises(ArgumentError, match="router must be an indoortopo.routing.Router"):
        guide("router", route)
    with pytest.raises(ArgumentError, match="metres_per_pixel must be a number > 0"):
        guide(r, route, metres_per_pixel=0)


# --------------------------------------------------------------------------- CLI


@pytest.fixture(scope="module")
def layout_tif(tmp_path_factory):
    free = known_layout()
    path = tmp_path_factory.mktemp("guide") / "plan.tif"
    io.write_raster(path, free.astype(np.uint8) * 255,
                    transform=Affine(PIXEL, 0, 1000.0, 0, -PIXEL, 2000.0), crs="EPSG:25832")
    pts = [(1000.0 + (c + 0.5) * PIXEL, 2000.0 - (r + 0.5) * PIXEL) for r, c in (A, B)]
    return path, pts


def test_cli_guide_writes_everything(layout_tif, tmp_path, capsys):
    path, (a, b) = layout_tif
    out = tmp_path / "steps.gpkg"
    rc = main(["guide", str(path), "--from", str(a[0]), str(a[1]), "--to", str(b[0]), str(b[1]),
               "--max-instructions", "3", "-o", str(out), "--text", str(tmp_path / "s.txt"),
               "--json", str(tmp_path / "s.json"), "--map", str(tmp_path / "s.png"), "-q"])
    assert rc == 0
    printed = capsys.readouterr().out
    assert printed.startswith("1. Leave the room") and "3. " in printed and "4. " not in printed
    import geopandas as gpd
    steps = gpd.read_file(out, layer="steps")
    assert steps.crs.to_epsg() == 25832 and len(steps) == 3
    assert (tmp_path / "s.txt").read_text() == printed
    assert json.loads((tmp_path / "s.json").read_text())["count"] == 3
    assert (tmp_path / "s.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("extra, message", [
    (["--max-instructions", "0"], "--max-instructions must be at least 1"),
    (["--map", "x.jpg"], r"must end in \.png or \.svg"),
    (["--to", "5", "6"], r"goal \(5, 6\) is outside the plan"),
])
def test_cli_bad_input_leaves_no_output(layout_tif, tmp_path, capsys, extra, message, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path, (a, b) = layout_tif
    base = ["guide", str(path), "--from", str(a[0]), str(a[1]), "--to", str(b[0]), str(b[1])]
    rc = main(base + extra + ["-o", str(tmp_path / "s.gpkg"), "--text", str(tmp_path / "s.txt"), "-q"])
    assert rc == 2
    assert re.search(message, capsys.readouterr().err)
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- a visitor can follow it


def _pt(t, x, y):
    """Map point of pixel coordinates (x = col, y = row) under the affine ``t``."""
    return (t.a * x + t.b * y + t.c, t.d * x + t.e * y + t.f)


def _doors_corridor():
    """A 2 m corridor (10 cm pixels) with three offices below it, each with a 0.9 m door."""
    return synthetic.offices_along_corridor(3)


@pytest.mark.parametrize("goal_col, east, text", [
    (86, True, "third door on your right"), (56, True, "second door on your right"),
    (26, True, "first door on your right"), (26, False, "third door on your left"),
    (86, False, "first door on your left")])
def test_destination_is_the_nth_door(goal_col, east, text):
    from indoortopo import io as tio
    from indoortopo.routing.guidance import guide

    plan = tio.floorplan_from_array(_doors_corridor(), pixel_size=0.1)
    r = Router(plan)
    t = plan.transform
    start = _pt(t, 3.5, 11.5) if east else _pt(t, 125.5, 11.5)
    route = r.route(start, _pt(t, goal_col + 0.5, 35.5))
    for n in (1, 3, 5):
        g = guide(r, route, max_instructions=n, metres_per_pixel=0.1)
        lead = "it is the" if n == 1 else "the destination is the"  # N = 1: "Go to the destination (…); it is …"
        assert f"{lead} {text}" in g.instructions[-1].text, g.text
        assert sum(i.length for i in g.instructions) == pytest.approx(route.length, rel=0.01)  # metres


from pathlib import Path  # noqa: E402

IPA = Path(__file__).resolve().parents[3] / "shared" / "data" / "rooms" / "ipa"


_IPA_MAPS = sorted(p.stem for p in IPA.glob("*.png")
                   if not p.stem.endswith(("_furnitures", "_gt_segmentation"))) if IPA.is_dir() else []


@pytest.mark.data
@pytest.mark.slow
@pytest.mark.skipif(not IPA.is_dir(), reason=f"the ipa maps are not in {IPA}")
@pytest.mark.parametrize("name", _IPA_MAPS or ["office_a"])
def test_random_routes_on_ipa_maps_read_like_directions(name):
    import re

    from indoortopo import io as tio
    from indoortopo.routing.guidance import MIN_LENGTH, guide

    plan = tio.read_floorplan(IPA / f"{name}.png", pixel_size=0.05)
    r = Router(plan)
    rng = np.random.default_rng(20)
    rr, cc = np.nonzero(r.pyramid.height >= 3)
    t = plan.transform
    done = 0
    for _ in range(24):
        i, j = rng.integers(rr.size, size=2)
        if r.parts[rr[i], cc[i]] != r.parts[rr[j], cc[j]]:
            continue
        route = r.route(_pt(t, cc[i] + 0.5, rr[i] + 0.5), _pt(t, cc[j] + 0.5, rr[j] + 0.5))
        if route.length < 2 * MIN_LENGTH:
            continue
        done += 1
        facing = float(rng.uniform(0, 360))
        for n, f in ((3, None), (5, None), (10, None), (5, facing)):
            g = guide(r, route, max_instructions=n, metres_per_pixel=0.05, facing=f)
            ins = g.instructions
            assert 1 <= len(ins) <= n
            assert sum(x.length for x in ins) == pytest.approx(route.length, rel=0.01)  # metres
            for k, x in enumerate(ins):
                assert x.length >= MIN_LENGTH or len(ins) == 1, g.text
                assert "past 1 turn" not in x.text and "continue past" not in x.text
                for m in re.finditer(r"\bturn\b(?! (left|right))", x.text):
                    raise AssertionError(f"a turn without a direction: {x.text}")
                if k:
                    assert x.direction in ("left", "right", "straight")
                    prev = ins[k - 1]
                    # the same action again needs a turn or a door between
                    assert not (x.regions[0] == prev.regions[1] and x.direction == "straight"
                                and prev.doors == 0), g.text
    assert done >= 6


def test_waypoints_are_named_and_end_a_step():
    from indoortopo import io as tio
    from indoortopo.routing.guidance import guide

    plan = tio.floorplan_from_array(_doors_corridor(), pixel_size=0.1)
    r = Router(plan)
    t = plan.transform
    route = r.route(_pt(t, 3.5, 11.5), _pt(t, 86.5, 35.5), via=[_pt(t, 26.5, 35.5)])
    w = int(route.waypoint_index[1])
    for n in (1, 3, 5):
        g = guide(r, route, max_instructions=n, metres_per_pixel=0.1)
        ends = [i for i in g.instructions if i.text.endswith("to waypoint 1.")]
        assert len(ends) == 1 and ends[0].stop == w, g.text
        assert len(g.instructions) >= 2  # a waypoint always ends a step, even with N = 1
        assert len(g.instructions) <= max(n, 2)
        assert sum(i.length for i in g.instructions) == pytest.approx(route.length, rel=0.01)
        # out of the first office, the goal is the second door on the right
        assert "the destination is the second door on your right" in g.instructions[-1].text


def test_doors_on_the_other_side_are_not_counted():
    # offices on both sides: walking east the two offices to the north are on the left
    from indoortopo import io as tio
    from indoortopo.routing.guidance import guide

    free = np.zeros((72, 130), bool)
    free[25:45, 1:128] = True
    for c0 in (15, 45, 75):
        free[47:69, c0:c0 + 22] = True
        free[45:47, c0 + 7:c0 + 16] = True
    for c0 in (30, 60):
        free[1:23, c0:c0 + 22] = True
        free[23:25, c0 + 7:c0 + 16] = True
    plan = tio.floorplan_from_array(free, pixel_size=0.1)
    r = Router(plan)
    t = plan.transform
    south = guide(r, r.route(_pt(t, 3.5, 35.5), _pt(t, 86.5, 58.5)), metres_per_pixel=0.1)
    assert "the destination is the third door on your right" in south.text, south.text
    north = guide(r, r.route(_pt(t, 3.5, 35.5), _pt(t, 71.5, 10.5)), metres_per_pixel=0.1)
    assert "the destination is the second door on your left" in north.text, north.text


# --------------------------------------------------------------------------- where the person is


@pytest.mark.parametrize("facing, where", [
    (180, "ahead"), (0, "behind you"), (90, "on your right"), (270, "on your left"),
    (-90, "on your left"), (540, "ahead")])
def test_leave_the_room_through_the_door_seen_from_the_facing(layout_job, facing, where):
    # room A's door is in its south wall, south-east of the start (5, 5)
    g = guide(layout_job.router, layout_job.route, metres_per_pixel=PIXEL, facing=facing)
    assert g.instructions[0].text.startswith(f"Leave the room through the door {where} ("), g.text
    plain = layout_job.guidance.instructions
    assert [i.text for i in g.instructions[1:]] == [i.text for i in plain[1:]]  # only the start changes


def test_facing_in_the_pixel_frame_is_the_image_top():
    free = known_layout()
    r = Router(free)  # identity transform: y down, north = the image's top
    route = r.route(centre(A), centre(B))
    assert guide(r, route, facing=90).instructions[0].text.startswith(
        "Leave the room through the door on your right")


@pytest.mark.parametrize("facing, lead", [(90, "Follow the corridor"), (270, "Turn around, follow"),
                                          (0, "Turn right, follow"), (180, "Turn left, follow")])
def test_a_start_in_the_corridor_turns_from_the_facing(facing, lead):
    plan = io.floorplan_from_array(_doors_corridor(), pixel_size=0.1)
    r = Router(plan)
    t = plan.transform
    route = r.route(_pt(t, 3.5, 11.5), _pt(t, 86.5, 35.5))  # east along the corridor
    g = guide(r, route, metres_per_pixel=0.1, facing=facing)
    assert g.instructions[0].text.startswith(lead), g.text
    assert "the destination is the third door on your right" in g.text


def test_exit_door_by_distance_without_a_facing():
    # one room with a door east (near the start) and one south (far): routes through each
    free = np.zeros((70, 70), bool)
    free[1:41, 1:41] = True               # the start room
    free[15:21, 41:43] = True             # east door
    free[41:43, 5:11] = True              # south door
    free[1:69, 43:53] = True              # corridor east of the room, running south
    free[43:53, 1:53] = True              # corridor south of the room
    r = Router(free)
    near = guide(r, r.route(centre((18, 36)), centre((3, 48))))
    assert near.instructions[0].text.startswith("Leave the room through the nearest door"), near.text
    far = guide(r, r.route(centre((18, 36)), centre((50, 3))))
    assert far.instructions[0].text.startswith("Leave the room through the second-nearest door"), far.text
    for bad in (float("nan"), "north", True):
        with pytest.raises(ArgumentError, match="facing must be a compass bearing in degrees"):
            guide(r, near and r.route(centre((18, 36)), centre((3, 48))), facing=bad)


def test_corridor_end_only_where_the_corridor_ends():
    plan = io.floorplan_from_array(_doors_corridor(), pixel_size=0.1)
    r = Router(plan)
    t = plan.transform
    # a side door is no end of the corridor; its place is counted instead
    side = guide(r, r.route(_pt(t, 3.5, 11.5), _pt(t, 56.5, 35.5)), metres_per_pixel=0.1)
    assert "to its end" not in side.text and "second door on your right" in side.text, side.text
    # a T: from the first office east to the corridor's east end, then on into an open room
    free = _doors_corridor()
    free[5:17, 127:129] = False  # the corridor's east wall ...
    free = np.pad(free, ((0, 0), (0, 30)))
    free[1:45, 130:155] = True   # ... and a room east of it, reached through an opening
    free[8:14, 127:130] = True
    plan = io.floorplan_from_array(free, pixel_size=0.1)
    r = Router(plan)
    t = plan.transform
    g = guide(r, r.route(_pt(t, 26.5, 35.5), _pt(t, 145.5, 40.5)), metres_per_pixel=0.1)
    assert "turn right, follow the corridor to its end" in g.text.lower(), g.text


def test_cross_the_hall_between_two_offices():
    # office A - door - an open hall (much wider than the offices) - door - office B
    free = np.zeros((90, 150), bool)
    free[1:21, 1:31] = True            # office A
    free[21:24, 12:20] = True          # its door
    free[24:88, 1:149] = True          # the hall
    free[21:24, 130:138] = True        # office B's door
    free[1:21, 119:149] = True         # office B
    free[3:19, 33:117] = True          # a third office between them, entered from the hall
    free[19:24, 70:78] = True
    plan = io.floorplan_from_array(free, pixel_size=0.1)
    r = Router(plan)
    t = plan.transform
    g = guide(r, r.route(_pt(t, 15.5, 2.5), _pt(t, 134.5, 2.5)), metres_per_pixel=0.1)
    assert r.rooms.max_height.max() >= 1.5 * np.median(r.rooms.max_height)  # the hall is one
    text = g.text.lower()
    assert text.startswith("1. leave the room through the door") and "cross the hall" in text, g.text
    assert sum(i.length for i in g.instructions) == pytest.approx(g.length, rel=0.01)


def test_cli_facing(layout_tif, tmp_path, capsys):
    path, (a, b) = layout_tif
    base = ["guide", str(path), "--from", str(a[0]), str(a[1]), "--to", str(b[0]), str(b[1]),
            "-o", str(tmp_path / "s.gpkg"), "-q"]
    assert main(base + ["--facing", "90"]) == 0  # east: room A's door (south) is on the right
    assert capsys.readouterr().out.startswith("1. Leave the room through the door on your right (")
    assert main(base + ["--facing", "nan"]) == 2
    assert "facing must be a compass bearing in degrees" in capsys.readouterr().err


@pytest.mark.slow
def test_readme_examples_are_what_the_code_says():
    # the five example texts of the README are those docs/guidance_examples.py prints
    import importlib.util

    root = Path(__file__).resolve().parents[2]
    spec = importlib.util.spec_from_file_location("guidance_examples", root / "docs" / "guidance_examples.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    readme = (root / "README.md").read_text(encoding="utf-8")
    examples = mod.examples()
    assert len(examples) == 5
    for k, (title, plan, a, b, via, n, facing) in enumerate(examples, start=1):
        block = re.search(rf"\*\*{k}\. {re.escape(title)}\*\*[^\n]*\n\n```\n(.*?)```", readme, re.S)
        assert block is not None, title
        got = guidance_job(plan, a, b, via=via, max_instructions=n, facing=facing).guidance.text
        assert block.group(1) == got, (title, got)
