"""Rooms and doors: the main algorithm."""

from qgis.core import (
    QgsProcessing,
    QgsProcessingOutputNumber,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFeatureSink,
    QgsProcessingParameterRasterDestination,
    QgsWkbTypes,
)

from .base import IndoorTopoAlgorithm

__all__ = ["RoomsAlgorithm"]


class RoomsAlgorithm(IndoorTopoAlgorithm):
    ROOMS = "ROOMS"
    DOORS = "DOORS"
    ADJACENCY = "ADJACENCY"
    LABELS = "LABELS"
    METHOD = "METHOD"
    OPENINGS = "OPENINGS"
    FURNITURE = "FURNITURE"
    SCAN = "SCAN"
    ROOM_COUNT = "ROOM_COUNT"
    DOOR_COUNT = "DOOR_COUNT"

    NAME = "rooms"
    DISPLAY_NAME = "Rooms and doors"
    HELP = (
        "<p>Segments a floorplan raster into rooms and finds the doors between them with the "
        "contraction pyramid (height = chessboard distance to the nearest wall; rooms are "
        "the basins of the component tree, doors the narrow passages between them).</p>"
        "<p><b>Rooms</b>: polygons with room_id, area, walkable (the area without the furniture "
        "drawn in), perimeter (map units), max_height, kernel_lvl, door_count. <b>Doors</b>: lines from wall to wall with door_id, room_a, "
        "room_b, width (map units), clearance. <b>Adjacency</b>: the room graph, one line per "
        "door from room A through the door to room B. <b>Labels</b> (optional): a GeoTIFF "
        "with the room id of every walkable pixel (0 = blocked).</p>"
        "<p><b>Room method</b>: <i>merge</i> (default) joins kernels that are not rooms of "
        "their own; <i>paper</i> gives one room per kernel, as published.</p>"
        "<p><b>Cut wide openings</b> (on by default): also turn openings as wide as the room "
        "behind them (open cubicles, rooms open along one side, doors as wide as the corridor) "
        "into doors, from wall end to wall end. Applies to the merge method on a plan in metres "
        "(a projected CRS or Pixel size) and is skipped otherwise.</p>"
        "<p><b>Draw rooms over their furniture</b>: blocked pieces that are short in every "
        "direction (tables, shelves, also against a wall; at most 2 m along rows, columns and "
        "diagonals and 3 m across) and touch only one room join that room, so its polygon "
        "has no holes or bites for them. Its area then counts them. On by default; applies "
        "like the openings (not on a scan). Turn it off to keep rooms to the walkable pixels.</p>"
        "<p><b>Map kind</b>: <i>auto</i> (default) segments a plan with unknown space (a ROS "
        "map's YAML thresholds, or the grey 205 / 127-128 of an occupancy grid image) as a "
        "robot's scan: turned upright when its walls are off the axes, clutter-tolerant merging, "
        "ray fragments into unknown space left out of the rooms; <i>drawing</i> segments it as a "
        "drawn plan; <i>scan</i> forces the scan rules.</p>"
    )

    #: Map kinds offered (rooms_job scan=): auto, scan, drawing.
    KINDS = (("auto", None), ("scan", True), ("drawing", False))

    #: Room methods offered (indoortopo.topology.rooms.METHODS), the default first.
    METHODS = ("merge", "paper")

    def initOutputs(self):  # noqa: N802
        self.addParameter(QgsProcessingParameterEnum(
            self.METHOD, "Room method", options=list(self.METHODS),
            defaultValue=0))
        self.addParameter(QgsProcessingParameterBoolean(
            self.OPENINGS, "Cut wide openings into doors",
            defaultValue=True))
        self.addParameter(QgsProcessingParameterBoolean(
            self.FURNITURE, "Draw rooms over their furniture",
            defaultValue=True))
        self.addParameter(QgsProcessingParameterEnum(
            self.SCAN, "Map kind",
            options=[k for k, _ in self.KINDS], defaultValue=0))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.ROOMS, "Rooms", QgsProcessing.TypeVectorPolygon))
        # secondary outputs: optional (qgis_process runs without them), made by default in the GUI
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.DOORS, "Doors", QgsProcessing.TypeVectorLine, optional=True,
            createByDefault=True))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.ADJACENCY, "Room adjacency", QgsProcessing.TypeVectorLine, optional=True,
            createByDefault=True))
        self.addParameter(QgsProcessingParameterRasterDestination(
            self.LABELS, "Room labels raster", optional=True, createByDefault=False))
        self.addOutput(QgsProcessingOutputNumber(self.ROOM_COUNT, "Number of rooms"))
        self.addOutput(QgsProcessingOutputNumber(self.DOOR_COUNT, "Number of doors"))

    def runJob(self, plan, parameters, context, progress):  # noqa: N802
        from indoortopo.topology.jobs import rooms_job

        method = self.METHODS[self.parameterAsEnum(parameters, self.METHOD, context)]
        # checked = where it applies (merge method, plan in metres), as the toolkit's default
        openings = None if self.parameterAsBoolean(parameters, self.OPENINGS, context) else False
        furniture = None if self.parameterAsBoolean(parameters, self.FURNITURE, context) else False
        scan = self.KINDS[self.parameterAsEnum(parameters, self.SCAN, context)][1]
        result = rooms_job(plan, method=method, openings=openings, furniture=furniture, scan=scan,
                           progress=progress)
        result.layers  # noqa: B018 - vectorise inside the job's progress/cancel window
        return result

    def writeOutputs(self, result, parameters, context, feedback):  # noqa: N802
        from .. import adapter

        crs = self.outputCrs(result.plan)
        layers = result.layers
        outputs = {}
        specs = (
            (self.ROOMS, "rooms", QgsWkbTypes.MultiPolygon),
            (self.DOORS, "doors", QgsWkbTypes.LineString),
            (self.ADJACENCY, "adjacency", QgsWkbTypes.LineString),
        )
        for i, (key, layer_name, wkb) in enumerate(specs):
            if key != self.ROOMS and self._optional(parameters, key) is None:
                continue  # not asked for
            feedback.setProgressText(f"writing {layer_name}")
            dest, _ = self.writeSink(key, layers[layer_name], wkb, crs, parameters, context,
                                     feedback, style=layer_name)
            outputs[key] = dest
            feedback.setProgress(self.JOB_SHARE + (100 - self.JOB_SHARE) * (i + 1) / 4)
        labels_path = self.parameterAsOutputLayer(parameters, self.LABELS, context)
        if labels_path:
            adapter.write_raster(labels_path, result.rooms.labels, result.plan)
            outputs[self.LABELS] = labels_path
        outputs[self.ROOM_COUNT] = int(result.rooms.count)
        outputs[self.DOOR_COUNT] = int(result.rooms.doors.count)
        feedback.pushInfo(f"{result.rooms.count} rooms, {result.rooms.doors.count} doors")
        return outputs
