"""Multi-floor buildings: file format, validation, vertical adjacency, routes across floors, CLI."""

import dataclasses
import json
import re

import numpy as np
import pytest
from affine import Affine
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from indoortopo.building import sample as bs
from indoortopo import io, synthetic
from indoortopo.building import (
    Building,
    BuildingRouter,
    Connector,
    Floor,
    building_rooms,
    building_route,
    load_building,
    route_legs_layer,
    validate_building,
)
from indoortopo.cli import main
from indoortopo.errors import ArgumentError, FloorplanError, FormatError, InputFileError
from indoortopo.routing import Router

from office_building import ELEVATOR, ROOM_A, ROOM_B, SQ2, STAIRS, office, xy



def two_floors(*, cost=5.0, plans=None):
    free = office()
    plan = io.floorplan_from_array(free, pixel_size=1.0)
    p0, p1 = plans or (plan, plan)
    return Building([Floor("F0", 0, 0.0, p0), Floor("F1", 1, 3.0, p1)],
                    [Connector("S", "stairs", ["F0", "F1"], Point(xy(*STAIRS)), cost=cost),
                     Connector("E", "elevator", ["F0", "F1"], Point(xy(*ELEVATOR)), cost=cost)])


# --------------------------------------------------------------------------- routes


def test_route_between_rooms_above_each_other_uses_the_nearer_connector():
    b = two_floors()
    r = building_route(b, (*xy(*ROOM_A), "F0"), (*xy(*ROOM_A), "F1"), weighting="plain")
    # room A (7, 8) -> door (4, 8) -> (3, 8) -> stairs (2, 2): 3 + 1 + 5 + sqrt 2, on each floor
    assert [t.connector for t in r.transfers] == ["S"]
    assert [leg.floor for leg in r.legs] == ["F0", "F1"]
    assert r.legs[0].to_connector == "S" and r.legs[1].from_connector == "S"
    assert r.length == pytest.approx(2 * (9 + SQ2))
    assert r.cost == pytest.approx(2 * (9 + SQ2) + 5.0)
    assert r.instructions[1] == "take the stairs S up to level 1 (floor F1)"
    east = building_route(b, (*xy(*ROOM_B), "F1"), (*xy(*ROOM_B), "F0"), weighting="plain")
    assert [t.connector for t in east.transfers] == ["E"]
    assert east.instructions[1] == "take the elevator E down to level 0 (floor F0)"


def test_step_free_and_prefer_elevators_take_the_elevator():
    b = two_floors()
    start, goal = (*xy(*ROOM_A), "F0"), (*xy(*ROOM_A), "F1")
    sf = building_route(b, start, goal, weighting="plain", step_free=True)
    assert [t.connector for t in sf.transfers] == ["E"]
    # (3, 8) -> elevator (2, 39): 30 + sqrt 2
    assert sf.length == pytest.approx(2 * (34 + SQ2))
    assert sf.cost == pytest.approx(2 * (34 + SQ2) + 5.0)
    pe = building_route(b, start, goal, weighting="plain", prefer_elevators=True)
    assert [t.connector for t in pe.transfers] == ["E"]
    near = building_route(b, start, goal, weighting="plain", prefer_elevators=True, stairs_penalty=10.0)
    assert [t.connector for t in near.transfers] == ["S"]  # the detour (50 m) is more than 10 m


@pytest.mark.parametrize("weighting", ["plain", "height", "blend"])
def test_legs_add_up_to_the_total(weighting):
    b = two_floors()
    r = building_route(b, (*xy(*ROOM_B), "F0"), (*xy(*ROOM_A), "F1"), weighting=weighting)
    assert sum(leg.length for leg in r.legs) == pytest.approx(r.length)
    assert sum(leg.cost for leg in r.legs) == pytest.approx(r.walk_cost)
    assert r.walk_cost + r.connector_cost == pytest.approx(r.cost)
    layer = route_legs_layer(r, b)
    assert list(layer["floor"]) == ["F0", "F1"]
    assert layer["length"].sum() == pytest.approx(r.length)
    assert layer.geometry.length.sum() == pytest.approx(r.length)
    assert (layer["total_cost"] == r.cost).all()


