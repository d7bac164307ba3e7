"""Run inside the QGIS desktop by ``qgis --code`` (tests/plugin/test_desktop_gui.py).

As a user would on the bundled sample: load the floorplan, run *Rooms and
doors* and *Shortest path* with ``processing.runAndLoadResults``, look at the
map; then write what the window shows (layer tree order, each layer's
renderer and style) to ``result.json`` and the main window to
``screenshot.png`` in ``$INDOORTOPO_GUI_OUT``, and quit.

Not collected by pytest (``collect_ignore`` in conftest.py): it needs ``iface``.
"""

import json
import os
import traceback

from qgis.core import QgsProject
from qgis.PyQt.QtCore import QTimer
from qgis.PyQt.QtWidgets import QApplication
from qgis.utils import iface

OUT = os.environ["INDOORTOPO_GUI_OUT"]
ARGS = json.loads(os.environ["INDOORTOPO_GUI_ARGS"])


def _write(result):
    with open(os.path.join(OUT, "result.json"), "w", encoding="utf-8") as fh:
        json.dump(result, fh, indent=1)


def _describe(layer):
    r = layer.renderer() if hasattr(layer, "renderer") else None
    d = {"style": layer.customProperty("indoortopo/style"),
         "renderer": r.type() if r is not None else None, "features": None}
    if hasattr(layer, "featureCount"):
        d["features"] = layer.featureCount()
    if r is not None and r.type() == "singleSymbol":
        sym = r.symbol()
        d["colours"] = [sym.symbolLayer(k).color().name() for k in range(sym.symbolLayerCount())]
    if r is not None and r.type() == "categorizedSymbol":
        d["field"] = r.classAttribute()
        d["categories"] = len(r.categories())
    return d


def _run():
    import processing
    import indoortopo
    import indoortopo_qgis

    from qgis.utils import plugins

    result = {"plugin_loaded": "indoortopo_qgis" in plugins,
              "plugin_file": indoortopo_qgis.__file__, "toolkit_file": indoortopo.__file__}
    win = iface.mainWindow()
    win.resize(1280, 800)
    plan = iface.addRasterLayer(ARGS["sample"], "floorplan")
    crs = plan.crs().authid()
    processing.runAndLoadResults("indoortopo:rooms", {
        "INPUT": plan.id(), "ROOMS": "TEMPORARY_OUTPUT", "DOORS": "TEMPORARY_OUTPUT",
        "ADJACENCY": "TEMPORARY_OUTPUT"})
    (ax, ay), (bx, by) = ARGS["start"], ARGS["goal"]
    processing.runAndLoadResults("indoortopo:route", {
        "INPUT": plan.id(), "START": f"{ax},{ay} [{crs}]", "GOAL": f"{bx},{by} [{crs}]",
        "ROUTE": "TEMPORARY_OUTPUT", "SEGMENTS": "TEMPORARY_OUTPUT",
        "PROFILE": "TEMPORARY_OUTPUT"})
    result["tree"] = [n.name() for n in QgsProject.instance().layerTreeRoot().children()]
    result["layers"] = {n.name(): _describe(n.layer())
                        for n in QgsProject.instance().layerTreeRoot().findLayers()}
    result["dialogs"] = _dialog_scroll_bars()
    canvas = iface.mapCanvas()
    canvas.setExtent(plan.extent())
    canvas.refreshAllLayers()
    return result


def _widest(area):
    """What makes ``area`` scroll sideways: its width and its widest widgets."""
    from qgis.PyQt.QtWidgets import QWidget

    kids = sorted(((w.sizeHint().width(), type(w).__name__, getattr(w, "text", lambda: "")())
                   for w in area.widget().findChildren(QWidget)), reverse=True)[:3]
    return {"viewport": area.viewport().width(), "content": area.widget().sizeHint().width(),
            "widest": [list(k) for k in kids]}


def _dialog_scroll_bars():
    """Open every algorithm's dialog at QGIS's default size: is a horizontal scroll bar shown?"""
    import processing
    from qgis.core import QgsApplication
    from qgis.PyQt.QtWidgets import QScrollArea

    shown = {}
    for alg in QgsApplication.processingRegistry().providerById("indoortopo").algorithms():
        dlg = processing.createAlgorithmDialog(alg.id())
        dlg.resize(688, 523)
        dlg.show()
        QApplication.processEvents()
        areas = [a for a in dlg.findChildren(QScrollArea) if a.horizontalScrollBar().isVisible()]
        shown[alg.id()] = [_widest(a) for a in areas]
        dlg.close()
        dlg.deleteLater()
    QApplication.processEvents()
    return shown


def _shoot(result):
    canvas = iface.mapCanvas()
    canvas.waitWhileRendering()
    QApplication.processEvents()
    path = os.path.join(OUT, "screenshot.png")
    result["screenshot"] = path if iface.mainWindow().grab().save(path) else None
    _write(result)
    _quit()


def _quit():
    """Quit as the user does (File > Exit), without the questions about unsaved work."""
    QgsProject.instance().removeAllMapLayers()  # temporary layers would be asked about
    QgsProject.instance().setDirty(False)
    iface.actionExit().trigger()


def _start():
    try:
        result = _run()
    except Exception:  # reported to the test, which fails with it
        _write({"error": traceback.format_exc()})
        _quit()
        return
    QTimer.singleShot(3000, lambda: _safe_shoot(result))


def _safe_shoot(result):
    try:
        _shoot(result)
    except Exception:
        _write({"error": traceback.format_exc(), **result})
        _quit()


# the window is up and the plugins are loaded once the event loop runs
QTimer.singleShot(2000, _start)
