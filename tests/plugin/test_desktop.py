"""What a user sees in the QGIS window: layer order, default styles, progress text, labels.

Run headless through ``processing.runAndLoadResults`` (the same loading code
as the algorithm dialog: QGIS 3.22's ``handleAlgorithmResults``).  The real
desktop window is tested in ``test_desktop_gui.py``.
"""

import math

import pytest
from qgis.core import (
    QgsCategorizedSymbolRenderer,
    QgsProcessingFeedback,
    QgsProcessingParameterDefinition,
    QgsProcessingParameterEnum,
    QgsProject,
    QgsRasterLayer,
    QgsSingleSymbolRenderer,
    QgsVectorLayer,
)

from conftest import CRS, ORIGIN, PIXEL
from test_route import _free_pixel, _map

import processing

#: Longest parameter label (QGIS adds " [optional]" to optional ones), and
#: longest option of a choice (they widen the combo box), that fit the algorithm
#: dialog at its default size (688 x 523) without a horizontal scroll bar; the
#: help panel explains the rest.  Measured in the desktop (test_desktop_gui.py):
#: the parameter panel is 376 px wide, and "Band (default: automatic - grey, RGB
#: or RGBA) [optional]" (57 characters) needed 379 px.
MAX_LABEL = 54
MAX_OPTION = 50
OPTIONAL = " [optional]"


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


def test_parameter_labels_are_short(plugin):
    """Every label and choice fits the dialog; the details are in the help panel."""
    from qgis.core import QgsApplication

    algs = QgsApplication.processingRegistry().providerById("indoortopo").algorithms()
    assert len(algs) >= 15
    long_ = []
    for alg in algs:
        for d in alg.parameterDefinitions():
            if d.flags() & QgsProcessingParameterDefinition.FlagHidden:
                continue
            shown = d.description() + (
                OPTIONAL if d.flags() & QgsProcessingParameterDefinition.FlagOptional else "")
            if len(shown) > MAX_LABEL:
                long_.append((alg.name(), d.name(), shown))
            if isinstance(d, QgsProcessingParameterEnum):
                long_ += [(alg.name(), d.name(), o) for o in d.options() if len(o) > MAX_OPTION]
        assert alg.shortHelpString().strip(), alg.name()
    assert long_ == []


def test_point_picked_on_a_canvas_in_another_crs_arrives_in_the_plans_crs(plugin, office_tif,
                                                                           office, tmp_path):
    """The Start parameter's map tool, clicked on a canvas in WGS 84, gives the route's start
    in the plan's CRS (EPSG:25832): the dialog's value carries the canvas CRS and the
    algorithm transforms it."""
    from qgis.core import (QgsApplication, QgsCoordinateReferenceSystem, QgsCoordinateTransform,
                           QgsPointXY, QgsProcessingContext, QgsRectangle)
    from qgis.gui import QgsGui, QgsMapCanvas, QgsProcessingGui, QgsProcessingParameterWidgetContext
    from qgis.PyQt.QtCore import QPoint, Qt
    from qgis.PyQt.QtTest import QTest
    from qgis.PyQt.QtWidgets import QLineEdit, QToolButton

    wgs = QgsCoordinateReferenceSystem("EPSG:4326")
    to_wgs = QgsCoordinateTransform(QgsCoordinateReferenceSystem(CRS), wgs, QgsProject.instance())
    a = _map(*_free_pixel(office, (150, 200)))
    b = _map(*_free_pixel(office, (270, 370)))
    centre = to_wgs.transform(QgsPointXY(*a))
    canvas = QgsMapCanvas()
    canvas.resize(400, 300)
    canvas.setDestinationCrs(wgs)
    canvas.show()
    canvas.setExtent(QgsRectangle(centre.x() - 1e-4, centre.y() - 1e-4,
                                  centre.x() + 1e-4, centre.y() + 1e-4))
    canvas.refresh()
    QgsApplication.processEvents()

    alg = QgsApplication.processingRegistry().createAlgorithmById("indoortopo:route")
    wrapper = QgsGui.processingGuiRegistry().createParameterWidgetWrapper(
        alg.parameterDefinition("START"), QgsProcessingGui.Standard)
    widget_context = QgsProcessingParameterWidgetContext()
    widget_context.setMapCanvas(canvas)
    wrapper.setWidgetContext(widget_context)
    panel = wrapper.createWrappedWidget(QgsProcessingContext())
    try:
        panel.show()
        panel.findChild(QToolButton).click()  # "Pick from map"
        assert canvas.mapTool() is not None
        click = QPoint(240, 110)
        picked = canvas.getCoordinateTransform().toMapCoordinates(click.x(), click.y())
        QTest.mouseClick(canvas.viewport(), Qt.LeftButton, Qt.NoModifier, click)
        QgsApplication.processEvents()
        text = panel.findChild(QLineEdit).text()
        value = wrapper.parameterValue()
    finally:  # tear down in order: the map tool, the wrapper, its panel, then the canvas
        if canvas.mapTool() is not None:
            canvas.unsetMapTool(canvas.mapTool())
        del wrapper
        panel.close()
        panel.deleteLater()
        QgsApplication.processEvents()
        canvas.close()
        canvas.deleteLater()
        QgsApplication.processEvents()
    assert text.endswith(" [EPSG:4326]"), text
    x, y = (float(v) for v in text[:-len(" [EPSG:4326]")].split(","))
    assert (x, y) == (pytest.approx(picked.x(), abs=1e-6), pytest.approx(picked.y(), abs=1e-6))

    res = processing.run("indoortopo:route", {
        "INPUT": str(office_tif), "START": value, "GOAL": _point(b),
        "ROUTE": "TEMPORARY_OUTPUT", "SEGMENTS": "TEMPORARY_OUTPUT", "PROFILE": "TEMPORARY_OUTPUT"})
    feat = next(res["ROUTE"].getFeatures())
    back = QgsCoordinateTransform.ReverseTransform
    shown = to_wgs.transform(QgsPointXY(x, y), back)  # the value the dialog passes
    clicked = to_wgs.transform(picked, back)
    assert abs(clicked.x() - a[0]) < 10 and abs(clicked.y() - a[1]) < 10  # in the plan, metres
    assert (feat["start_x"], feat["start_y"]) == (pytest.approx(shown.x(), abs=1e-3),
                                                 pytest.approx(shown.y(), abs=1e-3))
    # within a pixel (5 cm) of the clicked spot: the text keeps enough decimals
    assert math.hypot(feat["start_x"] - clicked.x(), feat["start_y"] - clicked.y()) < PIXEL