@pytest.mark.parametrize("weighting", ["plain", "height"])
def test_single_floor_cost_equals_the_floor_router(weighting):
    plan = io.floorplan_from_array(office(), pixel_size=1.0)
    b = Building([Floor("F0", 0, 0.0, plan)])
    r = building_route(b, (*xy(*ROOM_A), "F0"), (*xy(*ROOM_B), "F0"), weighting=weighting)
    ref = Router(plan, weighting=weighting).route(xy(*ROOM_A), xy(*ROOM_B))
    assert r.cost == pytest.approx(ref.cost, rel=1e-12)
    assert r.length == pytest.approx(ref.length, rel=1e-12)
    assert len(r.legs) == 1 and r.transfers == ()


def test_same_floor_route_may_use_another_floor():
    # the corridor is cut between the rooms on F0 but open on F1
    cut = office()
    cut[1:4, 20] = False
    p0 = io.floorplan_from_array(cut, pixel_size=1.0)
    p1 = io.floorplan_from_array(office(), pixel_size=1.0)
    b = two_floors(plans=(p0, p1))
    r = building_route(b, (*xy(*ROOM_A), "F0"), (*xy(*ROOM_B), "F0"), weighting="plain")
    assert [leg.floor for leg in r.legs] == ["F0", "F1", "F0"]
    assert [t.connector for t in r.transfers] == ["S", "E"]


def test_floor_without_connectors_is_unreachable():
    plan = io.floorplan_from_array(office(), pixel_size=1.0)
    b = Building([Floor("F0", 0, 0.0, plan), Floor("F1", 1, 3.0, plan), Floor("F2", 2, 6.0, plan)],
                 [Connector("S", "stairs", ["F0", "F1"], Point(xy(*STAIRS)))])
    assert any(p.where == "floor F2" and "unreachable" in p.message for p in b.problems())
    with pytest.raises(ArgumentError, match="floor 'F2' has no connector .* unreachable from floor 'F0'"):
        building_route(b, (*xy(*ROOM_A), "F0"), (*xy(*ROOM_A), "F2"))
    with pytest.raises(ArgumentError, match="no step-free connector"):
        building_route(b, (*xy(*ROOM_A), "F0"), (*xy(*ROOM_A), "F1"), step_free=True)


def test_unreachable_part_is_reported():
    cut = office()
    cut[4, 8] = False  # room A is closed on F1
    p0 = io.floorplan_from_array(office(), pixel_size=1.0)
    b = two_floors(plans=(p0, io.floorplan_from_array(cut, pixel_size=1.0)))
    with pytest.raises(ArgumentError, match="no route from start"):
        building_route(b, (*xy(*ROOM_B), "F0"), (*xy(*ROOM_A), "F1"))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from([ROOM_A, ROOM_B, (2, 20), (9, 6)]), st.sampled_from([ROOM_A, ROOM_B, (2, 30)]),
       st.floats(0.0, 60.0), st.floats(0.0, 60.0))
def test_route_is_the_best_connector_choice(a, z, cost_s, cost_e):
    """Exactness: the cost equals the minimum over connectors of floor-router costs."""
    plan = io.floorplan_from_array(office(), pixel_size=1.0)
    b = Building([Floor("F0", 0, 0.0, plan), Floor("F1", 1, 3.0, plan)],
                 [Connector("S", "stairs", ["F0", "F1"], Point(xy(*STAIRS)), cost=cost_s),
                  Connector("E", "elevator", ["F0", "F1"], Point(xy(*ELEVATOR)), cost=cost_e)])
    r = building_route(b, (*xy(*a), "F0"), (*xy(*z), "F1"), weighting="plain")
    router = Router(plan, weighting="plain")
    best = min(router.route(xy(*a), xy(*c)).cost + cost + router.route(xy(*c), xy(*z)).cost
               for c, cost in ((STAIRS, cost_s), (ELEVATOR, cost_e)))
    assert r.cost == pytest.approx(best)
    assert sum(leg.length for leg in r.legs) == pytest.approx(r.length)


def test_default_connector_costs_from_elevation():
    plan = io.floorplan_from_array(office(), pixel_size=1.0)
    b = Building([Floor("F0", 0, 0.0, plan), Floor("F1", 1, 3.5, plan), Floor("F2", 2, 7.0, plan)],
                 [Connector("S", "stairs", ["F0", "F1", "F2"], Point(xy(*STAIRS))),
                  Connector("R", "ramp", ["F0", "F1"], Point(xy(*ROOM_A))),
                  Connector("E", "elevator", ["F0", "F2"], Point(xy(*ELEVATOR)), cost=30, cost_unit="s")])
    assert b.traversal_metres("S", "F0", "F2") == pytest.approx(4.0 * 7.0)
    assert b.traversal_metres("R", "F1", "F0") == pytest.approx(12.0 * 3.5)
    assert b.traversal_metres("E", "F0", "F2") == pytest.approx(30 * 1.3)  # one step between served floors
    assert b.connector("S").step_free is False and b.connector("E").step_free is True


