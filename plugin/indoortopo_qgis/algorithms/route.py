"""Shortest path: a topology-aware route between two points, with segments and height profile."""

from qgis.core import (
    QgsProcessing,
    QgsProcessingOutputNumber,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterFeatureSink,
    QgsProcessingParameterNumber,
    QgsWkbTypes,
)

from .base import RouteInputs

__all__ = ["RouteAlgorithm"]


class RouteAlgorithm(RouteInputs):
    CORNER_CUTTING = "CORNER_CUTTING"
    SNAP_TOLERANCE = "SNAP_TOLERANCE"
    THETA = "THETA"
    ROUTE = "ROUTE"
    SEGMENTS = "SEGMENTS"
    PROFILE = "PROFILE"
    LENGTH = "LENGTH"
    COST = "COST"

    NAME = "route"
    DISPLAY_NAME = "Shortest path"
    HELP = (
        "<p>Finds the shortest walkable route between <i>Start</i> and <i>Goal</i> (points in "
        "any CRS; they are transformed to the floorplan's). With the <i>Height</i> weighting a "
        "step costs its length divided by the sum of the two pixels' heights (distance to the "
        "nearest wall), so the route keeps off the walls, as a person walks; <i>Plain</i> gives "
        "the geometrically shortest route. A point in a wall is moved to the nearest walkable "
        "pixel within <i>Snap tolerance</i> (map units; default 5 pixels).</p>"
        "<p><b>Route</b>: one line with length (map units), cost, weighting, start/goal. "
        "<b>Segments</b>: the route cut by rooms, kind room / corridor / door, with room_id, "
        "from_room, door_id, length. <b>Height profile</b>: a table with the distance along "
        "the route, the height (clearance, map units) and a bottleneck flag (height &le; "
        "<i>theta</i> layers; default 1.25 times the median door clearance of the plan).</p>"
    )

    def initOutputs(self):  # noqa: N802
        self.addRouteInputs()
        self.addParameter(QgsProcessingParameterBoolean(
            self.CORNER_CUTTING, "Allow corner cutting (diagonals past corners)",
            False))
        self.addParameter(QgsProcessingParameterNumber(
            self.SNAP_TOLERANCE, "Snap tolerance (map units; default 5 px)",
            QgsProcessingParameterNumber.Double, None, optional=True, minValue=0.0))
        self.addParameter(QgsProcessingParameterNumber(
            self.THETA, "Bottleneck threshold theta (layers)",
            QgsProcessingParameterNumber.Integer, None, optional=True, minValue=0))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.ROUTE, "Route", QgsProcessing.TypeVectorLine))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.SEGMENTS, "Route segments", QgsProcessing.TypeVectorLine))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.PROFILE, "Height profile", QgsProcessing.TypeVector))
        self.addOutput(QgsProcessingOutputNumber(self.LENGTH, "Route length (map units)"))
        self.addOutput(QgsProcessingOutputNumber(self.COST, "Route cost"))

    def runJob(self, plan, parameters, context, progress):  # noqa: N802
        from indoortopo.routing import route_job

        start, goal, weighting = self.routeInputs(parameters, context, plan)
        tol = None
        if self._optional(parameters, self.SNAP_TOLERANCE) is not None:
            tol = self.parameterAsDouble(parameters, self.SNAP_TOLERANCE, context)
        theta = None
        if self._optional(parameters, self.THETA) is not None:
            theta = self.parameterAsInt(parameters, self.THETA, context)
        return route_job(plan, start, goal, weighting=weighting,
                         corner_cutting=self.parameterAsBoolean(parameters, self.CORNER_CUTTING, context),
                         snap_tolerance=tol, theta=theta,
                         rooms=self.roomInputs(parameters, context, plan), progress=progress)

    def writeOutputs(self, result, parameters, context, feedback):  # noqa: N802
        import geopandas as gpd

        crs = self.outputCrs(result.plan)
        outputs = {}
        for key, name in ((self.ROUTE, "route"), (self.SEGMENTS, "segments")):
            feedback.setProgressText(f"writing {name}")
            outputs[key], _ = self.writeSink(key, result.layers[name], QgsWkbTypes.LineString,
                                             crs, parameters, context, feedback, style=name)
        table = result.profile_table
        frame = gpd.GeoDataFrame(table, geometry=gpd.GeoSeries([None] * len(table)))
        outputs[self.PROFILE], _ = self.writeSink(self.PROFILE, frame, QgsWkbTypes.NoGeometry,
                                                  crs, parameters, context, feedback)
        route = result.route
        outputs[self.LENGTH] = float(route.length)
        outputs[self.COST] = float(route.cost)
        kinds = list(result.segments.kind)
        feedback.pushInfo(f"route of {route.length:.6g} map units ({route.pixels.shape[0]} pixels), "
                          f"cost {route.cost:.6g}; {len(kinds)} segments, {kinds.count('door')} "
                          f"doors; {len(result.profile.runs)} bottlenecks at theta="
                          f"{result.profile.theta}")
        return outputs
