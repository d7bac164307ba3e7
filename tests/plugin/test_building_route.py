"""*Building route* with waypoints, alternative routes and guidance text, inside real QGIS.

Every result is compared with the toolkit called directly on the sample building.
"""

import pytest
from qgis.core import (
    QgsApplication,
    QgsCoordinateReferenceSystem,
    QgsCoordinateTransform,
    QgsFeature,
    QgsGeometry,
    QgsPointXY,
    QgsProcessingException,
    QgsProject,
    QgsVectorLayer,
)

import processing

from indoortopo.building import sample as bs
from indoortopo import synthetic
from indoortopo.building import (ALTERNATIVE_METHODS, BuildingRouter, building_alternatives,
                                 guide_building, load_building)
from indoortopo_qgis.algorithms.alternatives import AlternativesAlgorithm
from indoortopo_qgis.algorithms.building import BuildingRouteAlgorithm

X0, Y0 = synthetic.SAMPLE_ORIGIN
CRS = "EPSG:25832"


def _xy(dx, dy):
    """A pixel centre of the sample's 5 cm grid, dx metres east and dy south of its corner."""
    return (X0 + dx + 0.025, Y0 - dy - 0.025)


START = _xy(10, 10)   # on F1
GOAL = _xy(40, 20)    # on F2
W1 = (*_xy(25, 15), "F2")
W2 = (*_xy(5, 25), "F1")


@pytest.fixture(scope="module")
def sample():
    return load_building(bs.building_path())


def _point(p):
    return f"{p[0]!r},{p[1]!r} [{CRS}]"


def _params(tmp_path, start=START, start_floor="F1", goal=GOAL, goal_floor="F2", **extra):
    return {"BUILDING": str(bs.building_path()), "START": _point(start), "START_FLOOR": start_floor,
            "GOAL": _point(goal), "GOAL_FLOOR": goal_floor,
            "ROUTE": str(tmp_path / "route.gpkg"), **extra}


def _features(path):
    layer = QgsVectorLayer(path, "route", "ogr")
    assert layer.isValid()
    return layer, list(layer.getFeatures())


def _waypoints(points, order=None, crs="EPSG:4326", floor_field="storey"):
    """A memory point layer in ``crs`` of (x, y, floor) given in EPSG:25832, with field seq."""
    layer = QgsVectorLayer(f"Point?crs={crs}&field={floor_field}:string&field=seq:integer",
                           "waypoints", "memory")
    to = QgsCoordinateTransform(QgsCoordinateReferenceSystem(CRS),
                                QgsCoordinateReferenceSystem(crs), QgsProject.instance())
    feats = []
    for (x, y, floor), seq in zip(points, order or range(1, len(points) + 1)):
        f = QgsFeature(layer.fields())
        f.setGeometry(QgsGeometry.fromPointXY(to.transform(QgsPointXY(x, y))))
        f[floor_field] = floor
        f["seq"] = seq
        feats.append(f)
    assert layer.dataProvider().addFeatures(feats)[0]
    return layer


def test_route_parameters(plugin):
    alg = QgsApplication.processingRegistry().algorithmById("indoortopo:building_route")
    names = {p.name() for p in alg.parameterDefinitions()}
    assert {"WAYPOINTS", "WAYPOINT_FLOOR_FIELD", "WAYPOINT_ORDER_FIELD", "ALTERNATIVES", "METHOD",
            "MAX_STRETCH", "MAX_SHARING", "MAX_COST_RATIO", "MAX_INSTRUCTIONS"} <= names
    assert alg.parameterDefinition("ALTERNATIVES").defaultValue() == 1
    # the single-floor Alternative routes options first, then "connectors"
    options = alg.parameterDefinition("METHOD").options()
    assert options[:4] == list(AlternativesAlgorithm.METHOD_NAMES)
    assert len(options) == len(BuildingRouteAlgorithm.METHODS) == len(ALTERNATIVE_METHODS)
    assert sorted(BuildingRouteAlgorithm.METHODS) == sorted(ALTERNATIVE_METHODS)
    assert BuildingRouteAlgorithm.METHODS[0] == "penalty-topology"  # the toolkit's default
    dests = {p.name(): p.type() for p in alg.destinationParameterDefinitions()}
    assert dests == {"ROUTE": "sink", "TEXT": "fileDestination"}
    assert {"LENGTH", "COST", "COUNT", "INSTRUCTIONS", "GUIDANCE"} <= \
        {o.name() for o in alg.outputDefinitions()}


