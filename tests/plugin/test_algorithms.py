"""Each algorithm through processing.run, compared with the toolkit called directly."""

import json
import xml.etree.ElementTree as ET

import geopandas as gpd
import numpy as np
import pytest
import rasterio
from qgis.core import QgsProcessingFeedback, QgsVectorLayer

from conftest import CRS

import processing

ROOM_FIELDS = {"room_id", "area", "walkable", "perimeter", "max_height", "kernel_lvl", "door_count"}
DOOR_FIELDS = {"door_id", "room_a", "room_b", "width", "clearance", "narrow"}


def _fields(layer):
    return {f.name() for f in layer.fields()}


def _sum(layer, name):
    return sum(f[name] for f in layer.getFeatures())


def test_rooms_memory_outputs_match_toolkit(plugin, office_tif, expected, tmp_path):
    labels = tmp_path / "labels.tif"
    res = processing.run("indoortopo:rooms", {
        "INPUT": str(office_tif), "ROOMS": "TEMPORARY_OUTPUT", "DOORS": "TEMPORARY_OUTPUT",
        "ADJACENCY": "TEMPORARY_OUTPUT", "LABELS": str(labels)})
    direct = expected["rooms"]
    rooms, doors, adj = res["ROOMS"], res["DOORS"], res["ADJACENCY"]
    assert rooms.featureCount() == len(direct.layers["rooms"]) == direct.rooms.count > 1
    assert doors.featureCount() == len(direct.layers["doors"]) == direct.rooms.doors.count > 0
    assert adj.featureCount() == len(direct.layers["adjacency"])
    assert res["ROOM_COUNT"] == direct.rooms.count and res["DOOR_COUNT"] == direct.rooms.doors.count
    assert ROOM_FIELDS <= _fields(rooms)
    assert DOOR_FIELDS <= _fields(doors)
    assert {"door_id", "room_a", "room_b"} <= _fields(adj)
    for layer in (rooms, doors, adj):
        assert layer.crs().authid() == CRS
    area = sum(f.geometry().area() for f in rooms.getFeatures())
    assert area == pytest.approx(expected["plan"].free_area, rel=1e-9)
    assert _sum(rooms, "area") == pytest.approx(expected["plan"].free_area, rel=1e-9)
    assert sorted(f["room_id"] for f in rooms.getFeatures()) == list(range(1, direct.rooms.count + 1))
    with rasterio.open(labels) as ds:
        assert ds.crs.to_epsg() == 25832
        assert ds.transform == expected["plan"].transform
        np.testing.assert_array_equal(ds.read(1), direct.rooms.labels)


def test_rooms_to_geopackage_and_shapefile(plugin, office_tif, expected, tmp_path):
    out = {"ROOMS": tmp_path / "rooms.gpkg", "DOORS": tmp_path / "doors.shp",
           "ADJACENCY": tmp_path / "adjacency.gpkg"}
    res = processing.run("indoortopo:rooms", {"INPUT": str(office_tif),
                                               **{k: str(v) for k, v in out.items()}})
    assert "LABELS" not in res or not res["LABELS"]
    direct = expected["rooms"].layers
    for key, name in (("ROOMS", "rooms"), ("DOORS", "doors"), ("ADJACENCY", "adjacency")):
        gdf = gpd.read_file(out[key])
        assert len(gdf) == len(direct[name])
        assert gdf.crs.to_epsg() == 25832
    rooms = gpd.read_file(out["ROOMS"])
    assert ROOM_FIELDS <= set(rooms.columns)
    assert rooms.area.sum() == pytest.approx(expected["plan"].free_area, rel=1e-9)
    doors = gpd.read_file(out["DOORS"])
    assert DOOR_FIELDS <= set(doors.columns)
    np.testing.assert_allclose(np.sort(doors["width"]), np.sort(direct["doors"]["width"]))


