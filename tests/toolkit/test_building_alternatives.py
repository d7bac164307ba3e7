"""Buildings: alternative routes across floors, waypoints, and the CLI for both."""

import json

import numpy as np
import pytest
from shapely.geometry import Point

from indoortopo.building import sample as bs
from indoortopo import io, synthetic
from indoortopo.routing.alternatives import alternatives
from indoortopo.building import (
    MAX_SHARING,
    Building,
    BuildingRouter,
    Connector,
    Floor,
    building_alternatives,
    building_alternatives_layer,
    building_route,
    guide_building,
    load_building,
)
from indoortopo.cli import main
from indoortopo.errors import ArgumentError
from indoortopo.routing import Router

from office_building import ELEVATOR, ROOM_A, ROOM_B, SQ2, STAIRS, office, xy



def office_building(*, cost=5.0, floors=2):
    plan = io.floorplan_from_array(office(), pixel_size=1.0)
    ids = [f"F{i}" for i in range(floors)]
    return Building([Floor(f, i, 3.0 * i, plan) for i, f in enumerate(ids)],
                    [Connector("S", "stairs", ids[:2], Point(xy(*STAIRS)), cost=cost),
                     Connector("E", "elevator", ids[:2], Point(xy(*ELEVATOR)), cost=cost)])


# corridor_loop(n_corridors=2, door=2): x = col, y = row; rooms at columns 2..21 and 66..85,
# corridors along rows 2..7 (top) and 26..31 (bottom)
LOOP_START, LOOP_GOAL = (12.5, 17.5), (75.5, 17.5)
TOP, BOTTOM = range(2, 8), range(26, 32)


def loop_building():
    """Two floors of two rooms joined by two corridors; stairs in the left, an elevator in the right room."""
    plan = io.floorplan_from_array(synthetic.corridor_loop(n_corridors=2, door=2).free)
    return Building([Floor("F0", 0, 0.0, plan), Floor("F1", 1, 3.0, plan)],
                    [Connector("S", "stairs", ["F0", "F1"], Point(6.5, 17.5), cost=5.0),
                     Connector("E", "elevator", ["F0", "F1"], Point(81.5, 17.5), cost=8.0)])


def corridor_of(leg):
    rows = leg.route.pixels[leg.route.pixels[:, 1] == 44, 0]
    assert rows.size >= 1
    if all(r in TOP for r in rows):
        return "top"
    assert all(r in BOTTOM for r in rows)
    return "bottom"


def leg_sharing(a, b):
    """Length of leg a on pixel steps of leg b / length of a (computed independently of the module)."""
    def steps(leg):
        px = [tuple(p) for p in leg.route.pixels]
        return [frozenset(s) for s in zip(px[:-1], px[1:])], np.diff(leg.route.distance)
    sa, la = steps(a)
    sb = set(steps(b)[0])
    return sum(x for s, x in zip(sa, la) if s in sb) / a.length


def sequence(route):
    return tuple((t.connector, t.from_floor, t.to_floor) for t in route.transfers)


def assert_distinct(alts):
    rs = [a.route for a in alts.routes]
    for i in range(len(rs)):
        for j in range(i):
            if sequence(rs[i]) != sequence(rs[j]):
                continue
            assert any(leg_sharing(la, lb) <= alts.max_sharing
                       for la, lb in zip(rs[i].legs, rs[j].legs) if la.route is not None), (i, j)


# --------------------------------------------------------------------------- connectors


@pytest.mark.parametrize("method", ["connectors", "penalty-topology", "plateau"])
def test_stairs_and_elevator_give_one_route_each_ranked_by_cost(method):
    b = office_building()
    start, goal = (*xy(*ROOM_A), "F0"), (*xy(*ROOM_A), "F1")
    alts = building_alternatives(b, start, goal, k=3, method=method, weighting="plain")
    # one corridor: no floor leg has an alternative, so exactly the two connectors
    assert alts.count == 2
    assert [a.connectors for a in alts.routes] == [("S",), ("E",)]
    assert [a.rank for a in alts.routes] == [1, 2]
    assert [a.leg for a in alts.routes] == [-1, -1]
    # room A -> door -> corridor -> stairs: 9 + sqrt 2 per floor; -> elevator: 34 + sqrt 2
    assert alts.routes[0].cost == pytest.approx(2 * (9 + SQ2) + 5.0)
    assert alts.routes[1].cost == pytest.approx(2 * (34 + SQ2) + 5.0)
    assert alts.routes[1].cost_ratio == pytest.approx(alts.routes[1].cost / alts.routes[0].cost)
    assert alts.shortest.cost == pytest.approx(building_route(b, start, goal, weighting="plain").cost)
    for a in alts.routes:
        r = a.route
        assert sum(lg.length for lg in r.legs) == pytest.approx(r.length)
        assert r.walk_cost + r.connector_cost == pytest.approx(r.cost)