# --------------------------------------------------------------------------- rooms


def test_building_rooms_have_floor_and_vertical_adjacency():
    b = two_floors()
    res = building_rooms(b)
    rooms = res.layers["rooms"]
    assert sorted(set(rooms["floor"])) == ["F0", "F1"]
    n0 = res.floors["F0"].rooms.count
    assert len(rooms) == 2 * n0 and rooms["room_key"].is_unique
    adj = res.layers["adjacency"]
    vert = adj[adj["kind"] != "door"]
    assert sorted(vert["connector"]) == ["E", "S"]
    assert set(vert["floor_a"]) == {"F0"} and set(vert["floor_b"]) == {"F1"}
    labels = res.floors["F0"].rooms.labels
    s = vert[vert["connector"] == "S"].iloc[0]
    assert s["room_a"] == labels[STAIRS] and s["room_b"] == labels[STAIRS] and s["metres"] == 5.0
    assert s["step_free"] == 0
    doors = adj[adj["kind"] == "door"]
    assert len(doors) == 2 * res.floors["F0"].rooms.doors.count
    con = res.layers["connectors"]
    assert len(con) == 4 and set(con["floor"]) == {"F0", "F1"}
    for key in ("rooms", "doors", "adjacency", "connectors"):
        assert "floor" in res.layers[key].columns


# --------------------------------------------------------------------------- file and validation


def write_building(tmp_path, *, connectors=None, floors=None, fmt="yaml"):
    free = office()
    t = io.floorplan_from_array(free, pixel_size=1.0).transform
    io.write_raster(tmp_path / "f0.tif", free.astype("uint8") * 255, transform=t, crs="EPSG:25832")
    io.write_raster(tmp_path / "f1.tif", free.astype("uint8") * 255, transform=t, crs="EPSG:25832")
    feats = connectors if connectors is not None else [
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": list(xy(*STAIRS))},
         "properties": {"id": "S", "kind": "stairs", "floors": ["F0", "F1"]}},
        {"type": "Feature", "geometry": Polygon([(37, 8), (41, 8), (41, 11), (37, 11)]).__geo_interface__,
         "properties": {"id": "E", "kind": "elevator", "floors": "F0,F1", "cost": 40, "cost_unit": "s"}}]
    (tmp_path / "conn.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    spec = {"name": "test", "floors": floors or [
        {"id": "F0", "level": 0, "elevation": 0.0, "raster": "f0.tif"},
        {"id": "F1", "level": 1, "elevation": 3.0, "raster": "f1.tif"}],
        "connectors": "conn.geojson"}
    path = tmp_path / f"building.{fmt}"
    if fmt == "json":
        path.write_text(json.dumps(spec))
    else:
        import yaml
        path.write_text(yaml.safe_dump(spec))
    return path


@pytest.mark.parametrize("fmt", ["yaml", "json"])
def test_load_building_file(tmp_path, fmt):
    b = load_building(write_building(tmp_path, fmt=fmt))
    assert b.floor_ids == ("F0", "F1") and b.name == "test"
    assert b.connector("E").floors == ("F0", "F1") and b.connector("E").cost_unit == "s"
    # the polygon's walkable pixel nearest its representative point, inside the corridor
    assert b.access("E", "F0")[0] in (1, 2, 3) and b.access("E", "F0")[1] >= 37
    assert b.access("S", "F1") == STAIRS
    assert validate_building(tmp_path / f"building.{fmt}") == []


def test_validate_reports_what_is_wrong(tmp_path):
    feats = [
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": [0.5, 0.5]},  # corner wall
         "properties": {"id": "W", "kind": "stairs", "floors": ["F0", "F1"]}},
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": list(xy(*STAIRS))},
         "properties": {"id": "U", "kind": "ramp", "floors": ["F0", "F9"]}},
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": list(xy(*ELEVATOR))},
         "properties": {"id": "D", "kind": "elevator", "floors": ["F0", "F1"], "floor": "F2"}},
    ]
    floors = [{"id": "F0", "raster": "f0.tif"}, {"id": "F1", "raster": "f1.tif"},
              {"id": "F2", "raster": "missing.tif"}]
    path = write_building(tmp_path, connectors=feats, floors=floors)
    msgs = [str(p) for p in validate_building(path)]
    assert any("floor F2" in m and "missing.tif" in m and "does not exist" in m for m in msgs)
    assert any("connector W" in m and "in a wall" in m for m in msgs)
    assert any("connector U" in m and "'F9', which is not in the building" in m for m in msgs)
    assert any("connector D" in m and "drawn on floor 'F2' but does not serve it" in m for m in msgs)
    with pytest.raises(FormatError, match=r"error\(s\)"):
        load_building(path)
    assert main(["building", "validate", "-q", str(path)]) == 2