def test_rooms_two_rooms_and_door(plugin, two_rooms_tif):
    res = processing.run("indoortopo:rooms", {
        "INPUT": str(two_rooms_tif), "ROOMS": "TEMPORARY_OUTPUT", "DOORS": "TEMPORARY_OUTPUT",
        "ADJACENCY": "TEMPORARY_OUTPUT"})
    assert (res["ROOM_COUNT"], res["DOOR_COUNT"]) == (2, 1)
    door = next(res["DOORS"].getFeatures())
    assert {door["room_a"], door["room_b"]} == {1, 2}
    # 2 rooms of 20 x 30 px and a 4 x 2 px door opening, 0.1 m pixels
    assert _sum(res["ROOMS"], "area") == pytest.approx((2 * 20 * 30 + 4 * 2) * 0.01)


def test_rooms_method_parameter_matches_the_toolkit(plugin, office_tif, expected):
    from indoortopo.topology.jobs import rooms_job

    for index, method in enumerate(("merge", "paper")):
        res = processing.run("indoortopo:rooms", {
            "INPUT": str(office_tif), "METHOD": index, "ROOMS": "TEMPORARY_OUTPUT",
            "DOORS": "TEMPORARY_OUTPUT", "ADJACENCY": "TEMPORARY_OUTPUT"})
        direct = rooms_job(expected["plan"], method=method)
        assert res["ROOM_COUNT"] == direct.rooms.count
        assert res["DOOR_COUNT"] == direct.rooms.doors.count


def test_tree_layers_and_graph_files(plugin, office_tif, expected, tmp_path):
    direct = expected["rooms"]
    for suffix in ("json", "graphml"):
        graph = tmp_path / f"tree.{suffix}"
        res = processing.run("indoortopo:tree", {
            "INPUT": str(office_tif), "NODES": "TEMPORARY_OUTPUT", "LINKS": "TEMPORARY_OUTPUT",
            "GRAPH": str(graph)})
        assert res["NODES"].featureCount() == direct.tree.n_nodes == res["NODE_COUNT"]
        assert res["LINKS"].featureCount() == len(direct.tree_layers["links"])
        assert {"node_id", "level", "area_px", "parent", "kernel", "maximal"} <= _fields(res["NODES"])
        assert {"child", "parent", "level"} <= _fields(res["LINKS"])
        assert res["NODES"].crs().authid() == CRS
        if suffix == "json":
            data = json.loads(graph.read_text(encoding="utf-8"))
            assert len(data["nodes"]) == direct.tree.n_nodes
            assert len(data["edges"]) == len(direct.tree_layers["links"])
        else:
            root = ET.parse(graph).getroot()
            ns = {"g": "http://graphml.graphdrawing.org/xmlns"}
            assert len(root.findall(".//g:node", ns)) == direct.tree.n_nodes


def test_tree_rejects_unknown_graph_suffix(plugin, office_tif, tmp_path):
    from qgis.core import QgsProcessingException

    with pytest.raises(QgsProcessingException):
        processing.run("indoortopo:tree", {
            "INPUT": str(office_tif), "NODES": "TEMPORARY_OUTPUT", "LINKS": "TEMPORARY_OUTPUT",
            "GRAPH": str(tmp_path / "tree.xml")})
    assert not (tmp_path / "tree.xml").exists()


def test_pyramid_rasters(plugin, office_tif, expected, tmp_path):
    res = processing.run("indoortopo:pyramid", {
        "INPUT": str(office_tif), "HEIGHT": str(tmp_path / "h.tif"),
        "DEGREE": str(tmp_path / "d.tif")})
    pyr = expected["pyramid"].pyramid
    assert res["LEVELS"] == pyr.levels
    with rasterio.open(res["HEIGHT"]) as ds:
        assert ds.crs.to_epsg() == 25832
        np.testing.assert_array_equal(ds.read(1), pyr.height)
    with rasterio.open(res["DEGREE"]) as ds:
        np.testing.assert_array_equal(ds.read(1), pyr.degree)


