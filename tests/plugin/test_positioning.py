"""Train room classifier and Predict rooms through processing.run, against the toolkit."""

import geopandas as gpd
import numpy as np
import pytest
from qgis.core import QgsFeatureRequest, QgsVectorLayer

from conftest import CRS

import processing

from indoortopo import io as tio
from indoortopo import positioning as P
from indoortopo.topology.jobs import rooms_job
from indoortopo.positioning.simulate import simulate_survey


@pytest.fixture(scope="module")
def survey(office_tif, tmp_path_factory):
    """rooms.gpkg (rooms, doors, adjacency) and fp.gpkg (fingerprints) of the office floor."""
    folder = tmp_path_factory.mktemp("positioning")
    plan = tio.read_floorplan(office_tif)
    result = rooms_job(plan)
    tio.write_layers(folder / "rooms.gpkg", result.layers)
    s = simulate_survey(plan, rooms=result, rooms_per_ap=1, wall_db=15.0, shadowing_db=3.0, seed=1)
    tio.write_layers(folder / "fp.gpkg", s.layers)
    return folder, result, s


def test_algorithms_are_registered(plugin):
    from qgis.core import QgsApplication

    reg = QgsApplication.processingRegistry()
    train = reg.algorithmById("indoortopo:train_room_classifier")
    predict = reg.algorithmById("indoortopo:predict_rooms")
    assert train.displayName() == "Train room classifier"
    assert predict.displayName() == "Predict rooms"
    assert "grouped" in train.shortHelpString()


def test_train_and_predict_match_toolkit(plugin, survey, tmp_path):
    folder, result, s = survey
    rooms = f"{folder / 'rooms.gpkg'}|layername=rooms"
    fps = f"{folder / 'fp.gpkg'}|layername=fingerprints"
    model, report = tmp_path / "m.joblib", tmp_path / "r.html"
    res = processing.run("indoortopo:train_room_classifier", {
        "ROOMS": rooms, "FINGERPRINTS": fps, "MODEL": str(model), "REPORT": str(report),
        "VALIDATION": "TEMPORARY_OUTPUT"})
    direct = P.train_room_classifier(P.read_fingerprints(folder / "fp.gpkg"), P.read_rooms(folder / "rooms.gpkg"))
    assert res["ACCURACY"] == pytest.approx(direct.scores.accuracy)
    assert res["ACCURACY"] >= 0.9 and res["N_OUTSIDE"] == 0
    assert res["DOOR_ADJACENT"] == pytest.approx(direct.scores.door_adjacent)
    assert report.read_text(encoding="utf-8").count("data:image/png;base64,") == 3
    val = res["VALIDATION"]
    assert val.featureCount() == len(s.fingerprints) and val.crs().authid() == CRS
    m = P.load_model(model)
    assert m.rooms["checksum"] == direct.model.rooms["checksum"]
    assert m.access_points == s.fingerprints.access_points

    pred = processing.run("indoortopo:predict_rooms", {
        "MODEL": str(model), "FINGERPRINTS": fps, "PREDICTIONS": str(tmp_path / "pred.gpkg"),
        "ROOM_COUNTS": str(tmp_path / "counts.gpkg")})
    points = gpd.read_file(tmp_path / "pred.gpkg")
    counts = gpd.read_file(tmp_path / "counts.gpkg")
    expect = m.predict(s.fingerprints)
    np.testing.assert_array_equal(points["room_id"].to_numpy(), expect.room)
    assert counts["count"].sum() == len(points) == pred["COUNT"]
    assert len(counts) == result.rooms.count and counts.crs.to_epsg() == 25832


def test_memory_layers_and_mismatched_access_points(plugin, survey, tmp_path):
    from qgis.core import QgsProcessingException

    folder, result, s = survey
    rooms = QgsVectorLayer(f"{folder / 'rooms.gpkg'}|layername=rooms", "rooms", "ogr")
    mem = rooms.materialize(QgsFeatureRequest())  # a memory layer: no file, no checksum of a file
    assert mem.providerType() == "memory"
    adj = f"{folder / 'rooms.gpkg'}|layername=adjacency"
    model = tmp_path / "m.joblib"
    fps = f"{folder / 'fp.gpkg'}|layername=fingerprints"
    res = processing.run("indoortopo:train_room_classifier", {
        "ROOMS": mem, "ADJACENCY": adj, "FINGERPRINTS": fps, "MODEL": str(model),
        "CLASSIFIER": 0, "CV": 1, "FOLDS": 4})
    assert res["ACCURACY"] > 0.8 and res["DOOR_ADJACENT"] is not None
    del mem, rooms  # free the layers before QGIS exits
    frame = s.fingerprints.frame().drop(columns=["ap_002"])
    tio.write_layers(tmp_path / "other.gpkg", {"fingerprints": frame})
    with pytest.raises(QgsProcessingException, match="missing \\(ap_002\\)"):
        processing.run("indoortopo:predict_rooms", {
            "MODEL": str(model), "FINGERPRINTS": str(tmp_path / "other.gpkg"),
            "PREDICTIONS": "TEMPORARY_OUTPUT", "ROOM_COUNTS": "TEMPORARY_OUTPUT"})