def test_bad_building_files(tmp_path):
    with pytest.raises(InputFileError, match="does not exist"):
        load_building(tmp_path / "nope.yaml")
    (tmp_path / "b.txt").write_text("x")
    with pytest.raises(FormatError, match="must end in .yaml"):
        load_building(tmp_path / "b.txt")
    (tmp_path / "b.json").write_text("{\"floors\": []}")
    with pytest.raises(FormatError, match="'floors' must be a non-empty list"):
        load_building(tmp_path / "b.json")


def test_floor_in_another_crs_that_reprojects_off_the_first_floor_cannot_be_aligned():
    # the same local grid read as EPSG:3857 lands about 500 km west of the EPSG:25832 floor
    free = office()
    p0 = io.floorplan_from_array(free, pixel_size=1.0, crs="EPSG:25832")
    p1 = io.floorplan_from_array(free, pixel_size=1.0, crs="EPSG:3857")
    with pytest.raises(FloorplanError,
                       match="EPSG:3857 .* EPSG:25832.*does not overlap floor 'A'.*cannot be aligned"):
        Building([Floor("A", 0, 0.0, p0), Floor("B", 1, 3.0, p1)])


def test_bad_arguments():
    plan = io.floorplan_from_array(office(), pixel_size=1.0)
    with pytest.raises(ArgumentError, match="kind must be one of"):
        Connector("X", "lift", ["A", "B"], Point(0, 0))
    with pytest.raises(ArgumentError, match="used twice"):
        Building([Floor("A", 0, 0.0, plan), Floor("A", 1, 3.0, plan)])
    b = two_floors()
    with pytest.raises(ArgumentError, match="floor 'F7' is not in the building"):
        building_route(b, (*xy(*ROOM_A), "F0"), (*xy(*ROOM_A), "F7"))
    with pytest.raises(ArgumentError, match=r"start must be \(x, y, floor\)"):
        building_route(b, (1.0, 2.0), (*xy(*ROOM_A), "F1"))
    with pytest.raises(ArgumentError, match="weighting must be one of"):
        BuildingRouter(b, weighting="fast")


# --------------------------------------------------------------------------- sample and CLI


def test_sample_building_files_match_the_generator():
    b = load_building(bs.building_path())
    sample = bs.sample_building()
    assert b.floor_ids == ("F1", "F2")
    assert np.array_equal(b.floor("F1").plan.free, sample.floor1)
    assert np.array_equal(b.floor("F2").plan.free, sample.floor2)
    data = json.loads(bs.building_path().with_name("sample_connectors.geojson").read_text())
    assert data["features"] == sample.connectors
    assert b.floor("F2").plan.crs == b.floor("F1").plan.crs
    assert validate_building(bs.building_path()) == []


def test_cli_building_rooms_and_route(tmp_path):
    import geopandas as gpd
    path = write_building(tmp_path)
    out = tmp_path / "b.gpkg"
    assert main(["building", "rooms", str(path), "-o", str(out), "-q"]) == 0
    rooms = gpd.read_file(out, layer="rooms")
    assert set(rooms["floor"]) == {"F0", "F1"}
    adj = gpd.read_file(out, layer="adjacency")
    assert set(adj["kind"]) == {"door", "stairs", "elevator"}
    assert len(gpd.read_file(out, layer="connectors")) == 4
    rp = tmp_path / "r.gpkg"
    x, y = xy(*ROOM_A)
    assert main(["building", "route", str(path), "--from", str(x), str(y), "F0", "--to", str(x), str(y),
                 "F1", "--step-free", "--weighting", "plain", "-o", str(rp), "-q"]) == 0
    legs = gpd.read_file(rp, layer="routes")
    assert list(legs["floor"]) == ["F0", "F1"] and list(legs["to_conn"]) == ["E", ""]
    assert legs["length"].sum() == pytest.approx(legs["total_len"].iloc[0])
    assert main(["building", "route", str(path), "--from", "1", "2", "--to", str(x), str(y), "F1",
                 "-o", str(rp), "-q"]) == 2
    assert main(["building"]) == 2