# the sample: from the west end of F1 to the middle of F2 the stairs S1 are shortest, a
# variant of S1's F2 leg through another corridor second and the elevator E1 third
ALT_START, ALT_GOAL = _xy(5, 25), _xy(25, 15)


@pytest.mark.parametrize("index, method, count", [(0, "penalty-topology", 3), (4, "connectors", 2)])
def test_alternatives_match_toolkit(plugin, sample, tmp_path, index, method, count):
    res = processing.run("indoortopo:building_route", _params(
        tmp_path, start=ALT_START, goal=ALT_GOAL, ALTERNATIVES=3, METHOD=index))
    a, z = (*ALT_START, "F1"), (*ALT_GOAL, "F2")
    ref = building_alternatives(sample, a, z, k=3, method=method)
    layer, feats = _features(res["ROUTE"])
    assert layer.crs().authid() == CRS
    ranks = sorted({f["route"] for f in feats})
    assert res["COUNT"] == ref.count == count
    assert ranks == list(range(1, count + 1))
    for alt in ref.routes:
        legs = sorted((f for f in feats if f["route"] == alt.rank), key=lambda f: f["leg"])
        assert [f["floor"] for f in legs] == [lg.floor for lg in alt.route.legs]
        assert [f["to_conn"] for f in legs][:-1] == [t.connector for t in alt.route.transfers]
        assert {f["connectors"] for f in legs} == {",".join(alt.connectors)}
        assert {f["alt_leg"] for f in legs} == {alt.leg + 1}
        assert legs[0]["total_cost"] == pytest.approx(alt.cost)
        assert legs[0]["cost_ratio"] == pytest.approx(alt.cost_ratio)
        assert legs[0]["sharing"] == pytest.approx(alt.sharing)
        assert sum(f["length"] for f in legs) == pytest.approx(alt.route.length)
        assert sum(f["cost"] for f in legs) == pytest.approx(alt.route.walk_cost)
    connectors = [",".join(alt.connectors) for alt in ref.routes]
    assert set(connectors) == {"S1", "E1"}  # both connectors, whatever the method
    assert [alt.leg >= 0 for alt in ref.routes].count(True) == count - 2
    # rank 1 is the shortest route, and the outputs describe it
    shortest = BuildingRouter(sample).route(a, z)
    assert res["COST"] == pytest.approx(shortest.cost) == pytest.approx(ref.routes[0].cost)
    assert res["LENGTH"] == pytest.approx(shortest.length)
    assert res["INSTRUCTIONS"] == "\n".join(shortest.instructions)
    assert res["GUIDANCE"] == ""


def test_max_cost_ratio_drops_dear_routes(plugin, sample, tmp_path):
    res = processing.run("indoortopo:building_route", _params(
        tmp_path, start=ALT_START, goal=ALT_GOAL, ALTERNATIVES=3, METHOD=4, MAX_COST_RATIO=1.5))
    ref = building_alternatives(sample, (*ALT_START, "F1"), (*ALT_GOAL, "F2"), k=3,
                                method="connectors", max_cost_ratio=1.5)
    assert res["COUNT"] == ref.count == 1  # the elevator costs 1.76 times the stairs here
    _, feats = _features(res["ROUTE"])
    assert {f["route"] for f in feats} == {1}


