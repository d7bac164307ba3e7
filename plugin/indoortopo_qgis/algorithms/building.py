"""Multi-floor buildings: *Building rooms*, *Building route* and *Building hotspots*.

The building comes either from a building file (YAML/JSON, as for
``indoortopo building``) or from floor raster layers (in level order) plus a
connector layer (points or polygons with id, kind, floors, ...).
"""

import os
import warnings

from qgis.core import (
    QgsProcessing,
    QgsProcessingException,
    QgsProcessingOutputNumber,
    QgsProcessingOutputString,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFeatureSink,
    QgsProcessingParameterFeatureSource,
    QgsProcessingParameterField,
    QgsProcessingParameterFile,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterMultipleLayers,
    QgsProcessingParameterNumber,
    QgsProcessingParameterPoint,
    QgsProcessingParameterString,
    QgsWkbTypes,
)

from .. import deps
from .alternatives import AlternativesAlgorithm
from .base import IndoorTopoBase

__all__ = ["BuildingAlgorithm", "BuildingRoomsAlgorithm", "BuildingRouteAlgorithm",
           "BuildingHotspotsAlgorithm"]

_INPUT_HELP = (
    "<p><b>Building file</b>: a YAML or JSON building file (floors with id, level, elevation, "
    "raster; connectors), as for <code>indoortopo building</code>. Or, without it: "
    "<b>Floor rasters</b> in level order (the first is level 0; floor ids are the layer names "
    "or the comma-separated <i>Floor ids</i>; "
    "elevation = level &times; <i>Storey height</i>) and a <b>Connector layer</b>: points or "
    "polygons in the floors' CRS with fields <code>id</code>, <code>kind</code> "
    "(stairs / elevator / ramp), <code>floors</code> (comma-separated floor ids), optional "
    "<code>cost</code>, <code>cost_unit</code> (m / s), <code>step_free</code>.</p>"
)


class BuildingAlgorithm(IndoorTopoBase):
    """Shared inputs: BUILDING file, or FLOORS + CONNECTORS + STOREY."""

    BUILDING = "BUILDING"
    FLOORS = "FLOORS"
    FLOOR_IDS = "FLOOR_IDS"
    CONNECTORS = "CONNECTORS"
    STOREY = "STOREY"

    def shortHelpString(self):  # noqa: N802
        return self.HELP + _INPUT_HELP

    def initAlgorithm(self, config=None):  # noqa: N802
        self.addParameter(QgsProcessingParameterFile(
            self.BUILDING, "Building file (YAML or JSON)", optional=True,
            fileFilter="Building files (*.yaml *.yml *.json)"))
        self.addParameter(QgsProcessingParameterMultipleLayers(
            self.FLOORS, "Floor rasters, in level order",
            QgsProcessing.TypeRaster, optional=True))
        self.addParameter(QgsProcessingParameterString(
            self.FLOOR_IDS, "Floor ids, comma-separated",
            optional=True))
        self.addParameter(QgsProcessingParameterFeatureSource(
            self.CONNECTORS, "Connector layer (stairs, elevators, ramps)",
            [QgsProcessing.TypeVectorPoint, QgsProcessing.TypeVectorPolygon], optional=True))
        self.addParameter(QgsProcessingParameterNumber(
            self.STOREY, "Storey height (metres, for floor rasters)",
            QgsProcessingParameterNumber.Double, 3.0, minValue=0.0))
        self.initOutputs()

    def readBuilding(self, parameters, context, feedback):  # noqa: N802
        from indoortopo import building as tb

        from .. import adapter

        path = self.parameterAsFile(parameters, self.BUILDING, context) \
            if self._optional(parameters, self.BUILDING) is not None else ""
        if path:
            with adapter.toolkit_errors(self):
                b = tb.load_building(path)
            self._crs_layer = None
            return b
        layers = self.parameterAsLayerList(parameters, self.FLOORS, context) \
            if self._optional(parameters, self.FLOORS) is not None else []
        if not layers:
            raise QgsProcessingException(
                "give a Building file, or Floor rasters (in level order) and a Connector layer")
        storey = self.parameterAsDouble(parameters, self.STOREY, context)
        ids = [layer.name() for layer in layers]
        if self._optional(parameters, self.FLOOR_IDS) is not None:
            given = [s.strip() for s in self.parameterAsString(parameters, self.FLOOR_IDS, context).split(",")]
            given = [s for s in given if s]
            if len(given) != len(layers):
                raise QgsProcessingException(
                    f"FLOOR_IDS lists {len(given)} floor id(s) but {len(layers)} floor raster(s) are "
                    "given; give one id per raster, in the same order")
            ids = given
        floors = []
        with adapter.toolkit_errors(self):
            for level, (fid, layer) in enumerate(zip(ids, layers)):
                plan = adapter.floorplan_from_layer(layer)
                floors.append(tb.Floor(fid, level, level * storey, plan))
        connectors = []
        if self._optional(parameters, self.CONNECTORS) is not None:
            source = self.parameterAsSource(parameters, self.CONNECTORS, context)
            if source is None:
                raise QgsProcessingException(self.invalidSourceError(parameters, self.CONNECTORS))
            frame = adapter.vector_layer_to_gdf(source, crs=layers[0].crs(),
                                                transform_context=context.transformContext(),
                                                feedback=feedback, what="CONNECTORS")
            with adapter.toolkit_errors(self):
                connectors = tb.connectors_from_frame(frame, where="CONNECTORS")
        with adapter.toolkit_errors(self):
            b = tb.Building(floors, connectors, name="building")
        self._crs_layer = layers[0]
        return b

    def buildingCrs(self, building):  # noqa: N802
        from .. import adapter

        return adapter.qgis_crs(building.floors[0].plan, getattr(self, "_crs_layer", None))

    def reportProblems(self, building, feedback):  # noqa: N802
        for p in building.problems():
            if p.severity == "error":
                feedback.reportError(str(p), fatalError=False)
            else:
                feedback.pushWarning(str(p))

    def checkInputs(self, parameters, context):  # noqa: N802
        """Checks of parameters that need no building, run before it is read (default: none)."""

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802
        deps.require()
        import indoortopo

        from .. import adapter

        feedback.pushInfo(f"indoortopo {indoortopo.__version__} from "
                          f"{os.path.dirname(indoortopo.__file__)}")
        with adapter.toolkit_errors(self):
            self.checkInputs(parameters, context)
        b = self.readBuilding(parameters, context, feedback)
        feedback.pushInfo(repr(b))
        self.reportProblems(b, feedback)
        progress = adapter.progress_callback(feedback, 0.0, 85.0)
        with adapter.toolkit_errors(self):
            result = self.runJob(b, parameters, context, progress)
        if feedback.isCanceled():
            raise QgsProcessingException("Cancelled by the user")
        with adapter.toolkit_errors(self):
            outputs = self.writeOutputs(b, result, parameters, context, feedback)
        feedback.setProgress(100.0)
        return outputs