def test_cli_route_on_the_sample(tmp_path, capsys):
    rp = tmp_path / "r.gpkg"
    x0, y0 = synthetic.SAMPLE_ORIGIN
    args = ["building", "route", str(bs.building_path()), "--from", str(x0 + 10), str(y0 - 10), "F1",
            "--to", str(x0 + 10), str(y0 - 10), "F2", "-o", str(rp), "-q"]
    assert main(args) == 0
    assert "take the stairs S1 up to level 1 (floor F2)" in capsys.readouterr().out
    assert main(args + ["--step-free"]) == 0
    assert "take the elevator E1 up to level 1 (floor F2)" in capsys.readouterr().out


def test_connectors_from_a_geopackage_and_inline(tmp_path):
    import geopandas as gpd
    import yaml
    path = write_building(tmp_path)
    gdf = gpd.GeoDataFrame({"id": ["S", "E"], "kind": ["stairs", "elevator"],
                            "floors": ["F0,F1", "['F0', 'F1']"], "cost": [5.0, np.nan],
                            "step_free": [0, 1]},
                           geometry=[Point(xy(*STAIRS)), Point(xy(*ELEVATOR))], crs="EPSG:25832")
    gdf.to_file(tmp_path / "conn.gpkg", layer="connectors", driver="GPKG")
    spec = yaml.safe_load(path.read_text())
    spec["connectors"] = "conn.gpkg"
    path.write_text(yaml.safe_dump(spec))
    b = load_building(path)
    assert [c.floors for c in b.connectors] == [("F0", "F1"), ("F0", "F1")]
    assert b.connector("S").cost == 5.0 and b.connector("E").cost is None
    assert b.connector("S").step_free is False and b.connector("E").step_free is True
    # inline, with a shape per floor: the stairs land one pixel further east on F1
    spec["connectors"] = [{"id": "S", "kind": "stairs", "floors": ["F0", "F1"], "floor": "F0",
                           "x": xy(*STAIRS)[0], "y": xy(*STAIRS)[1]},
                          {"id": "S", "floor": "F1", "x": xy(2, 3)[0], "y": xy(2, 3)[1]}]
    path.write_text(yaml.safe_dump(spec))
    b = load_building(path)
    assert b.access("S", "F0") == STAIRS and b.access("S", "F1") == (2, 3)
    assert b.connector("S").kind == "stairs"


# --------------------------------------------------------------------------- statistics


def test_building_hotspots_use_vertical_adjacency_and_floor_of_events():
    import geopandas as gpd
    from indoortopo.building import building_room_graph
    from indoortopo.stats import building_hotspots, floor_summary
    res = building_rooms(two_floors())
    rooms, adj = building_room_graph(res)
    lab = res.floors["F0"].rooms.labels
    uid = {(f, r): u for f, r, u in zip(rooms["floor"], rooms["floor_room"], rooms["room_id"])}
    corridor0, corridor1 = uid[("F0", lab[STAIRS])], uid[("F1", lab[STAIRS])]
    pairs = {tuple(sorted(p)) for p in zip(adj["room_a"], adj["room_b"])}
    assert (min(corridor0, corridor1), max(corridor0, corridor1)) in pairs
    assert sorted(set(adj["kind"])) == ["door", "elevator", "stairs"]
    _, flat = building_room_graph(res, vertical=False)
    assert set(flat["kind"]) == {"door"} and len(flat) == len(adj) - 2
    # 3 events in room A on F1, 1 in room B on F0
    pts = [Point(xy(*ROOM_A))] * 3 + [Point(xy(*ROOM_B))]
    events = gpd.GeoDataFrame({"floor": ["F1", "F1", "F1", "F0"]}, geometry=pts, crs=rooms.crs)
    hs = building_hotspots(res, events, permutations=99, seed=1)
    lay = hs.layer
    a1 = uid[("F1", lab[ROOM_A])]
    b0 = uid[("F0", lab[ROOM_B])]
    counts = dict(zip(lay["room_id"], lay["n_events"]))
    assert counts[a1] == 3 and counts[b0] == 1 and sum(counts.values()) == 4
    assert corridor1 in hs.weights.neighbors[corridor0]
    flat_hs = building_hotspots(res, events, vertical=False, permutations=99, seed=1)
    assert corridor1 not in flat_hs.weights.neighbors[corridor0]
    assert lay.geometry.geom_equals(rooms.geometry).all()  # shifted back
    summary = floor_summary(hs)
    assert list(summary["floor"]) == ["F0", "F1", "building"]
    assert summary["rooms"].tolist()[-1] == len(rooms)
    with pytest.raises(ArgumentError, match="events need a field 'floor'"):
        building_hotspots(res, events.drop(columns="floor"))
    with pytest.raises(ArgumentError, match="not in the building: F9"):
        building_hotspots(res, events.assign(floor="F9"))


