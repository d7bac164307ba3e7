"""The *Shortest path* algorithm inside real QGIS, compared with the toolkit called directly."""

import pytest
from qgis.core import (
    QgsApplication,
    QgsCoordinateReferenceSystem,
    QgsCoordinateTransform,
    QgsPointXY,
    QgsProject,
    QgsVectorLayer,
)

from conftest import CRS, ORIGIN, PIXEL

import processing

from indoortopo import io as tio
from indoortopo.routing import route_job

ROUTE_FIELDS = {"route_id", "length", "cost", "weighting", "start_x", "start_y", "goal_x",
                "goal_y", "n_via", "n_pixels", "min_height"}
SEGMENT_FIELDS = {"seg_id", "kind", "room_id", "from_room", "door_id", "dist_from", "dist_to",
                  "length", "cost", "min_height"}


def _map(row, col):
    """Map point (EPSG:25832) of a pixel centre of the conftest plans."""
    return (ORIGIN[0] + (col + 0.5) * PIXEL, ORIGIN[1] - (row + 0.5) * PIXEL)


def _free_pixel(office, near):
    import numpy as np

    rr, cc = np.nonzero(office.free)
    i = int(np.argmin((rr - near[0]) ** 2 + (cc - near[1]) ** 2))
    return int(rr[i]), int(cc[i])


@pytest.fixture(scope="module")
def ends(office):
    a = _free_pixel(office, (30, 30))
    b = _free_pixel(office, (270, 370))
    return _map(*a), _map(*b)


def test_route_registered(plugin):
    alg = QgsApplication.processingRegistry().algorithmById("indoortopo:route")
    assert alg is not None and alg.displayName() == "Shortest path"
    names = [p.name() for p in alg.parameterDefinitions()]
    assert names[:5] == ["INPUT", "BAND", "FREE_THRESHOLD", "INVERT", "PIXEL_SIZE"]
    assert {"START", "GOAL", "WEIGHTING", "CORNER_CUTTING", "SNAP_TOLERANCE", "THETA"} <= set(names)
    outs = {p.name(): p.type() for p in alg.destinationParameterDefinitions()}
    assert outs == {"ROUTE": "sink", "SEGMENTS": "sink", "PROFILE": "sink"}


def test_route_matches_toolkit(plugin, office_tif, ends, tmp_path):
    (a, b) = ends
    res = processing.run("indoortopo:route", {
        "INPUT": str(office_tif), "START": f"{a[0]},{a[1]} [{CRS}]", "GOAL": f"{b[0]},{b[1]} [{CRS}]",
        "ROUTE": "TEMPORARY_OUTPUT", "SEGMENTS": str(tmp_path / "segments.gpkg"),
        "PROFILE": "TEMPORARY_OUTPUT"})
    direct = route_job(tio.read_floorplan(office_tif), a, b)
    route, profile = res["ROUTE"], res["PROFILE"]
    segments = QgsVectorLayer(res["SEGMENTS"], "segments", "ogr")
    assert segments.isValid()
    assert route.featureCount() == 1
    assert {f.name() for f in route.fields()} >= ROUTE_FIELDS
    assert {f.name() for f in segments.fields()} >= SEGMENT_FIELDS
    for layer in (route, segments):
        assert layer.crs().authid() == CRS
    feat = next(route.getFeatures())
    assert feat["length"] == pytest.approx(direct.route.length, rel=1e-12)
    assert feat.geometry().length() == pytest.approx(direct.route.length, rel=1e-9)
    assert feat["weighting"] == "height"
    assert res["LENGTH"] == pytest.approx(direct.route.length)
    assert res["COST"] == pytest.approx(direct.route.cost)
    kinds = [f["kind"] for f in segments.getFeatures()]
    assert kinds == list(direct.segments.kind) and "door" in kinds
    assert sum(f["length"] for f in segments.getFeatures()) == pytest.approx(direct.route.length)
    assert profile.featureCount() == direct.route.pixels.shape[0]
    assert {"distance", "height", "height_px", "bottleneck"} <= {f.name() for f in profile.fields()}
    last = max(f["distance"] for f in profile.getFeatures())
    assert last == pytest.approx(direct.route.length)