def test_waypoints_in_order_field_order_match_toolkit_via(plugin, sample, tmp_path):
    router = BuildingRouter(sample)
    a, z = (*START, "F1"), (*GOAL, "F2")
    ordered = router.route(a, z, via=[W1, W2])
    reverse = router.route(a, z, via=[W2, W1])
    assert abs(ordered.cost - reverse.cost) > 0.1  # so the order is seen in the costs
    layer = _waypoints([W2, W1], order=[2, 1])  # in EPSG:4326, listed against the order
    text = tmp_path / "steps.txt"
    res = processing.run("indoortopo:building_route", _params(
        tmp_path, WAYPOINTS=layer, WAYPOINT_FLOOR_FIELD="storey", WAYPOINT_ORDER_FIELD="seq",
        TEXT=str(text), MAX_INSTRUCTIONS=4))
    assert res["COUNT"] == 1
    assert res["COST"] == pytest.approx(ordered.cost)
    assert res["LENGTH"] == pytest.approx(ordered.length)
    route_layer, feats = _features(res["ROUTE"])
    assert route_layer.fields().indexOf("route") < 0  # one route: the single-route fields
    feats.sort(key=lambda f: f["leg"])
    assert [f["floor"] for f in feats] == [lg.floor for lg in ordered.legs]
    assert [f["to_conn"] for f in feats] == [lg.to_connector for lg in ordered.legs]
    assert sum(f["cost"] for f in feats) == pytest.approx(ordered.walk_cost)
    assert feats[0]["total_cost"] == pytest.approx(ordered.cost)
    assert res["INSTRUCTIONS"] == "\n".join(ordered.instructions)
    assert "via waypoint" in res["INSTRUCTIONS"]
    # the guidance text of the route through the waypoints
    expected = guide_building(ordered, max_instructions=4).text
    assert res["GUIDANCE"] == expected == text.read_text(encoding="utf-8")
    assert res["TEXT"] == str(text)
    # without the order field: the feature order, W2 first
    res = processing.run("indoortopo:building_route", _params(
        tmp_path, WAYPOINTS=layer, WAYPOINT_FLOOR_FIELD="storey",
        ROUTE=str(tmp_path / "feature_order.gpkg")))
    assert res["COST"] == pytest.approx(reverse.cost)
    assert res["GUIDANCE"] == "" and not res.get("TEXT")


def test_guidance_text_matches_toolkit(plugin, sample, tmp_path):
    text = tmp_path / "steps.txt"
    res = processing.run("indoortopo:building_route", _params(
        tmp_path, STEP_FREE=True, TEXT=str(text), MAX_INSTRUCTIONS=3))
    route = BuildingRouter(sample, step_free=True).route((*START, "F1"), (*GOAL, "F2"))
    g = guide_building(route, max_instructions=3)
    assert res["GUIDANCE"] == g.text == text.read_text(encoding="utf-8")
    lines = g.text.splitlines()
    assert lines[0].startswith("1. ") and any("Take the elevator E1 up to level 1" in s for s in lines)
    assert len(lines) <= 3 + len(route.transfers)
    assert res["COST"] == pytest.approx(route.cost)


def test_waypoints_with_alternatives_is_refused(plugin, tmp_path):
    layer = _waypoints([W1])
    with pytest.raises(QgsProcessingException,
                       match=r"WAYPOINTS cannot be combined with ALTERNATIVES > 1 \(ALTERNATIVES is 2\)"):
        processing.run("indoortopo:building_route", _params(
            tmp_path, WAYPOINTS=layer, WAYPOINT_FLOOR_FIELD="storey", ALTERNATIVES=2))
    with pytest.raises(QgsProcessingException,
                       match=r"TEXT cannot be combined with ALTERNATIVES > 1"):
        processing.run("indoortopo:building_route", _params(
            tmp_path, ALTERNATIVES=3, TEXT=str(tmp_path / "steps.txt")))
    assert not (tmp_path / "route.gpkg").exists() and not (tmp_path / "steps.txt").exists()


def test_bad_waypoints(plugin, tmp_path):
    with pytest.raises(QgsProcessingException,
                       match="WAYPOINT_FLOOR_FIELD: the waypoints layer waypoints has no field 'floor'"):
        processing.run("indoortopo:building_route", _params(tmp_path, WAYPOINTS=_waypoints([W1])))
    with pytest.raises(QgsProcessingException, match="floor 'F9' is not in the building"):
        processing.run("indoortopo:building_route", _params(
            tmp_path, WAYPOINTS=_waypoints([(*W1[:2], "F9")]), WAYPOINT_FLOOR_FIELD="storey"))
    empty = _waypoints([W1])
    empty.dataProvider().changeAttributeValues({next(empty.getFeatures()).id(): {0: None}})
    with pytest.raises(QgsProcessingException, match="feature 1 .* has no floor in field 'storey'"):
        processing.run("indoortopo:building_route", _params(
            tmp_path, WAYPOINTS=empty, WAYPOINT_FLOOR_FIELD="storey"))