@pytest.mark.parametrize("weighting", ["plain", "height", "blend"])
@pytest.mark.parametrize("a, z", [((ROOM_A, "F0"), (ROOM_B, "F1")), ((ROOM_B, "F1"), ((2, 20), "F0")),
                                  (((9, 6), "F1"), (ROOM_A, "F0"))])
def test_first_alternative_is_the_shortest_route(weighting, a, z):
    b = office_building(cost=12.0)
    start, goal = (*xy(*a[0]), a[1]), (*xy(*z[0]), z[1])
    br = BuildingRouter(b, weighting=weighting)
    alts = br.alternatives(start, goal, k=3, method="connectors")
    best = br.route(start, goal)
    assert alts.routes[0].cost == pytest.approx(best.cost, rel=1e-12)
    assert [t.connector for t in alts.shortest.transfers] == [t.connector for t in best.transfers]
    costs = [x.cost for x in alts.routes]
    assert costs == sorted(costs)
    assert {x.connectors for x in alts.routes} == {("S",), ("E",)}


def test_step_free_excludes_stairs_from_every_alternative():
    b = office_building()
    start, goal = (*xy(*ROOM_A), "F0"), (*xy(*ROOM_A), "F1")
    sf = building_alternatives(b, start, goal, k=3, step_free=True, weighting="plain")
    assert [a.connectors for a in sf.routes] == [("E",)]
    loop = building_alternatives(loop_building(), (*LOOP_START, "F0"), (*LOOP_GOAL, "F1"), k=5,
                                 step_free=True, weighting="plain")
    assert loop.count == 2  # the elevator, by the top and by the bottom corridor
    for a in loop.routes:
        assert all(t.kind != "stairs" for t in a.route.transfers)
        assert a.route.step_free
    pe = building_alternatives(b, start, goal, k=3, prefer_elevators=True, weighting="plain")
    assert [a.connectors for a in pe.routes] == [("E",), ("S",)]  # stairs: + 100 m penalty
    assert pe.routes[1].cost == pytest.approx(2 * (9 + SQ2) + 5.0 + 100.0)


def test_max_cost_ratio_drops_the_far_connector():
    b = office_building()
    start, goal = (*xy(*ROOM_A), "F0"), (*xy(*ROOM_A), "F1")
    alts = building_alternatives(b, start, goal, k=3, weighting="plain", max_cost_ratio=2.0)
    assert [a.connectors for a in alts.routes] == [("S",)]  # the elevator costs 2.9 times as much
    assert building_alternatives(b, start, goal, k=1, weighting="plain").count == 1


def test_same_floor_alternatives_do_not_go_up_and_down_again():
    b = office_building()
    alts = building_alternatives(b, (*xy(*ROOM_A), "F0"), (*xy(*ROOM_B), "F0"), k=3, weighting="plain")
    assert [a.connectors for a in alts.routes] == [()]
    # but when the corridor is cut on F0, going through F1 is the only way, and allowed
    cut = office()
    cut[1:4, 20] = False
    p0 = io.floorplan_from_array(cut, pixel_size=1.0)
    p1 = io.floorplan_from_array(office(), pixel_size=1.0)
    b = Building([Floor("F0", 0, 0.0, p0), Floor("F1", 1, 3.0, p1)], b.connectors)
    alts = building_alternatives(b, (*xy(*ROOM_A), "F0"), (*xy(*ROOM_B), "F0"), k=3, weighting="plain")
    assert [a.connectors for a in alts.routes] == [("S", "E")]
    assert [lg.floor for lg in alts.shortest.legs] == ["F0", "F1", "F0"]