class BuildingRoomsAlgorithm(BuildingAlgorithm):
    ROOMS = "ROOMS"
    DOORS = "DOORS"
    ADJACENCY = "ADJACENCY"
    CONNECTOR_POINTS = "CONNECTOR_POINTS"
    METHOD = "METHOD"
    N_ROOMS = "N_ROOMS"
    METHODS = ("merge", "paper")

    NAME = "building_rooms"
    DISPLAY_NAME = "Building rooms"
    HELP = (
        "<p>Rooms and doors of every floor of a building, and the building's room graph: "
        "door edges on each floor plus <b>vertical adjacency</b> edges between the rooms a "
        "connector joins (kind stairs / elevator / ramp, metres = walking-equivalent cost, "
        "step_free). Every output has a <code>floor</code> field (and level, elevation), so "
        "filter by floor in QGIS; <code>room_key</code> (\"F1:12\") is unique in the building.</p>"
    )

    def initOutputs(self):  # noqa: N802
        self.addParameter(QgsProcessingParameterEnum(
            self.METHOD, "Room method", options=["Merge (default)", "Paper (one room per kernel)"],
            defaultValue=0))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.ROOMS, "Rooms", QgsProcessing.TypeVectorPolygon))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.DOORS, "Doors", QgsProcessing.TypeVectorLine))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.ADJACENCY, "Adjacency (doors and connectors)", QgsProcessing.TypeVectorLine))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.CONNECTOR_POINTS, "Connectors (access points per floor)", QgsProcessing.TypeVectorPoint))
        self.addOutput(QgsProcessingOutputNumber(self.N_ROOMS, "Rooms in the building"))

    def runJob(self, building, parameters, context, progress):  # noqa: N802
        from indoortopo.building import building_rooms

        method = self.METHODS[self.parameterAsEnum(parameters, self.METHOD, context)]
        return building_rooms(building, method=method, progress=progress)

    def writeOutputs(self, building, result, parameters, context, feedback):  # noqa: N802
        crs = self.buildingCrs(building)
        outputs = {}
        for key, name, wkb in ((self.ROOMS, "rooms", QgsWkbTypes.MultiPolygon),
                               (self.DOORS, "doors", QgsWkbTypes.LineString),
                               (self.ADJACENCY, "adjacency", QgsWkbTypes.LineString),
                               (self.CONNECTOR_POINTS, "connectors", QgsWkbTypes.Point)):
            feedback.setProgressText(f"writing {name}")
            outputs[key], _ = self.writeSink(key, result.layers[name], wkb, crs, parameters, context,
                                             feedback, style=name)
        outputs[self.N_ROOMS] = int(len(result.layers["rooms"]))
        feedback.pushInfo(f"{len(result.layers['rooms'])} rooms on {len(building.floors)} floors, "
                          f"{len(result.vertical)} vertical edges")
        return outputs