def test_cli_building_hotspots(tmp_path, capsys):
    import geopandas as gpd
    path = write_building(tmp_path)
    pts = [Point(xy(*ROOM_A))] * 3 + [Point(xy(*ROOM_B))]
    gpd.GeoDataFrame({"floor": ["F1", "F1", "F1", "F0"]}, geometry=pts, crs="EPSG:25832").to_file(
        tmp_path / "events.gpkg", driver="GPKG")
    out = tmp_path / "hot.gpkg"
    assert main(["building", "hotspots", str(path), "--events", str(tmp_path / "events.gpkg"),
                 "--permutations", "99", "-o", str(out), "-q"]) == 0
    lay = gpd.read_file(out, layer="hotspots")
    assert lay["n_events"].sum() == 4 and set(lay["floor"]) == {"F0", "F1"}
    assert "building" in capsys.readouterr().out
    # the same significance options as 'indoortopo hotspots'
    out2 = tmp_path / "hot2.gpkg"
    assert main(["building", "hotspots", str(path), "--events", str(tmp_path / "events.gpkg"),
                 "--fdr", "--alpha", "0.1", "-o", str(out2), "-q"]) == 0
    params = json.loads((tmp_path / "hot2_global.json").read_text())["parameters"]
    assert (params["fdr"], params["alpha"], params["p_values"]) == (True, 0.1, "normal")
    out3 = tmp_path / "hot3.gpkg"
    rc = main(["building", "hotspots", str(path), "--events", str(tmp_path / "events.gpkg"),
               "--fdr", "--p-values", "permutation", "--permutations", "99", "-o", str(out3), "-q"])
    err = capsys.readouterr().err
    assert rc == 2 and re.search(r"use at least \d+ permutations", err), err
    assert not out3.exists()


# --------------------------------------------------------------------------- guidance across floors


def _walk_length_sum(g):
    return sum(i.length for i in g.instructions)


@pytest.mark.parametrize("n", [1, 2, 3, 5, 8])
def test_guidance_across_two_floors_names_the_connector(n):
    from indoortopo.building import BuildingInstruction, guide_building
    from indoortopo.routing.guidance import Instruction
    b = two_floors()
    r = building_route(b, (*xy(*ROOM_A), "F0"), (*xy(*ROOM_A), "F1"), weighting="plain")
    g = guide_building(r, max_instructions=n)
    changes = [i for i in g.instructions if i.kind == "floor_change"]
    assert [i.text for i in changes] == ["Take the stairs S up to level 1."]
    c = changes[0]
    assert (c.connector, c.connector_kind, c.floor, c.to_floor, c.to_level, c.length) == \
        ("S", "stairs", "F0", "F1", 1, 0.0)
    # the rule: at most max(N, walking legs) + floor changes; here 2 walking legs
    assert g.count <= max(n, 2) + len(r.transfers)
    assert g.budgets and min(g.budgets) >= 1 and sum(g.budgets) <= max(n, 2)
    # the walking steps before the change are on F0, after it on F1; the last one arrives
    k = g.instructions.index(c)
    assert {i.floor for i in g.instructions[:k]} == {"F0"} and {i.floor for i in g.instructions[k + 1:]} == {"F1"}
    assert g.instructions[k - 1].text.endswith("the stairs S.") or "the stairs S" in g.instructions[k - 1].text
    assert "destination" not in " ".join(i.text for i in g.instructions[:k])
    assert g.instructions[-1].text.endswith("you have arrived.")
    # metres: pixel_size 1 -> the lengths add up to the route length, steps chain
    assert g.unit == "m"
    assert _walk_length_sum(g) == pytest.approx(r.length, rel=1e-2)
    assert g.length == pytest.approx(r.length, rel=1e-9)
    assert [i.step for i in g.instructions] == list(range(1, g.count + 1))
    for a, z in zip(g.instructions, g.instructions[1:]):
        assert z.dist_from == pytest.approx(a.dist_to)
    assert all(isinstance(i, BuildingInstruction) and isinstance(i, Instruction) for i in g.instructions)
    with pytest.raises(dataclasses.FrozenInstanceError, match="cannot assign to field 'text'"):
        c.text = "x"  # frozen