def test_components(plugin, office_tif, expected):
    res = processing.run("indoortopo:components", {
        "INPUT": str(office_tif), "TAU": 12, "OUTPUT": "TEMPORARY_OUTPUT"})
    direct = expected["pyramid"]
    layer = res["OUTPUT"]
    assert layer.featureCount() == direct.components.count == res["COUNT"] > 1
    assert {"comp_id", "tau", "area"} <= _fields(layer)
    assert {f["tau"] for f in layer.getFeatures()} == {12}
    assert layer.crs().authid() == CRS
    assert _sum(layer, "area") == pytest.approx(float(direct.component_layer.area.sum()))


def test_evaluate_segmentation(plugin, office_tif, office_truth_tif, expected, tmp_path):
    from indoortopo import evaluate as ev

    labels = tmp_path / "labels.tif"
    processing.run("indoortopo:rooms", {
        "INPUT": str(office_tif), "ROOMS": "TEMPORARY_OUTPUT", "DOORS": "TEMPORARY_OUTPUT",
        "ADJACENCY": "TEMPORARY_OUTPUT", "LABELS": str(labels)})
    res = processing.run("indoortopo:evaluate", {
        "PREDICTED": str(labels), "GROUND_TRUTH": str(office_truth_tif), "GT_FORMAT": 1,
        "MIN_SIZE": 100, "OUTPUT": "TEMPORARY_OUTPUT"})
    from conftest import synthetic

    truth = synthetic.office_floor((300, 400), seed=1).labels
    want = ev.evaluate(expected["rooms"].rooms.labels, truth, min_size=100).as_dict()
    table = res["OUTPUT"]
    assert table.featureCount() == 1
    row = next(table.getFeatures())
    for key, value in want.items():
        assert res[key.upper()] == pytest.approx(value)
        assert row[key] == pytest.approx(value)
    assert 0 < want["recall"] <= 1


class _Recorder(QgsProcessingFeedback):
    def __init__(self):
        super().__init__()
        self.progress = []
        self.texts = []
        self.progressChanged.connect(self.progress.append)

    def setProgressText(self, text):  # noqa: N802
        self.texts.append(text)
        super().setProgressText(text)


def test_progress_is_reported(plugin, two_rooms_tif):
    fb = _Recorder()
    processing.run("indoortopo:rooms", {
        "INPUT": str(two_rooms_tif), "ROOMS": "TEMPORARY_OUTPUT", "DOORS": "TEMPORARY_OUTPUT",
        "ADJACENCY": "TEMPORARY_OUTPUT"}, feedback=fb)
    assert fb.progress and fb.progress[-1] == 100
    assert fb.progress == sorted(fb.progress)
    assert any("segmenting" in t for t in fb.texts)


def test_styles_applied_when_loaded(plugin, two_rooms_tif):
    from qgis.core import QgsCategorizedSymbolRenderer, QgsProcessingContext, QgsProject

    from indoortopo_qgis.algorithms.rooms import RoomsAlgorithm

    project = QgsProject()
    context = QgsProcessingContext()
    context.setProject(project)
    fb = QgsProcessingFeedback()
    alg = RoomsAlgorithm()
    alg.initAlgorithm()
    params = {"INPUT": str(two_rooms_tif), "ROOMS": "TEMPORARY_OUTPUT",
              "DOORS": "TEMPORARY_OUTPUT", "ADJACENCY": "TEMPORARY_OUTPUT"}
    # Ask QGIS to load every sink on completion, as the toolbox does.
    for key in ("ROOMS", "DOORS", "ADJACENCY"):
        from qgis.core import QgsProcessingOutputLayerDefinition
        d = QgsProcessingOutputLayerDefinition("TEMPORARY_OUTPUT", project)
        params[key] = d
    res, ok = alg.run(params, context, fb)
    assert ok
    details = context.layersToLoadOnCompletion()
    assert len(details) == 3
    for layer_id, detail in details.items():
        layer = context.getMapLayer(layer_id)
        assert isinstance(layer, QgsVectorLayer)
        proc = detail.postProcessor()
        assert proc is not None
        proc.postProcessLayer(layer, context, fb)
        if layer_id == res["ROOMS"]:
            assert isinstance(layer.renderer(), QgsCategorizedSymbolRenderer)
            assert len(layer.renderer().categories()) == 2
        elif layer_id == res["DOORS"]:
            sym = layer.renderer().symbol()
            assert sym.color().name() == "#e31a1c" and sym.width() >= 1


