"""Helper of benchmarks/startup.py, run in QGIS's Python: the first Rooms and doors run after loading the plugin.

Loads the plugin into a headless QGIS as the desktop does (which starts its
background compile), waits for that task, then times one
``processing.run("indoortopo:rooms", ...)`` on the plan given.

Usage (environment as benchmarks/startup.py sets it):
    python benchmarks/_qgis_first_run.py PLAN.tif OUT_FOLDER
"""

import sys
import time

from qgis.core import QgsApplication

PLAN, OUT = sys.argv[1], sys.argv[2]


def main():
    app = QgsApplication([], False)
    app.initQgis()
    from processing.core.Processing import Processing

    Processing.initialize()
    import processing
    import indoortopo_qgis

    t = time.perf_counter()
    plugin = indoortopo_qgis.classFactory(None)
    plugin.initProcessing()
    plugin.compile_task.done.wait()
    compiled = time.perf_counter() - t
    t = time.perf_counter()
    res = processing.run("indoortopo:rooms", {"INPUT": PLAN, "ROOMS": f"{OUT}/rooms.gpkg",
                                              "DOORS": f"{OUT}/doors.gpkg", "ADJACENCY": f"{OUT}/adj.gpkg"})
    first = time.perf_counter() - t
    print(f"background compile {compiled:.2f} s, first rooms run {first:.2f} s "
          f"({res['ROOM_COUNT']} rooms, {len(plugin.compile_task.compiled)} kernels compiled)")
    plugin.unload()
    app.exitQgis()


if __name__ == "__main__":
    main()