def test_guidance_elevator_down_and_budget_of_one_per_leg():
    from indoortopo.building import guide_building
    b = two_floors()
    r = building_route(b, (*xy(*ROOM_B), "F1"), (*xy(*ROOM_B), "F0"), weighting="plain")
    g = guide_building(r, max_instructions=1)
    # N = 1 < 2 walking legs: each leg still gets one step -> max(1, 2) + 1 = 3
    assert g.count == 3 and g.budgets == (1, 1)
    assert g.instructions[1].text == "Take the elevator E down to level 0."
    assert g.instructions[0].text.startswith("Go to the elevator E (")
    assert _walk_length_sum(g) == pytest.approx(r.length, rel=1e-2)


def test_guidance_on_a_route_through_another_floor_and_a_long_ride():
    from indoortopo.building import guide_building
    cut = office()
    cut[1:4, 20] = False
    p0 = io.floorplan_from_array(cut, pixel_size=1.0)
    p1 = io.floorplan_from_array(office(), pixel_size=1.0)
    r = building_route(two_floors(plans=(p0, p1)), (*xy(*ROOM_A), "F0"), (*xy(*ROOM_B), "F0"),
                       weighting="plain")
    for n in (1, 3, 4, 6):
        g = guide_building(r, max_instructions=n)
        assert g.rides == 2 and g.count <= max(n, 3) + 2
        assert [i.text for i in g.instructions if i.kind == "floor_change"] == \
            ["Take the stairs S up to level 1.", "Take the elevator E down to level 0."]
        assert _walk_length_sum(g) == pytest.approx(r.length, rel=1e-2)
    # an elevator ride from level 0 to level 2 through level 1 is one instruction
    plan = io.floorplan_from_array(office(), pixel_size=1.0)
    b3 = Building([Floor("F0", 0, 0.0, plan), Floor("F1", 1, 3.0, plan), Floor("F2", 2, 6.0, plan)],
                  [Connector("E", "elevator", ["F0", "F1", "F2"], Point(xy(*ELEVATOR)))])
    r3 = building_route(b3, (*xy(*ROOM_A), "F0"), (*xy(*ROOM_B), "F2"), weighting="plain")
    import dataclasses

    from indoortopo.building import Leg, Transfer
    assert len(r3.transfers) == 1  # the router rides F0 -> F2 directly
    # the same ride told as two floor steps with a zero-length leg on F1 in between
    t = r3.transfers[0]
    half = dict(kind=t.kind, metres=t.metres / 2, cost=t.cost / 2)
    via_f1 = Leg("F1", r3.legs[1].geometry, 0.0, 0.0, "E", "E", None)
    r3b = dataclasses.replace(r3, legs=(r3.legs[0], via_f1, r3.legs[1]),
                              transfers=(Transfer("E", from_floor="F0", to_floor="F1", **half),
                                         Transfer("E", from_floor="F1", to_floor="F2", **half)))
    for route in (r3, r3b):
        g3 = guide_building(route, max_instructions=4)
        changes = [i for i in g3.instructions if i.kind == "floor_change"]
        assert [i.text for i in changes] == ["Take the elevator E up to level 2."]
        assert (changes[0].floor, changes[0].to_floor) == ("F0", "F2")
        assert g3.count <= 4 + 1 and _walk_length_sum(g3) == pytest.approx(r3.length, rel=1e-2)


def test_guidance_bad_arguments():
    from indoortopo.building import guide_building
    r = building_route(two_floors(), (*xy(*ROOM_A), "F0"), (*xy(*ROOM_A), "F1"), weighting="plain")
    with pytest.raises(ArgumentError, match="max_instructions must be an integer >= 1"):
        guide_building(r, max_instructions=0)
    with pytest.raises(ArgumentError, match="broute must be an indoortopo.building.BuildingRoute"):
        guide_building("route")
    import dataclasses
    with pytest.raises(ArgumentError, match="needs the BuildingRouter"):
        guide_building(dataclasses.replace(r, router=None))