class BuildingRouteAlgorithm(BuildingAlgorithm):
    START = "START"
    START_FLOOR = "START_FLOOR"
    GOAL = "GOAL"
    GOAL_FLOOR = "GOAL_FLOOR"
    WAYPOINTS = "WAYPOINTS"
    WAYPOINT_FLOOR_FIELD = "WAYPOINT_FLOOR_FIELD"
    WAYPOINT_ORDER_FIELD = "WAYPOINT_ORDER_FIELD"
    WEIGHTING = "WEIGHTING"
    STEP_FREE = "STEP_FREE"
    PREFER_ELEVATORS = "PREFER_ELEVATORS"
    ALTERNATIVES = "ALTERNATIVES"
    METHOD = "METHOD"
    MAX_STRETCH = "MAX_STRETCH"
    MAX_SHARING = "MAX_SHARING"
    MAX_COST_RATIO = "MAX_COST_RATIO"
    MAX_INSTRUCTIONS = "MAX_INSTRUCTIONS"
    ROUTE = "ROUTE"
    TEXT = "TEXT"
    LENGTH = "LENGTH"
    COST = "COST"
    COUNT = "COUNT"
    INSTRUCTIONS = "INSTRUCTIONS"
    GUIDANCE = "GUIDANCE"
    WEIGHTINGS = ("height", "plain")
    #: METHOD enum index -> toolkit name: the single-floor methods of *Alternative routes*
    #: (they also vary the floor legs), then "connectors" (vary only the connectors).
    METHODS = AlternativesAlgorithm.METHODS + ("connectors",)
    METHOD_NAMES = AlternativesAlgorithm.METHOD_NAMES + (
        "Connectors only (each floor leg the shortest)",)

    NAME = "building_route"
    DISPLAY_NAME = "Building route"
    HELP = (
        "<p>Shortest route from <i>Start</i> on <i>Start floor</i> to <i>Goal</i> on <i>Goal "
        "floor</i> (floor ids) through the building's stairs, elevators and ramps. "
        "<i>Step-free</i> uses only step-free connectors (elevators, ramps); <i>Prefer "
        "elevators</i> adds 100 walking-equivalent metres to every stairs or ramp use.</p>"
        "<p><b>Waypoints</b> (optional): a point layer (any CRS) visited in the order of the "
        "numeric <i>Waypoint order field</i> (default: the feature order), each on the floor "
        "in its <i>Waypoint floor field</i> (default <code>floor</code>). The route is the "
        "shortest routes between consecutive points joined; its cost is their sum.</p>"
        "<p><b>Alternative routes</b>: more than 1 gives up to that many really different "
        "routes, cheapest first: through other connectors, or on the same connectors with a "
        "floor leg that shares at most <i>Max sharing</i> of its length with the same leg of "
        "a route already chosen (another corridor, found with the single-floor method "
        "picked in <i>Alternatives method</i>, as in <i>Alternative routes</i>; <i>Connectors "
        "only</i> varies just the connectors). <i>Max stretch</i> limits a varied leg's length / its shortest "
        "length (0 = no limit), <i>Max cost ratio</i> drops routes dearer than that many "
        "times the shortest. Waypoints and the guidance text need a single route "
        "(Alternative routes = 1).</p>"
        "<p><b>Route</b>: one line per floor leg with floor, level, length, cost, from_conn / "
        "to_conn (connector at each end), via_kind, instruction (\"take the stairs S1 up to "
        "level 1\"), total_len and total_cost; with alternatives also <code>route</code> (the "
        "rank, 1 = shortest; style or filter by it), connectors (ridden, in order), alt_leg "
        "(the varied leg, 0 = none), cost_ratio and sharing (with the shortest). "
        "<b>Guidance text</b> (optional): numbered turn-by-turn instructions, each floor "
        "change a step of its own, with at most <i>Maximum instructions</i> walking steps "
        "(floor changes come on top), as <code>indoortopo building route --text</code>.</p>"
    )

    def initOutputs(self):  # noqa: N802
        number = QgsProcessingParameterNumber
        self.addParameter(QgsProcessingParameterPoint(self.START, "Start"))
        self.addParameter(QgsProcessingParameterString(self.START_FLOOR, "Start floor (id)"))
        self.addParameter(QgsProcessingParameterPoint(self.GOAL, "Goal"))
        self.addParameter(QgsProcessingParameterString(self.GOAL_FLOOR, "Goal floor (id)"))
        self.addParameter(QgsProcessingParameterFeatureSource(
            self.WAYPOINTS, "Waypoints (points, visited in order)",
            [QgsProcessing.TypeVectorPoint], optional=True))
        self.addParameter(QgsProcessingParameterField(
            self.WAYPOINT_FLOOR_FIELD, "Waypoint floor field", "floor",
            self.WAYPOINTS, QgsProcessingParameterField.Any, optional=True))
        self.addParameter(QgsProcessingParameterField(
            self.WAYPOINT_ORDER_FIELD, "Waypoint order field (default: as listed)", None,
            self.WAYPOINTS, QgsProcessingParameterField.Numeric, optional=True))
        self.addParameter(QgsProcessingParameterEnum(
            self.WEIGHTING, "Weighting", options=["Height: keep to the middle of rooms",
                                                   "Plain: geometrically shortest"], defaultValue=0))
        self.addParameter(QgsProcessingParameterBoolean(
            self.STEP_FREE, "Step-free (no stairs)", False))
        self.addParameter(QgsProcessingParameterBoolean(
            self.PREFER_ELEVATORS, "Prefer elevators", False))
        self.addParameter(number(
            self.ALTERNATIVES, "Alternative routes (1 = the shortest route only)", number.Integer,
            1, minValue=1))
        self.addParameter(QgsProcessingParameterEnum(
            self.METHOD, "Alternatives method (how floor legs vary)",
            options=list(self.METHOD_NAMES), defaultValue=0))
        self.addParameter(number(self.MAX_STRETCH, "Max stretch of a varied floor leg (0 = no limit)",
                                 number.Double, 1.25, minValue=0.0))
        self.addParameter(number(self.MAX_SHARING, "Max sharing of a floor leg with a kept route",
                                 number.Double, 0.8, minValue=0.0, maxValue=1.0))
        self.addParameter(number(self.MAX_COST_RATIO,
                                 "Max cost ratio (empty: no limit)",
                                 number.Double, None, optional=True, minValue=1.0))
        self.addParameter(number(
            self.MAX_INSTRUCTIONS, "Maximum instructions (walking steps)",
            number.Integer, 5, minValue=1))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.ROUTE, "Route (one line per floor leg)", QgsProcessing.TypeVectorLine))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.TEXT, "Guidance text (turn-by-turn instructions)", "Text files (*.txt)",
            optional=True, createByDefault=False))
        self.addOutput(QgsProcessingOutputNumber(self.LENGTH, "Route length (map units)"))
        self.addOutput(QgsProcessingOutputNumber(self.COST, "Route cost"))
        self.addOutput(QgsProcessingOutputNumber(self.COUNT, "Routes found"))
        self.addOutput(QgsProcessingOutputString(self.INSTRUCTIONS, "Instructions"))
        self.addOutput(QgsProcessingOutputString(self.GUIDANCE, "Guidance (numbered instructions)"))

    def _alternatives(self, parameters, context):
        return self.parameterAsInt(parameters, self.ALTERNATIVES, context)

    def _text_path(self, parameters, context):
        return (self.parameterAsFileOutput(parameters, self.TEXT, context)
                if self._optional(parameters, self.TEXT) is not None else "") or ""

    def checkInputs(self, parameters, context):  # noqa: N802
        from indoortopo import io

        k = self._alternatives(parameters, context)
        text = self._text_path(parameters, context)
        if k > 1:
            for key, given in ((self.WAYPOINTS, self._optional(parameters, self.WAYPOINTS)),
                               (self.TEXT, text)):
                if given:
                    raise QgsProcessingException(
                        f"{key} cannot be combined with ALTERNATIVES > 1 (ALTERNATIVES is {k}): "
                        f"{key} needs a single route; set ALTERNATIVES to 1, or clear {key} to get "
                        "alternative routes")
        if text:
            io.check_output_path(text, "text")

    def _node(self, parameters, key, floor_key, context, crs):
        if self._optional(parameters, key) is None:
            raise QgsProcessingException(f"{key} is missing; pick a point on the map")
        p = self.parameterAsPoint(parameters, key, context, crs)
        floor = self.parameterAsString(parameters, floor_key, context)
        return (p.x(), p.y(), floor)

    def _waypoints(self, parameters, context, crs):
        """The WAYPOINTS as [(x, y, floor), ...] in the building's CRS, in visiting order."""
        from .. import adapter

        if self._optional(parameters, self.WAYPOINTS) is None:
            return []
        source = self.parameterAsSource(parameters, self.WAYPOINTS, context)
        if source is None:
            raise QgsProcessingException(self.invalidSourceError(parameters, self.WAYPOINTS))
        if QgsWkbTypes.geometryType(source.wkbType()) != QgsWkbTypes.PointGeometry:
            raise QgsProcessingException(
                f"WAYPOINTS must be a point layer, but {source.sourceName()} is not")
        names = [f.name() for f in source.fields()]
        fields = {}
        for key, default in ((self.WAYPOINT_FLOOR_FIELD, "floor"), (self.WAYPOINT_ORDER_FIELD, None)):
            name = (self.parameterAsString(parameters, key, context)
                    if self._optional(parameters, key) is not None else "") or default
            if name is not None and name not in names:
                raise QgsProcessingException(
                    f"{key}: the waypoints layer {source.sourceName()} has no field {name!r}; its "
                    f"fields are {', '.join(names) or 'none'}"
                    + ("; give the field with each waypoint's floor id"
                       if key == self.WAYPOINT_FLOOR_FIELD else ""))
            fields[key] = name
        return adapter.waypoints_from_source(
            source, floor_field=fields[self.WAYPOINT_FLOOR_FIELD],
            order_field=fields[self.WAYPOINT_ORDER_FIELD], crs=crs,
            transform_context=context.transformContext(), what="WAYPOINTS")

    def runJob(self, building, parameters, context, progress):  # noqa: N802
        from indoortopo.building import building_alternatives, building_route

        crs = self.buildingCrs(building)
        start = self._node(parameters, self.START, self.START_FLOOR, context, crs)
        goal = self._node(parameters, self.GOAL, self.GOAL_FLOOR, context, crs)
        options = dict(
            weighting=self.WEIGHTINGS[self.parameterAsEnum(parameters, self.WEIGHTING, context)],
            step_free=self.parameterAsBoolean(parameters, self.STEP_FREE, context),
            prefer_elevators=self.parameterAsBoolean(parameters, self.PREFER_ELEVATORS, context))
        k = self._alternatives(parameters, context)
        if k > 1:
            stretch = self.parameterAsDouble(parameters, self.MAX_STRETCH, context)
            ratio = (self.parameterAsDouble(parameters, self.MAX_COST_RATIO, context)
                     if self._optional(parameters, self.MAX_COST_RATIO) is not None else None)
            return building_alternatives(
                building, start, goal, k=k,
                method=self.METHODS[self.parameterAsEnum(parameters, self.METHOD, context)],
                max_stretch=None if stretch == 0 else stretch,
                max_sharing=self.parameterAsDouble(parameters, self.MAX_SHARING, context),
                max_cost_ratio=ratio, progress=progress, **options)
        via = self._waypoints(parameters, context, crs)
        progress(0.1, f"routing through {len(via)} waypoint(s)" if via else "routing")
        route = building_route(building, start, goal, via=via, **options)
        progress(1.0, f"route of {route.length:.6g} map units, cost {route.cost:.6g}")
        return route

    def writeOutputs(self, building, result, parameters, context, feedback):  # noqa: N802
        from indoortopo import io
        from indoortopo.building import (BuildingAlternatives, building_alternatives_layer,
                                         guide_building, route_legs_layer)

        crs = self.buildingCrs(building)
        alts = result if isinstance(result, BuildingAlternatives) else None
        route = alts.shortest if alts is not None else result
        layer = (building_alternatives_layer(alts, building) if alts is not None
                 else route_legs_layer(route, building))
        outputs = {}
        feedback.setProgressText("writing the route" + ("s" if alts is not None else ""))
        outputs[self.ROUTE], _ = self.writeSink(self.ROUTE, layer, QgsWkbTypes.LineString, crs,
                                                parameters, context, feedback, style="building_route")
        outputs[self.LENGTH] = float(route.length)
        outputs[self.COST] = float(route.cost)
        outputs[self.COUNT] = alts.count if alts is not None else 1
        outputs[self.INSTRUCTIONS] = "\n".join(route.instructions)
        outputs[self.GUIDANCE] = ""
        if alts is not None:
            for a in alts.routes:
                how = "the " + " then ".join(a.connectors) if a.connectors else "no floor change"
                other = f", floor leg {a.leg + 1} varied" if a.leg >= 0 else ""
                feedback.pushInfo(f"#{a.rank} via {how}{other}: {a.route.length:.6g} map units, "
                                  f"cost {a.cost:.6g} (x{a.cost_ratio:.3f}), sharing {a.sharing:.2f}")
            feedback.pushInfo(f"{alts.count} of {alts.k} routes ({alts.method})")
            return outputs
        for line in route.instructions:
            feedback.pushInfo(line)
        path = self._text_path(parameters, context)
        if path:
            feedback.setProgressText("writing the guidance text")
            g = guide_building(
                route, max_instructions=self.parameterAsInt(parameters, self.MAX_INSTRUCTIONS, context))
            outputs[self.TEXT] = str(io.write_text(path, g.text))
            outputs[self.GUIDANCE] = g.text
            for line in g.text.splitlines():
                feedback.pushInfo(line)
        return outputs


