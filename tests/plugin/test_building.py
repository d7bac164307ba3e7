"""*Building rooms* and *Building route* inside real QGIS, compared with the toolkit."""

import pytest
from qgis.core import QgsApplication, QgsVectorLayer

import processing

from indoortopo.building import sample as bs
from indoortopo import synthetic
from indoortopo.building import BuildingRouter, building_rooms, load_building

X0, Y0 = synthetic.SAMPLE_ORIGIN
CRS = "EPSG:25832"


@pytest.fixture(scope="module")
def sample():
    return load_building(bs.building_path())


def _layer(path, name):
    layer = QgsVectorLayer(f"{path}|layername={name}", name, "ogr")
    assert layer.isValid()
    return layer


def test_building_algorithms_registered(plugin):
    reg = QgsApplication.processingRegistry()
    rooms = reg.algorithmById("indoortopo:building_rooms")
    route = reg.algorithmById("indoortopo:building_route")
    assert rooms.displayName() == "Building rooms" and route.displayName() == "Building route"
    names = [p.name() for p in route.parameterDefinitions()]
    assert {"BUILDING", "FLOORS", "CONNECTORS", "START", "START_FLOOR", "GOAL", "GOAL_FLOOR",
            "STEP_FREE", "PREFER_ELEVATORS"} <= set(names)
    outs = {p.name() for p in rooms.destinationParameterDefinitions()}
    assert outs == {"ROOMS", "DOORS", "ADJACENCY", "CONNECTOR_POINTS"}


def test_building_rooms_from_file_matches_toolkit(plugin, sample, tmp_path):
    res = processing.run("indoortopo:building_rooms", {
        "BUILDING": str(bs.building_path()),
        "ROOMS": str(tmp_path / "rooms.gpkg"), "DOORS": str(tmp_path / "doors.gpkg"),
        "ADJACENCY": str(tmp_path / "adj.gpkg"), "CONNECTOR_POINTS": str(tmp_path / "con.gpkg")})
    ref = building_rooms(sample)
    rooms = QgsVectorLayer(res["ROOMS"], "rooms", "ogr")
    assert rooms.featureCount() == len(ref.layers["rooms"]) == res["N_ROOMS"]
    assert rooms.fields().indexOf("floor") >= 0
    assert sorted({f["floor"] for f in rooms.getFeatures()}) == ["F1", "F2"]
    adj = QgsVectorLayer(res["ADJACENCY"], "adj", "ogr")
    kinds = sorted(f["kind"] for f in adj.getFeatures() if f["kind"] != "door")
    assert kinds == ["elevator", "stairs"]
    assert QgsVectorLayer(res["CONNECTOR_POINTS"], "c", "ogr").featureCount() == 4


def test_building_route_from_layers_matches_toolkit(plugin, sample, tmp_path):
    data = bs.building_path().parent
    start, goal = (X0 + 10, Y0 - 10), (X0 + 10, Y0 - 10)
    for step_free, via in ((False, "S1"), (True, "E1")):
        res = processing.run("indoortopo:building_route", {
            "FLOORS": [str(data / "sample_floor.tif"), str(data / "sample_floor2.tif")],
            "FLOOR_IDS": "F1, F2",
            "CONNECTORS": str(data / "sample_connectors.geojson"), "STOREY": 3.5,
            "START": f"{start[0]},{start[1]} [{CRS}]", "START_FLOOR": "F1",
            "GOAL": f"{goal[0]},{goal[1]} [{CRS}]", "GOAL_FLOOR": "F2",
            "STEP_FREE": step_free, "ROUTE": str(tmp_path / f"route{int(step_free)}.gpkg")})
        legs = QgsVectorLayer(res["ROUTE"], "route", "ogr")
        feats = sorted(legs.getFeatures(), key=lambda f: f["leg"])
        assert [f["floor"] for f in feats] == ["F1", "F2"]
        assert feats[0]["to_conn"] == via
        # the toolkit on the building file (floor ids F1/F2, same rasters and connectors)
        ref = BuildingRouter(sample, step_free=step_free).route((*start, "F1"), (*goal, "F2"))
        assert res["LENGTH"] == pytest.approx(ref.length)
        assert res["COST"] == pytest.approx(ref.cost)
        assert sum(f["length"] for f in feats) == pytest.approx(res["LENGTH"])
        assert "up to level 1" in res["INSTRUCTIONS"]


def test_floor_rasters_without_connectors_are_unreachable(plugin, tmp_path):
    from qgis.core import QgsProcessingException
    data = bs.building_path().parent
    with pytest.raises(QgsProcessingException, match="floor 'sample_floor2' has no connector"):
        processing.run("indoortopo:building_route", {
            "FLOORS": [str(data / "sample_floor.tif"), str(data / "sample_floor2.tif")],
            "START": f"{X0 + 10},{Y0 - 10} [{CRS}]", "START_FLOOR": "sample_floor",
            "GOAL": f"{X0 + 10},{Y0 - 10} [{CRS}]", "GOAL_FLOOR": "sample_floor2",
            "ROUTE": str(tmp_path / "r.gpkg")})


def test_building_route_needs_a_building(plugin, tmp_path):
    from qgis.core import QgsProcessingException
    with pytest.raises(QgsProcessingException, match="give a Building file"):
        processing.run("indoortopo:building_route", {
            "START": f"{X0 + 10},{Y0 - 10} [{CRS}]", "START_FLOOR": "F1",
            "GOAL": f"{X0 + 10},{Y0 - 10} [{CRS}]", "GOAL_FLOOR": "F2",
            "ROUTE": str(tmp_path / "r.gpkg")})