# --------------------------------------------------------------------------- floor legs


@pytest.mark.parametrize("method", ["penalty-topology", "plateau-height"])
def test_connectors_and_corridors_give_four_distinct_routes(method):
    b = loop_building()
    start, goal = (*LOOP_START, "F0"), (*LOOP_GOAL, "F1")
    alts = building_alternatives(b, start, goal, k=5, method=method, weighting="plain")
    assert alts.count == 4
    seen = set()
    for a in alts.routes:
        # the long leg goes through one corridor: on F1 after the stairs, on F0 before the elevator
        long_leg = max(a.route.legs, key=lambda lg: lg.length)
        seen.add((a.connectors, long_leg.floor, corridor_of(long_leg)))
    assert seen == {(("S",), "F1", "top"), (("S",), "F1", "bottom"),
                    (("E",), "F0", "top"), (("E",), "F0", "bottom")}
    costs = [a.cost for a in alts.routes]
    assert costs == sorted(costs)
    assert alts.routes[0].cost == pytest.approx(building_route(b, start, goal, weighting="plain").cost)
    assert_distinct(alts)
    varied = [a for a in alts.routes if a.leg >= 0]
    assert len(varied) == 2 and all(a.leg_rank >= 2 for a in varied)
    for a in varied:
        # the varied leg is a single-floor alternative between the same ends
        lg = a.route.legs[a.leg]
        floor_alts = alternatives(BuildingRouter(b, weighting="plain").router(lg.floor),
                                  lg.route.points[0], lg.route.points[-1], k=3, method=method)
        assert lg.cost == pytest.approx(floor_alts.routes[a.leg_rank - 1].route.cost)
        assert a.route.cost == pytest.approx(a.route.walk_cost + a.route.connector_cost)
    assert np.allclose(np.diag(alts.sharing), 1.0)
    only = building_alternatives(b, start, goal, k=5, method="connectors", weighting="plain")
    assert [a.connectors for a in only.routes] == [("S",), ("E",)]  # stairs 5, elevator 8


def test_distinct_threshold_is_the_single_floor_default_and_applies():
    import inspect
    assert MAX_SHARING == inspect.signature(alternatives).parameters["max_sharing"].default == 0.8
    b = loop_building()
    start, goal = (*LOOP_START, "F0"), (*LOOP_GOAL, "F1")
    # the two corridors' legs share little; a threshold of 0 keeps only routes sharing nothing
    alts = building_alternatives(b, start, goal, k=5, weighting="plain", max_sharing=0.0)
    assert alts.max_sharing == 0.0
    assert_distinct(alts)
    for a in alts.routes:
        for o in alts.routes:
            if o is not a and a.sequence == o.sequence:
                assert min(leg_sharing(la, lb) for la, lb in zip(a.route.legs, o.route.legs)
                           if la.route is not None) == 0.0


def test_the_distinct_rule_on_partly_shared_legs():
    from indoortopo.building.alternatives import _Cand, _distinct
    from indoortopo.building import Leg
    b = loop_building()
    br = BuildingRouter(b, weighting="plain")
    alts = br.alternatives((*LOOP_START, "F0"), (*LOOP_GOAL, "F1"), k=5)
    base = alts.routes[0].route
    other = next(a.route for a in alts.routes if a.sequence != alts.routes[0].sequence)
    # the same connectors, the long leg bent through a waypoint in its own corridor: partly shared
    leg = max(base.legs, key=lambda lg: lg.length)
    i = base.legs.index(leg)
    r = br.router(leg.floor)
    row = TOP[-1] if corridor_of(leg) == "top" else BOTTOM[0]  # the corridor's side by the block
    bend = r.route(leg.route.points[0], leg.route.points[-1], via=[(30.5, row + 0.5)])
    legs = list(base.legs)
    legs[i] = Leg(leg.floor, bend.geometry, bend.length, bend.cost, leg.from_connector, leg.to_connector, bend)
    bent = br._route_from(legs, list(base.transfers), base.start, base.goal)
    share = leg_sharing(bent.legs[i], leg)
    assert 0.05 < share < 0.95
    c_base, c_bent, c_other = (_Cand(br, x, -1, 0, n) for n, x in enumerate([base, bent, other]))
    assert _distinct(c_bent, c_base, share + 0.01)
    assert not _distinct(c_bent, c_base, share - 0.01)
    assert _distinct(c_other, c_base, 0.0)  # other connectors: always distinct
    assert not _distinct(c_base, c_base, 1.0)  # the same route never is