class BuildingHotspotsAlgorithm(BuildingAlgorithm):
    METHOD = "METHOD"
    EVENTS = "EVENTS"
    FLOOR_FIELD = "FLOOR_FIELD"
    EVENT_WEIGHT = "EVENT_WEIGHT"
    FIELD = "FIELD"
    VERTICAL = "VERTICAL"
    WEIGHTS = "WEIGHTS"
    DISTANCE = "DISTANCE"
    K = "K"
    MIN_NEIGHBOURS = "MIN_NEIGHBOURS"
    PERMUTATIONS = "PERMUTATIONS"
    SEED = "SEED"
    ALPHA = "ALPHA"
    FDR = "FDR"
    P_VALUES = "P_VALUES"
    OUTPUT = "OUTPUT"
    REPORT = "REPORT"
    VERTICAL_PAIRS = "VERTICAL_PAIRS"
    HOT = "HOT_SPOTS"
    COLD = "COLD_SPOTS"
    METHODS = ("merge", "paper")
    WEIGHT_METHODS = ("doors", "walls", "knn")

    NAME = "building_hotspots"
    DISPLAY_NAME = "Building hotspots"
    HELP = (
        "<p>Room hot spots over all floors of a building: the rooms of every floor, then "
        "Getis-Ord Gi*, Local Moran's I (LISA) and Moran's I / Geary's C over the whole "
        "building. With <i>Vertical adjacency</i> (default), rooms joined by stairs, elevators "
        "or ramps are neighbours too, like rooms joined by a door; without it, neighbours are "
        "only on one floor.</p>"
        "<p><b>Values</b>: either <i>Events</i>, a point layer (any CRS, transformed to the "
        "floors' CRS) with a <i>Floor field</i> holding each event's floor id (default field "
        "<code>floor</code>), counted per room of that floor (each with <i>Event weight "
        "field</i> if set); or <i>Room field</i>, a numeric field of the rooms (area, perimeter, "
        "max_height, kernel_lvl, door_count). <b>Weights</b>: doors (and connectors), walls "
        "(rooms at most <i>Distance</i> apart) or knn (<i>K</i> nearest rooms); walls and knn "
        "stay on one floor. <b>p-values</b>: <i>normal</i> (default: gi_bin from the z-scores, "
        "FDR on those, as ArcGIS's Gi_Bin) or <i>permutation</i> (from <i>Permutations</i> with "
        "<i>Seed</i>; empty Permutations: 999, or with FDR as many as it needs). <i>FDR</i>: "
        "Benjamini-Hochberg correction; <i>Significance level</i>: LISA and the "
        "interpretation.</p>"
        "<p><b>Output</b>: the rooms of all floors with floor, level, room_key (\"F1:12\"), "
        "floor_room (id on the floor), room_id (building number), value, n_events, gi_z, gi_p, "
        "<b>gi_bin</b> (-3..+3, styled blue to red), lisa_cl ... <b>Report</b>: an HTML page "
        "with a section per floor (Gi* map, counts, hot and cold rooms) and one for the whole "
        "building (totals per floor, Moran's I, the weights and how many neighbour pairs are "
        "vertical).</p>"
    )

    def initOutputs(self):  # noqa: N802
        from .hotspots import GLOBAL_OUTPUTS

        self.addParameter(QgsProcessingParameterEnum(
            self.METHOD, "Room method", options=["Merge (default)", "Paper (one room per kernel)"],
            defaultValue=0))
        self.addParameter(QgsProcessingParameterFeatureSource(
            self.EVENTS, "Events (points, any CRS) to count per room",
            [QgsProcessing.TypeVectorPoint], optional=True))
        self.addParameter(QgsProcessingParameterField(
            self.FLOOR_FIELD, "Floor field of the events", "floor",
            self.EVENTS, QgsProcessingParameterField.Any, optional=True))
        self.addParameter(QgsProcessingParameterField(
            self.EVENT_WEIGHT, "Event weight field", None,
            self.EVENTS, QgsProcessingParameterField.Numeric, optional=True))
        self.addParameter(QgsProcessingParameterString(
            self.FIELD, "Room field to analyse instead (e.g. area)", optional=True))
        self.addParameter(QgsProcessingParameterBoolean(
            self.VERTICAL, "Vertical adjacency (rooms joined by connectors)", True))
        self.addParameter(QgsProcessingParameterEnum(
            self.WEIGHTS, "Weights (neighbouring rooms)", options=[
                "doors: rooms joined by a door or a connector",
                "walls: rooms at most Distance apart (one floor)",
                "knn: the K nearest rooms (one floor)"], defaultValue=0))
        self.addParameter(QgsProcessingParameterNumber(
            self.DISTANCE, "Distance for walls weights (map units)",
            QgsProcessingParameterNumber.Double, 0.5, minValue=0.0))
        self.addParameter(QgsProcessingParameterNumber(
            self.K, "K for knn weights", QgsProcessingParameterNumber.Integer, 4, minValue=1))
        self.addParameter(QgsProcessingParameterNumber(
            self.MIN_NEIGHBOURS, "Minimum neighbours per room (doors/walls)",
            QgsProcessingParameterNumber.Integer, 2, minValue=0, maxValue=1000))
        from .hotspots import add_significance_parameters
        add_significance_parameters(self)
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.OUTPUT, "Building room hotspots", QgsProcessing.TypeVectorPolygon))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.REPORT, "HTML report", "HTML files (*.html *.htm)", optional=True,
            createByDefault=True))
        for name, _, desc in GLOBAL_OUTPUTS:
            self.addOutput(QgsProcessingOutputNumber(name, desc))
        self.addOutput(QgsProcessingOutputNumber(self.VERTICAL_PAIRS,
                                                 "Neighbour pairs between floors"))
        self.addOutput(QgsProcessingOutputString(self.HOT, "Hot spot rooms (95 %+), room keys"))
        self.addOutput(QgsProcessingOutputString(self.COLD, "Cold spot rooms (95 %+), room keys"))

    def _events(self, parameters, context, feedback, crs):
        """The events as a GeoDataFrame in ``crs``, their floor field and weight field."""
        from .. import adapter

        source = self.parameterAsSource(parameters, self.EVENTS, context)
        if source is None:
            raise QgsProcessingException(self.invalidSourceError(parameters, self.EVENTS))
        if QgsWkbTypes.geometryType(source.wkbType()) != QgsWkbTypes.PointGeometry:
            raise QgsProcessingException(
                f"EVENTS must be a point layer, but {source.sourceName()} is not; use "
                "'Centroids' or 'Create points layer from table' first")
        names = [f.name() for f in source.fields()]
        floor_field = (self.parameterAsString(parameters, self.FLOOR_FIELD, context)
                       if self._optional(parameters, self.FLOOR_FIELD) is not None else "") or "floor"
        weight = (self.parameterAsString(parameters, self.EVENT_WEIGHT, context)
                  if self._optional(parameters, self.EVENT_WEIGHT) is not None else "") or None
        for key, name in ((self.FLOOR_FIELD, floor_field), (self.EVENT_WEIGHT, weight)):
            if name is not None and name not in names:
                raise QgsProcessingException(
                    f"{key}: the events layer {source.sourceName()} has no field {name!r}; its "
                    f"fields are {', '.join(names) or 'none'}"
                    + ("; give the field with each event's floor id" if key == self.FLOOR_FIELD
                       else ""))
        feedback.setProgressText("reading the events")
        events = adapter.vector_layer_to_gdf(source, crs=crs,
                                             transform_context=context.transformContext(),
                                             feedback=feedback, what="EVENTS")
        return events, floor_field, weight, source.sourceName()

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802
        from .hotspots import StatsAlgorithm, _stats_module, significance_options

        stats = _stats_module()
        import indoortopo
        from indoortopo.stats import report
        from indoortopo.building import building_rooms
        from indoortopo.stats import building_hotspots, floor_summary

        from .. import adapter

        feedback.pushInfo(f"indoortopo {indoortopo.__version__} from "
                          f"{os.path.dirname(indoortopo.__file__)}")
        report_path = self.parameterAsFileOutput(parameters, self.REPORT, context) or None
        if report_path:
            with adapter.toolkit_errors(self):
                report.check_report_path(report_path)
        field = (self.parameterAsString(parameters, self.FIELD, context).strip()
                 if self._optional(parameters, self.FIELD) is not None else "") or None
        has_events = self._optional(parameters, self.EVENTS) is not None
        if has_events == (field is not None):
            raise QgsProcessingException(
                "give exactly one of EVENTS (a point layer with a floor field, counted per room) "
                "and FIELD (a numeric field of the rooms, e.g. area)"
                + (", not both" if has_events else ""))
        b = self.readBuilding(parameters, context, feedback)
        feedback.pushInfo(repr(b))
        self.reportProblems(b, feedback)
        crs = self.buildingCrs(b)
        events, floor_field, weight = None, "floor", None
        provenance = {"building": b.name}
        if self._optional(parameters, self.BUILDING) is not None:
            provenance["building_file"] = self.parameterAsFile(parameters, self.BUILDING, context)
        if has_events:
            events, floor_field, weight, name = self._events(parameters, context, feedback, crs)
            provenance["events_layer"] = name
        method = self.WEIGHT_METHODS[self.parameterAsEnum(parameters, self.WEIGHTS, context)]
        spec = {"doors": "doors",
                "walls": f"walls:{self.parameterAsDouble(parameters, self.DISTANCE, context)!r}",
                "knn": f"knn:{self.parameterAsInt(parameters, self.K, context)}"}[method]
        with adapter.toolkit_errors(self):
            brooms = building_rooms(
                b, method=self.METHODS[self.parameterAsEnum(parameters, self.METHOD, context)],
                progress=adapter.progress_callback(feedback, 0.0, 50.0))
        if feedback.isCanceled():
            raise QgsProcessingException("Cancelled by the user")
        with adapter.toolkit_errors(self), warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = building_hotspots(
                brooms, events, field=field, floor_field=floor_field,
                vertical=self.parameterAsBoolean(parameters, self.VERTICAL, context),
                weights=spec, weight=weight, provenance=provenance,
                min_neighbours=self.parameterAsInt(parameters, self.MIN_NEIGHBOURS, context),
                **significance_options(self, parameters, context),
                progress=adapter.progress_callback(feedback, 50.0, 85.0))
        StatsAlgorithm.forwardWarnings(caught, feedback, stats)
        if feedback.isCanceled():
            raise QgsProcessingException("Cancelled by the user")

        outputs = {}
        feedback.setProgressText("writing the building room hotspots")
        outputs[self.OUTPUT], _ = self.writeSink(
            self.OUTPUT, result.layer, QgsWkbTypes.MultiPolygon, crs, parameters, context,
            feedback, style="hotspots")
        feedback.setProgress(90.0)
        if report_path:
            feedback.setProgressText("writing the HTML report")
            with adapter.toolkit_errors(self):
                outputs[self.REPORT] = str(report.write_building_report(result, report_path,
                                                                        brooms=brooms))
        outputs.update(StatsAlgorithm.globalOutputs(result.global_stats))
        with adapter.toolkit_errors(self):
            pairs = report.neighbour_pairs(result)
        outputs[self.VERTICAL_PAIRS] = int(pairs["vertical"].sum())
        key = dict(zip(result.layer["room_id"].tolist(), result.layer["room_key"].tolist()))
        outputs[self.HOT] = ", ".join(key[int(i)] for i in result.gi.hot())
        outputs[self.COLD] = ", ".join(key[int(i)] for i in result.gi.cold())
        for line in result.summary():
            feedback.pushInfo(line)
        for line in floor_summary(result).to_string(index=False).splitlines():
            feedback.pushInfo(line)
        feedback.setProgress(100.0)
        return outputs