@pytest.mark.parametrize("band", [None, 1])
def test_non_file_layers_are_read_through_raster_blocks(plugin, office_tif, expected, monkeypatch,
                                                        band):
    """Layers that are not files (WMS, databases...) go through QgsRasterBlock: same result."""
    from qgis.core import QgsRasterLayer

    from indoortopo_qgis import adapter

    monkeypatch.setattr(adapter, "_file_path", lambda layer: None)
    layer = QgsRasterLayer(str(office_tif), "office")
    plan = adapter.floorplan_from_layer(layer, band=band)
    np.testing.assert_array_equal(plan.free, expected["plan"].free)
    assert plan.transform.almost_equals(expected["plan"].transform)
    assert adapter.qgis_crs(plan, layer).authid() == CRS
    assert plan.source == "QGIS layer office"


def _cubicles_tif(path, pixel):
    """A corridor above four open cubicles (as in tests/toolkit/test_openings.py)."""
    from conftest import _transform
    from indoortopo import io as tio

    free = np.zeros((90, 302), dtype=bool)
    free[1:41, 1:300] = True
    free[41:81, 60:230] = True
    for c in range(60, 230, 42):
        free[41:81, c:c + 2] = False
    tio.write_raster(path, free.astype(np.uint8) * 255, transform=_transform(pixel), crs=CRS)
    return path


def test_rooms_with_openings_match_toolkit(plugin, tmp_path):
    from indoortopo import io as tio
    from indoortopo.topology.jobs import rooms_job

    tif = _cubicles_tif(tmp_path / "cubicles.tif", 0.05)
    res = processing.run("indoortopo:rooms", {
        "INPUT": str(tif), "OPENINGS": True, "ROOMS": "TEMPORARY_OUTPUT", "DOORS": "TEMPORARY_OUTPUT",
        "ADJACENCY": "TEMPORARY_OUTPUT"})
    default = processing.run("indoortopo:rooms", {
        "INPUT": str(tif), "ROOMS": "TEMPORARY_OUTPUT", "DOORS": "TEMPORARY_OUTPUT",
        "ADJACENCY": "TEMPORARY_OUTPUT"})
    plain = processing.run("indoortopo:rooms", {
        "INPUT": str(tif), "OPENINGS": False, "ROOMS": "TEMPORARY_OUTPUT", "DOORS": "TEMPORARY_OUTPUT",
        "ADJACENCY": "TEMPORARY_OUTPUT"})
    direct = rooms_job(tio.read_floorplan(tif), openings=True)
    assert res["ROOM_COUNT"] == default["ROOM_COUNT"] == direct.rooms.count == 5 > plain["ROOM_COUNT"]
    assert res["DOOR_COUNT"] == direct.rooms.doors.count
    area = sum(f.geometry().area() for f in res["ROOMS"].getFeatures())
    assert area == pytest.approx(direct.plan.free_area, rel=1e-9)
    widths = sorted(f["width"] for f in res["DOORS"].getFeatures())
    np.testing.assert_allclose(widths, np.sort(direct.layers["doors"]["width"]))