def test_alternatives_on_the_sample_building():
    b = load_building(bs.building_path())
    x0, y0 = synthetic.SAMPLE_ORIGIN
    start, goal = (x0 + 10, y0 - 10, "F1"), (x0 + 10, y0 - 10, "F2")
    br = BuildingRouter(b)
    alts = br.alternatives(start, goal, k=3, method="connectors")
    assert [a.connectors for a in alts.routes] == [("S1",), ("E1",)]
    assert alts.routes[0].cost == pytest.approx(br.route(start, goal).cost)
    assert br.alternatives(start, goal, k=3, method="connectors", max_cost_ratio=1.0).count == 1
    sf = BuildingRouter(b, step_free=True).alternatives(start, goal, k=3, method="connectors")
    assert [a.connectors for a in sf.routes] == [("E1",)]
    layer = building_alternatives_layer(alts, b)
    assert list(layer["route"]) == [1, 1, 2, 2]
    assert list(layer["connectors"]) == ["S1", "S1", "E1", "E1"]
    assert list(layer["floor"]) == ["F1", "F2", "F1", "F2"]
    for rank, g in layer.groupby("route"):
        assert g["length"].sum() == pytest.approx(g["total_len"].iloc[0])
    assert layer.crs.to_epsg() == 25832


def test_alternatives_bad_arguments():
    b = office_building()
    start, goal = (*xy(*ROOM_A), "F0"), (*xy(*ROOM_A), "F1")
    with pytest.raises(ArgumentError, match="k must be an integer >= 1"):
        building_alternatives(b, start, goal, k=0)
    with pytest.raises(ArgumentError, match="method must be one of"):
        building_alternatives(b, start, goal, method="fast")
    with pytest.raises(ArgumentError, match="distinct must be one of"):
        building_alternatives(b, start, goal, distinct="corridors")
    with pytest.raises(ArgumentError, match=r"max_sharing must be a number in \[0, 1\]"):
        building_alternatives(b, start, goal, max_sharing=1.5)
    with pytest.raises(ArgumentError, match=r"max_cost_ratio must be a number in \[1, inf\]"):
        building_alternatives(b, start, goal, max_cost_ratio=0.5)
    with pytest.raises(ArgumentError, match="snap to the same pixel on floor 'F0'; there is nothing to route"):
        building_alternatives(b, start, start)
    with pytest.raises(ArgumentError, match="floor 'F9' is not in the building"):
        building_alternatives(b, start, (1.5, 1.5, "F9"))
    with pytest.raises(ArgumentError, match="weighting must be one of"):
        building_alternatives(b, start, goal, weighting="fast")
    three = office_building(floors=3)
    with pytest.raises(ArgumentError, match="floor 'F2' has no connector .* unreachable from floor 'F0'"):
        building_alternatives(three, start, (*xy(*ROOM_A), "F2"))
    cut = office()
    cut[4, 8] = False  # room A is closed on F1
    closed = Building([Floor("F0", 0, 0.0, io.floorplan_from_array(office(), pixel_size=1.0)),
                       Floor("F1", 1, 3.0, io.floorplan_from_array(cut, pixel_size=1.0))], b.connectors)
    with pytest.raises(ArgumentError, match="no route from start .* to goal"):
        building_alternatives(closed, (*xy(*ROOM_B), "F0"), goal)


# --------------------------------------------------------------------------- waypoints