def test_cli_building_route_text(tmp_path, capsys):
    path = write_building(tmp_path)
    rp, tp = tmp_path / "r.gpkg", tmp_path / "steps.txt"
    x, y = xy(*ROOM_A)
    assert main(["building", "route", str(path), "--from", str(x), str(y), "F0", "--to", str(x), str(y),
                 "F1", "--weighting", "plain", "-o", str(rp), "--text", str(tp),
                 "--max-instructions", "3", "-q"]) == 0
    lines = tp.read_text().splitlines()
    assert "Take the stairs S up to level 1." in [ln.split(". ", 1)[1] for ln in lines]
    assert len(lines) <= 3 + 1 and lines[0].startswith("1. ")
    assert capsys.readouterr().out.startswith("1. ")
    assert main(["building", "route", str(path), "--from", str(x), str(y), "F0", "--to", str(x), str(y),
                 "F1", "-o", str(rp), "--text", str(tmp_path / "s.docx"), "-q"]) == 2
    assert main(["building", "route", str(path), "--from", str(x), str(y), "F0", "--to", str(x), str(y),
                 "F1", "-o", str(rp), "--text", str(tp), "--max-instructions", "0", "-q"]) == 2


# --------------------------------------------------------------------------- hostile and non-finite files (issue 18)


def test_building_file_alias_bomb_and_oversize_are_refused_with_status_2(tmp_path, monkeypatch, capsys):
    path = write_building(tmp_path)
    bomb = "a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n" + "".join(
        f"{b}: &{b} [{', '.join([f'*{a}'] * 9)}]\n" for a, b in zip("abcdefgh", "bcdefghi"))
    path.write_text(bomb + "name: *i\n" + path.read_text())
    with pytest.raises(FormatError, match=r"building file .*building.yaml expands to more than \d+ values"):
        load_building(path)
    assert main(["building", "validate", "-q", str(path)]) == 2
    assert "billion laughs" in capsys.readouterr().err
    monkeypatch.setattr(io.formats, "YAML_MAX_BYTES", 50)
    path = write_building(tmp_path)
    with pytest.raises(FormatError, match=r"building.yaml has \d+ bytes, more than the 50 bytes"):
        load_building(path)


@pytest.mark.parametrize("key, value, where", [
    ("elevation", float("inf"), "floor F1"), ("elevation", float("nan"), "floor F1"),
    ("level", float("nan"), "floor F1"), ("walking_speed", float("inf"), "building")])
def test_building_numbers_must_be_finite(tmp_path, key, value, where):
    path = write_building(tmp_path)
    import yaml
    spec = yaml.safe_load(path.read_text())
    if key == "walking_speed":
        spec[key] = value
    else:
        spec["floors"][1][key] = value
    path.write_text(yaml.safe_dump(spec))
    msgs = [str(p) for p in validate_building(path)]
    assert any(m.startswith(f"error: {where}") and f"building.yaml" in m and f"'{key}' must be" in m
               for m in msgs), msgs
    with pytest.raises(FormatError, match=f"'{key}' must be"):
        load_building(path)


def test_inline_connector_coordinates_must_be_finite(tmp_path):
    path = write_building(tmp_path)
    import yaml
    spec = yaml.safe_load(path.read_text())
    spec["connectors"] = [{"id": "S", "kind": "stairs", "floors": ["F0", "F1"], "x": float("inf"), "y": 3.0}]
    path.write_text(yaml.safe_dump(spec))
    with pytest.raises(FormatError, match=r"building.yaml: connector 'S': 'x' must be a finite number, got inf"):
        load_building(path)
    spec["connectors"] = [{"id": "E", "kind": "elevator", "floors": ["F0", "F1"],
                           "polygon": [[37, 8], [41, float("nan")], [41, 11]]}]
    path.write_text(yaml.safe_dump(spec))
    with pytest.raises(FormatError, match=r"connector 'E': 'polygon y' must be a finite number, got nan"):
        load_building(path)


def test_first_floor_in_a_geographic_crs_is_refused(tmp_path):
    path = write_building(tmp_path)
    free = office()
    io.write_raster(tmp_path / "f0.tif", free.astype("uint8") * 255,
                    transform=Affine(1e-5, 0, 7.0, 0, -1e-5, 48.0), crs="EPSG:4326")
    msgs = [str(p) for p in validate_building(path)]
    assert any(m.startswith("error: floor F0") and "geographic CRS WGS 84 (EPSG:4326)" in m
               and "gdalwarp" in m and "the first floor sets the building's grid" in m for m in msgs), msgs