def test_rooms_over_furniture_match_toolkit(plugin, tmp_path):
    from conftest import _transform
    from indoortopo import io as tio
    from indoortopo import synthetic
    from indoortopo.topology.jobs import rooms_job

    free = synthetic.office_floor((300, 400), seed=3, furniture=0.4).free
    tif = tmp_path / "furnished.tif"
    tio.write_raster(tif, free.astype(np.uint8) * 255, transform=_transform(0.05), crs=CRS)
    params = {"INPUT": str(tif), "ROOMS": "TEMPORARY_OUTPUT", "DOORS": "TEMPORARY_OUTPUT",
              "ADJACENCY": "TEMPORARY_OUTPUT"}
    res = processing.run("indoortopo:rooms", params)  # furniture is on by default
    plain = processing.run("indoortopo:rooms", dict(params, FURNITURE=False))
    direct = rooms_job(tio.read_floorplan(tif), furniture=True)
    area = sum(f.geometry().area() for f in res["ROOMS"].getFeatures())
    plain_area = sum(f.geometry().area() for f in plain["ROOMS"].getFeatures())
    assert area == pytest.approx(direct.layers["rooms"].area.sum(), rel=1e-9)
    assert plain_area == pytest.approx(direct.plan.free_area, rel=1e-9)
    assert area > plain_area
    walkable = sum(f["walkable"] for f in res["ROOMS"].getFeatures())
    assert walkable == pytest.approx(direct.plan.free_area, rel=1e-9)
    assert res["ROOM_COUNT"] == direct.rooms.count


def test_rooms_with_openings_checked_apply_where_they_can(plugin, tmp_path):
    """Checked openings and furniture (the default) are skipped for the paper method and for a
    plan in pixels, as in the toolkit, instead of failing the run."""
    from indoortopo import io as tio
    from indoortopo.topology.jobs import rooms_job

    tif = _cubicles_tif(tmp_path / "cubicles.tif", 0.05)
    base = {"INPUT": str(tif), "OPENINGS": True, "FURNITURE": True, "ROOMS": "TEMPORARY_OUTPUT",
            "DOORS": "TEMPORARY_OUTPUT", "ADJACENCY": "TEMPORARY_OUTPUT"}
    paper = processing.run("indoortopo:rooms", dict(base, METHOD=1))
    assert paper["ROOM_COUNT"] == rooms_job(tio.read_floorplan(tif), method="paper").rooms.count < 5
    png = tmp_path / "cubicles.png"  # no world file: pixel units, no metres to measure openings by
    from PIL import Image
    Image.fromarray(tio.read_floorplan(tif).free.astype(np.uint8) * 255).save(png)
    pixels = processing.run("indoortopo:rooms", dict(base, INPUT=str(png)))
    assert pixels["ROOM_COUNT"] == rooms_job(tio.read_floorplan(png)).rooms.count < 5


def test_rooms_map_kind_scan_and_drawing(plugin, tmp_path):
    """A scan (unknown grey 205) leaves its ray fragment unassigned; Map kind = drawing does not."""
    from conftest import _transform
    from indoortopo import io as tio
    from indoortopo.topology.jobs import rooms_job

    img = np.full((60, 90), 205, np.uint8)
    img[9:41, 9:51] = 0
    img[10:40, 10:50] = 254
    img[50:53, 60:66] = 254  # an isolated ray fragment in unknown space
    tif = tmp_path / "scan.tif"
    tio.write_raster(tif, img, transform=_transform(0.05), crs=CRS)
    params = {"INPUT": str(tif), "ROOMS": "TEMPORARY_OUTPUT", "DOORS": "TEMPORARY_OUTPUT",
              "ADJACENCY": "TEMPORARY_OUTPUT"}
    scan = processing.run("indoortopo:rooms", params)
    drawing = processing.run("indoortopo:rooms", dict(params, SCAN=2))
    direct = rooms_job(tio.read_floorplan(tif))
    assert direct.rooms.unassigned == 18
    assert scan["ROOM_COUNT"] == direct.rooms.count == 1
    assert drawing["ROOM_COUNT"] == 2
    area = sum(f.geometry().area() for f in scan["ROOMS"].getFeatures())
    assert area == pytest.approx(direct.plan.free_area - 18 * 0.05 ** 2, rel=1e-9)
