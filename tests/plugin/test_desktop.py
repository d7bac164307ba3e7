"""What a user sees in the QGIS window: layer order, default styles, progress text, labels.

Run headless through ``processing.runAndLoadResults`` (the same loading code
as the algorithm dialog: QGIS 3.22's ``handleAlgorithmResults``).  The real
desktop window is tested in ``test_desktop_gui.py``.
"""

import pytest
from qgis.core import (
    QgsCategorizedSymbolRenderer,
    QgsProcessingFeedback,
    QgsProcessingParameterEnum,
    QgsProject,
    QgsRasterLayer,
    QgsSingleSymbolRenderer,
    QgsVectorLayer,
)

from conftest import CRS, ORIGIN
from test_route import _free_pixel, _map

import processing

#: Longest parameter label, and longest option of a choice (they widen the
#: combo box), that fit the algorithm dialog at its default size (688 x 523)
#: without a horizontal scroll bar; the help panel explains the rest.
MAX_LABEL = 50
MAX_OPTION = 50


@pytest.fixture
def project(plugin, office_tif):
    """A project holding only the floorplan, as a user starts."""
    proj = QgsProject.instance()
    proj.clear()
    plan = QgsRasterLayer(str(office_tif), "floorplan")
    assert plan.isValid()
    proj.addMapLayer(plan)
    yield proj, plan
    proj.clear()


def _tree(proj):
    return [n.name() for n in proj.layerTreeRoot().children()]


def _point(xy):
    return f"{xy[0]},{xy[1]} [{CRS}]"


def _top_colour(layer):
    sym = layer.renderer().symbol()
    return sym.symbolLayer(sym.symbolLayerCount() - 1).color().name()


def test_rooms_results_stack_as_a_map_is_read(project):
    proj, plan = project
    processing.runAndLoadResults("indoortopo:rooms", {
        "INPUT": plan.id(), "ROOMS": "TEMPORARY_OUTPUT", "DOORS": "TEMPORARY_OUTPUT",
        "ADJACENCY": "TEMPORARY_OUTPUT"})
    assert _tree(proj) == ["Room adjacency", "Doors", "Rooms", "floorplan"]
    # a second run: its layers join the block, newest first within each rank
    processing.runAndLoadResults("indoortopo:rooms", {
        "INPUT": plan.id(), "ROOMS": "TEMPORARY_OUTPUT", "DOORS": "TEMPORARY_OUTPUT",
        "ADJACENCY": "TEMPORARY_OUTPUT", "METHOD": 1})
    names = _tree(proj)
    assert names == ["Room adjacency"] * 2 + ["Doors"] * 2 + ["Rooms"] * 2 + ["floorplan"]


def test_loaded_results_have_the_plugin_styles(project, office):
    from indoortopo_qgis import styles

    proj, plan = project
    a, b = _map(*_free_pixel(office, (30, 30))), _map(*_free_pixel(office, (270, 370)))
    processing.runAndLoadResults("indoortopo:rooms", {
        "INPUT": plan.id(), "ROOMS": "TEMPORARY_OUTPUT", "DOORS": "TEMPORARY_OUTPUT",
        "ADJACENCY": "TEMPORARY_OUTPUT"})
    processing.runAndLoadResults("indoortopo:route", {
        "INPUT": plan.id(), "START": _point(a), "GOAL": _point(b), "ROUTE": "TEMPORARY_OUTPUT",
        "SEGMENTS": "TEMPORARY_OUTPUT", "PROFILE": "TEMPORARY_OUTPUT"})
    processing.runAndLoadResults("indoortopo:alternatives", {
        "INPUT": plan.id(), "START": _point(a), "GOAL": _point(b), "K": 3,
        "OUTPUT": "TEMPORARY_OUTPUT"})
    processing.runAndLoadResults("indoortopo:guidance", {
        "INPUT": plan.id(), "START": _point(a), "GOAL": _point(b), "STEPS": "TEMPORARY_OUTPUT"})
    by_name = {}
    for node in proj.layerTreeRoot().children():
        by_name.setdefault(node.name(), node.layer())
    names = [n for n in _tree(proj) if n != "Height profile"]  # a table: not drawn
    # points/lines above polygons above the floorplan; guidance steps and routes on top
    order = {n: i for i, n in enumerate(names)}
    assert order["Rooms"] == len(names) - 2 and names[-1] == "floorplan"
    for line in ("Room adjacency", "Doors"):
        assert order[line] < order["Rooms"]
    assert order["Room adjacency"] < order["Doors"]
    steps, route, alts = (by_name[n] for n in ("Instruction segments", "Route", "Alternatives"))
    assert order["Instruction segments"] == 0
    assert max(order["Route"], order["Alternatives"], order["Route segments"]) < \
        order["Room adjacency"]

    rooms = by_name["Rooms"]
    assert isinstance(rooms.renderer(), QgsCategorizedSymbolRenderer)
    assert rooms.renderer().classAttribute() == "room_id"
    assert len(rooms.renderer().categories()) == rooms.featureCount()
    assert _top_colour(by_name["Doors"]) == "#e31a1c"
    assert isinstance(route.renderer(), QgsSingleSymbolRenderer)
    assert _top_colour(route) == styles.ROUTE_COLOUR
    assert route.renderer().symbol().symbolLayer(0).color().name() == "#ffffff"  # casing
    cats = alts.renderer().categories()
    ranks = sorted(int(f["rank"]) for f in alts.getFeatures())
    assert alts.renderer().classAttribute() == "rank" and [int(c.value()) for c in cats] == ranks
    assert [c.symbol().symbolLayer(1).color().name() for c in cats] == \
        list(styles.RANK_COLOURS[:len(ranks)])
    assert steps.labelsEnabled() and steps.labeling().settings().fieldName == "step"
    for layer in (rooms, route, alts, steps):
        assert layer.customProperty("indoortopo/style") in styles.STYLES


def test_rasters_go_below_the_vector_results(project):
    proj, plan = project
    processing.runAndLoadResults("indoortopo:rooms", {
        "INPUT": plan.id(), "ROOMS": "TEMPORARY_OUTPUT", "DOORS": "TEMPORARY_OUTPUT",
        "ADJACENCY": "TEMPORARY_OUTPUT", "LABELS": "TEMPORARY_OUTPUT"})
    assert _tree(proj) == ["Room adjacency", "Doors", "Rooms", "Room labels raster", "floorplan"]


class _Texts(QgsProcessingFeedback):
    def __init__(self):
        super().__init__()
        self.texts = []

    def setProgressText(self, text):  # noqa: N802
        self.texts.append(text)
        super().setProgressText(text)


def test_reading_a_small_layer_reports_its_real_count(plugin):
    from indoortopo_qgis import adapter

    layer = QgsVectorLayer(f"Point?crs={CRS}&field=n:integer", "events", "memory")
    from qgis.core import QgsFeature, QgsGeometry, QgsPointXY

    feats = []
    for i in range(35):
        f = QgsFeature(layer.fields())
        f.setAttributes([i])
        f.setGeometry(QgsGeometry.fromPointXY(QgsPointXY(ORIGIN[0] + i, ORIGIN[1] - i)))
        feats.append(f)
    layer.dataProvider().addFeatures(feats)
    fb = _Texts()
    gdf = adapter.vector_layer_to_gdf(layer, feedback=fb, what="EVENTS")
    assert len(gdf) == 35
    assert fb.texts[-1] == "read EVENTS: 35 features"