@pytest.mark.parametrize("weighting", ["plain", "height"])
def test_waypoint_route_costs_the_sum_of_its_parts(weighting):
    b = office_building()
    br = BuildingRouter(b, weighting=weighting)
    start, via, goal = (*xy(*ROOM_A), "F0"), (*xy(*ROOM_B), "F1"), (*xy(2, 20), "F0")
    r = br.route(start, goal, via=[via])
    one, two = br.route(start, via), br.route(via, goal)
    assert r.cost == pytest.approx(one.cost + two.cost)
    assert r.length == pytest.approx(one.length + two.length)
    assert r.walk_cost == pytest.approx(one.walk_cost + two.walk_cost)
    assert r.transfers == one.transfers + two.transfers
    assert len(r.transfers) == 2
    # the legs meeting at the waypoint are one floor visit through it
    assert [lg.floor for lg in r.legs] == ["F0", "F1", "F0"]
    assert [lg.waypoints for lg in r.legs] == [(), (1,), ()]
    assert r.via == (via,)
    mid = r.legs[1]
    assert mid.length == pytest.approx(one.legs[-1].length + two.legs[0].length)
    assert [int(v) for v in mid.route.pixels[mid.route.waypoint_index[1]]] == list(ROOM_B)
    assert f"via waypoint 1 to the {r.transfers[1].kind} {r.transfers[1].connector}" in r.instructions[2]
    assert sum(lg.length for lg in r.legs) == pytest.approx(r.length)
    assert guide_building(r, max_instructions=4).count >= 3 + 2


def test_several_waypoints_and_a_waypoint_at_the_start():
    b = office_building()
    br = BuildingRouter(b, weighting="plain")
    pts = [(*xy(*ROOM_A), "F0"), (*xy(2, 20), "F0"), (*xy(*ROOM_A), "F0"), (*xy(*ROOM_B), "F1")]
    r = br.route(pts[0], pts[-1], via=pts[1:-1])
    assert r.cost == pytest.approx(sum(br.route(a, z).cost for a, z in zip(pts[:-1], pts[1:])))
    assert [lg.waypoints for lg in r.legs] == [(1, 2), ()]
    assert r.instructions[0].startswith("on floor F0, walk ")
    assert f"m via waypoints 1, 2 to the {r.transfers[0].kind} {r.transfers[0].connector}" in r.instructions[0]
    same = br.route(pts[0], pts[-1], via=[pts[0]])  # a waypoint where the route starts
    assert same.cost == pytest.approx(br.route(pts[0], pts[-1]).cost)
    assert br.route(pts[0], pts[-1], via=()).via == ()


def test_waypoints_on_one_floor_match_the_floor_router():
    plan = io.floorplan_from_array(office(), pixel_size=1.0)
    b = Building([Floor("F0", 0, 0.0, plan)])
    via = [xy(2, 20), xy(*ROOM_B)]
    r = building_route(b, (*xy(*ROOM_A), "F0"), (*xy(9, 6), "F0"), via=[(*p, "F0") for p in via],
                       weighting="height")
    ref = Router(plan, weighting="height").route(xy(*ROOM_A), xy(9, 6), via=via)
    assert r.cost == pytest.approx(ref.cost, rel=1e-12)
    assert r.length == pytest.approx(ref.length, rel=1e-12)
    assert len(r.legs) == 1 and r.legs[0].waypoints == (1, 2)


def test_waypoint_errors():
    b = office_building(floors=3)  # F2 has no connector
    start, goal = (*xy(*ROOM_A), "F0"), (*xy(*ROOM_B), "F0")
    with pytest.raises(ArgumentError, match=r"floor 'F2' has no connector to any other floor, so it is "
                                            r"unreachable from floor 'F0' \(via point 1 is on it\).*"
                                            r"move via point 1 to a floor with a connector"):
        building_route(b, start, goal, via=[(*xy(*ROOM_A), "F2")])
    with pytest.raises(ArgumentError, match="floor 'F2' has no step-free connector .* or route without "
                                            "step_free, or move via point 1"):
        building_route(b, start, goal, via=[(*xy(*ROOM_A), "F2")], step_free=True)
    with pytest.raises(ArgumentError, match=r"via point 2 must be \(x, y, floor\)"):
        building_route(b, start, goal, via=[(*xy(*ROOM_A), "F1"), (1.0, 2.0)])
    with pytest.raises(ArgumentError, match="via must be a sequence of"):
        building_route(b, start, goal, via=5)
    with pytest.raises(ArgumentError, match="floor 'F7' is not in the building"):
        building_route(b, start, goal, via=[(1.5, 1.5, "F7")])
    with pytest.raises(ArgumentError, match="via point 1 .* is in a wall"):
        building_route(b, start, goal, via=[(*xy(10, 21), "F1")])