def test_points_in_another_crs_are_transformed(plugin, office_tif, ends):
    (a, b) = ends
    wgs = QgsCoordinateReferenceSystem("EPSG:4326")
    tr = QgsCoordinateTransform(QgsCoordinateReferenceSystem(CRS), wgs, QgsProject.instance())
    ga, gb = tr.transform(QgsPointXY(*a)), tr.transform(QgsPointXY(*b))
    res = processing.run("indoortopo:route", {
        "INPUT": str(office_tif), "START": f"{ga.x()!r},{ga.y()!r} [EPSG:4326]",
        "GOAL": f"{gb.x()!r},{gb.y()!r} [EPSG:4326]", "WEIGHTING": 1,
        "ROUTE": "TEMPORARY_OUTPUT", "SEGMENTS": "TEMPORARY_OUTPUT", "PROFILE": "TEMPORARY_OUTPUT"})
    direct = route_job(tio.read_floorplan(office_tif), a, b, weighting="plain")
    feat = next(res["ROUTE"].getFeatures())
    assert feat["weighting"] == "plain"
    assert feat["length"] == pytest.approx(direct.route.length, rel=1e-9)
    assert feat["start_x"] == pytest.approx(a[0], abs=1e-3)
    assert feat["goal_y"] == pytest.approx(b[1], abs=1e-3)


def test_point_outside_the_plan_is_a_clear_error(plugin, office_tif, ends, tmp_path):
    from qgis.core import QgsProcessingException

    (a, _) = ends
    out = tmp_path / "route.gpkg"
    with pytest.raises(QgsProcessingException, match=r"goal .* is outside the plan"):
        processing.run("indoortopo:route", {
            "INPUT": str(office_tif), "START": f"{a[0]},{a[1]} [{CRS}]",
            "GOAL": f"{ORIGIN[0] - 100},{ORIGIN[1]} [{CRS}]",
            "ROUTE": str(out), "SEGMENTS": "TEMPORARY_OUTPUT", "PROFILE": "TEMPORARY_OUTPUT"})
    assert not out.exists()


def test_route_uses_a_given_rooms_layer_or_label_raster(plugin, office_tif, ends, tmp_path):
    import gc

    import numpy as np
    from qgis.core import QgsProcessingException, QgsRasterLayer

    from indoortopo.topology import vector
    from indoortopo.topology.jobs import rooms_job

    (a, b) = ends
    plan = tio.read_floorplan(office_tif)
    rooms = rooms_job(plan).rooms
    gpkg = tmp_path / "rooms.gpkg"
    tio.write_layers(gpkg, vector.room_layers(rooms, transform=plan.transform, crs=plan.crs))
    labels = tmp_path / "labels.tif"
    tio.write_raster(labels, rooms.labels.astype("uint32"), transform=plan.transform, crs=plan.crs)
    direct = route_job(plan, a, b)
    base = {"INPUT": str(office_tif), "START": f"{a[0]},{a[1]} [{CRS}]", "GOAL": f"{b[0]},{b[1]} [{CRS}]",
            "ROUTE": "TEMPORARY_OUTPUT", "SEGMENTS": "TEMPORARY_OUTPUT", "PROFILE": "TEMPORARY_OUTPUT"}
    layer = QgsVectorLayer(f"{gpkg}|layername=rooms", "rooms", "ogr")
    assert layer.isValid()
    raster = QgsRasterLayer(str(labels), "labels")
    wrong = tmp_path / "wrong.tif"
    tio.write_raster(wrong, np.ones((5, 5), np.uint32), transform=plan.transform, crs=plan.crs)
    try:
        for extra in ({"ROOMS": layer}, {"LABELS": raster}):
            res = processing.run("indoortopo:route", dict(base, **extra))
            ids = [f["room_id"] for f in res["SEGMENTS"].getFeatures()]
            del res
            assert ids == direct.segments.room_id.tolist()
        with pytest.raises(QgsProcessingException, match="the Room labels .* has 5 x 5 pixels"):
            processing.run("indoortopo:route", dict(base, LABELS=str(wrong)))
    finally:
        # layers made here are freed while QGIS still runs: freed after exitQgis they crash
        # it (the failing run gets a path: a layer object held by its traceback did)
        del layer, raster, extra
        gc.collect()