# --------------------------------------------------------------------------- CLI


def write_building(tmp_path):
    free = office()
    t = io.floorplan_from_array(free, pixel_size=1.0).transform
    for name in ("f0.tif", "f1.tif"):
        io.write_raster(tmp_path / name, free.astype("uint8") * 255, transform=t, crs="EPSG:25832")
    feats = [{"type": "Feature", "geometry": {"type": "Point", "coordinates": list(xy(*p))},
              "properties": {"id": cid, "kind": kind, "floors": ["F0", "F1"], "cost": 5}}
             for cid, kind, p in (("S", "stairs", STAIRS), ("E", "elevator", ELEVATOR))]
    (tmp_path / "conn.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    spec = {"name": "test", "floors": [{"id": "F0", "level": 0, "elevation": 0.0, "raster": "f0.tif"},
                                       {"id": "F1", "level": 1, "elevation": 3.0, "raster": "f1.tif"}],
            "connectors": "conn.geojson"}
    path = tmp_path / "building.json"
    path.write_text(json.dumps(spec))
    return path


def test_cli_alternatives_write_every_route_with_its_rank(tmp_path, capsys):
    import geopandas as gpd
    path = write_building(tmp_path)
    out = tmp_path / "alt.gpkg"
    x, y = xy(*ROOM_A)
    base = ["building", "route", str(path), "--from", str(x), str(y), "F0", "--to", str(x), str(y), "F1",
            "--weighting", "plain", "-q"]
    assert main(base + ["--alternatives", "3", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "#1 via the S:" in printed and "#2 via the E:" in printed and "2 of 3 routes" in printed
    legs = gpd.read_file(out, layer="routes")
    assert list(legs["route"]) == [1, 1, 2, 2]
    assert list(legs["connectors"]) == ["S", "S", "E", "E"]
    totals = legs.groupby("route")["total_cost"].first()
    assert totals[1] == pytest.approx(2 * (9 + SQ2) + 5.0) and totals[1] < totals[2]
    assert len(gpd.read_file(out, layer="connectors")) == 4
    assert main(base + ["--alternatives", "3", "--step-free", "-o", str(out)]) == 0
    assert set(gpd.read_file(out, layer="routes")["connectors"]) == {"E"}


def test_cli_via_and_bad_input(tmp_path, capsys):
    import geopandas as gpd
    path = write_building(tmp_path)
    out = tmp_path / "r.gpkg"
    x, y = xy(*ROOM_A)
    bx, by = xy(*ROOM_B)
    base = ["building", "route", str(path), "--from", str(x), str(y), "F0", "--to", str(x), str(y), "F0",
            "--weighting", "plain", "-o", str(out), "-q"]
    assert main(base + ["--via", str(bx), str(by), "F1"]) == 0
    legs = gpd.read_file(out, layer="routes")
    assert list(legs["floor"]) == ["F0", "F1", "F0"]
    b = load_building(path)
    ref = building_route(b, (x, y, "F0"), (x, y, "F0"), via=[(bx, by, "F1")], weighting="plain")
    assert legs["total_cost"].iloc[0] == pytest.approx(ref.cost)
    capsys.readouterr()
    assert main(base + ["--via", str(bx), str(by)]) == 2
    assert "--via needs X Y FLOOR" in capsys.readouterr().err
    assert main(base + ["--via", str(bx), str(by), "F9"]) == 2
    assert "floor 'F9' is not in the building" in capsys.readouterr().err
    assert main(base + ["--via", "east", str(by), "F1"]) == 2
    assert "--via: 'east' is not a number" in capsys.readouterr().err
    assert main(base + ["--alternatives", "0"]) == 2
    assert "--alternatives must be at least 1" in capsys.readouterr().err
    assert main(base + ["--alternatives", "2", "--via", str(bx), str(by), "F1"]) == 2
    assert "--via is not available with --alternatives" in capsys.readouterr().err
    assert main(base + ["--alternatives", "2", "--max-sharing", "2"]) == 2
    assert "--max-sharing must be in [0, 1]" in capsys.readouterr().err
    assert main(base + ["--alternatives", "2", "--max-cost-ratio", "0.5"]) == 2
    assert "--max-cost-ratio must be >= 1" in capsys.readouterr().err
