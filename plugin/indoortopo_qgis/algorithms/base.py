"""Shared base of the algorithms: the floorplan input parameters and the run skeleton."""

import os

from qgis.core import (
    QgsProcessingAlgorithm,
    QgsProcessingException,
    QgsProcessingParameterBand,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterCrs,
    QgsProcessingParameterNumber,
    QgsProcessingParameterRasterLayer,
)
from qgis.PyQt.QtGui import QIcon

from .. import deps

__all__ = ["IndoorTopoBase", "IndoorTopoAlgorithm", "FLOORPLAN_HELP"]

FLOORPLAN_HELP = (
    "<p><b>Floorplan</b>: a black/white raster, white (bright) = walkable. Grey, RGB(A) and "
    "palette rasters are converted to grey; pixels with grey &ge; <i>Free threshold</i> "
    "(default 250 for 8-bit, 64250 for 16-bit; 0/1 masks: 1 is free) are walkable. "
    "<i>Invert</i> swaps walkable and blocked (dark floor on light walls). <i>Band</i> picks "
    "one band of a multi-band raster. <i>Pixel size</i> gives map units per pixel for a "
    "raster without georeferencing (a scanned plan). <i>CRS</i> gives a raster without a CRS "
    "(a PNG with a world file but no .prj) its projected CRS; without it such outputs are in a "
    "local frame.</p>"
)


class IndoorTopoBase(QgsProcessingAlgorithm):
    """Metadata shared by every algorithm of the provider (name, group, icon, help)."""

    NAME = ""
    DISPLAY_NAME = ""
    HELP = ""
    #: Toolkit arguments whose parameter is not named like them in capitals: {argument: parameter
    #: name}.  Toolkit errors name arguments (``free_threshold=``); adapter.toolkit_errors(self)
    #: shows them as the label of this parameter (see adapter.parameter_spelling).
    ARGUMENT_PARAMETERS = {}

    def name(self):
        return self.NAME

    def displayName(self):  # noqa: N802
        return self.DISPLAY_NAME

    def group(self):
        return "Floorplan analysis"

    def groupId(self):  # noqa: N802
        return "floorplan"

    def shortHelpString(self):  # noqa: N802
        return self.HELP

    def icon(self):
        from ..provider import ICON_PATH

        return QIcon(ICON_PATH)

    def createInstance(self):  # noqa: N802
        return type(self)()

    def initOutputs(self):  # noqa: N802
        """Add the algorithm's own parameters and outputs (after the shared ones)."""
        raise NotImplementedError

    def checkParameterValues(self, parameters, context):  # noqa: N802
        """QGIS's checks, then: no output may be an input, nor two outputs one file."""
        ok, message = super().checkParameterValues(parameters, context)
        if not ok:
            return ok, message
        from .. import adapter

        return adapter.check_outputs(self, parameters, context)

    def postProcessAlgorithm(self, context, feedback):  # noqa: N802
        """Outputs loaded without a style of their own are still placed by rank in the layer tree."""
        from .. import layer_order

        layer_order.attach_all(context)
        return {}

    @staticmethod
    def _optional(parameters, key):
        """The parameter's value, or None when it is missing or left empty ("" or [])."""
        value = parameters.get(key)
        return None if value is None or value == "" or value == [] else value

    def writeSink(self, key, gdf, wkb_type, crs, parameters, context, feedback, style=None):  # noqa: N802
        """Create the feature sink ``key`` and fill it with ``gdf``; returns (dest_id, count)."""
        from .. import adapter
        from .. import styles

        fields = adapter.fields_from_frame(gdf)
        sink, dest_id = self.parameterAsSink(parameters, key, context, fields, wkb_type, crs)
        if sink is None:
            raise QgsProcessingException(self.invalidSinkError(parameters, key))
        count = adapter.write_frame(gdf, sink, wkb_type, feedback)
        del sink  # flush and close the file before QGIS loads it
        if style is not None:
            styles.attach(context, dest_id, style)
        return dest_id, count


class IndoorTopoAlgorithm(IndoorTopoBase):
    """Base of the floorplan algorithms: INPUT, BAND, FREE_THRESHOLD, INVERT, PIXEL_SIZE.

    Subclasses set ``NAME``, ``DISPLAY_NAME``, ``HELP`` and implement
    :meth:`initOutputs`, :meth:`runJob` (the ONE toolkit job call) and
    :meth:`writeOutputs`; :meth:`processAlgorithm` checks the dependencies,
    reads the plan, runs the job with progress/cancel and writes the outputs.
    """

    INPUT = "INPUT"
    BAND = "BAND"
    FREE_THRESHOLD = "FREE_THRESHOLD"
    INVERT = "INVERT"
    PIXEL_SIZE = "PIXEL_SIZE"
    CRS = "CRS"

    #: Share of the progress bar the toolkit job gets; writing outputs gets the rest.
    JOB_SHARE = 85.0

    def shortHelpString(self):  # noqa: N802
        return self.HELP + FLOORPLAN_HELP

    # ------------------------------------------------------------ parameters

    def initAlgorithm(self, config=None):  # noqa: N802
        self.addParameter(QgsProcessingParameterRasterLayer(self.INPUT, "Floorplan raster"))
        self.addParameter(QgsProcessingParameterBand(
            self.BAND, "Band (default: automatic)", None, self.INPUT,
            optional=True))
        self.addParameter(QgsProcessingParameterNumber(
            self.FREE_THRESHOLD, "Free threshold (grey >= it is walkable)",
            QgsProcessingParameterNumber.Double, None, optional=True))
        self.addParameter(QgsProcessingParameterBoolean(
            self.INVERT, "Invert (dark = walkable)", False))
        self.addParameter(QgsProcessingParameterNumber(
            self.PIXEL_SIZE, "Pixel size in map units (no georeference)",
            QgsProcessingParameterNumber.Double, None, optional=True, minValue=1e-12))
        self.addParameter(QgsProcessingParameterCrs(
            self.CRS, "CRS of a plan without one",
            optional=True))
        self.initOutputs()

    def readPlan(self, parameters, context, feedback):  # noqa: N802
        """Parse the floorplan parameters and read the layer as a Floorplan."""
        from .. import adapter

        layer = self.parameterAsRasterLayer(parameters, self.INPUT, context)
        if layer is None:
            raise QgsProcessingException(self.invalidRasterError(parameters, self.INPUT))
        band = None
        if self._optional(parameters, self.BAND) is not None:
            band = self.parameterAsInt(parameters, self.BAND, context)
            if band < 1:
                band = None
        threshold = None
        if self._optional(parameters, self.FREE_THRESHOLD) is not None:
            threshold = self.parameterAsDouble(parameters, self.FREE_THRESHOLD, context)
        pixel_size = None
        if self._optional(parameters, self.PIXEL_SIZE) is not None:
            pixel_size = self.parameterAsDouble(parameters, self.PIXEL_SIZE, context)
        invert = self.parameterAsBoolean(parameters, self.INVERT, context)
        with adapter.toolkit_errors(self):
            plan = adapter.floorplan_from_layer(layer, band=band, free_threshold=threshold,
                                                invert=invert, pixel_size=pixel_size)
            if self._optional(parameters, self.CRS) is not None:
                plan = adapter.assign_crs(plan, self.parameterAsCrs(parameters, self.CRS, context))
        feedback.pushInfo(f"Floorplan: {plan!r}")
        self._input_layer = layer
        return plan

    def outputCrs(self, plan):  # noqa: N802
        """CRS of the vector outputs: the input layer's (or the plan's)."""
        from .. import adapter

        return adapter.qgis_crs(plan, getattr(self, "_input_layer", None))

    # ------------------------------------------------------------ running

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802
        deps.require()
        import indoortopo

        from .. import adapter

        feedback.pushInfo(f"indoortopo {indoortopo.__version__} from "
                          f"{os.path.dirname(indoortopo.__file__)}")
        plan = self.readPlan(parameters, context, feedback)
        progress = adapter.progress_callback(feedback, 0.0, self.JOB_SHARE)
        with adapter.toolkit_errors(self):
            result = self.runJob(plan, parameters, context, progress)
        if feedback.isCanceled():
            raise QgsProcessingException("Cancelled by the user")
        with adapter.toolkit_errors(self):
            outputs = self.writeOutputs(result, parameters, context, feedback)
        feedback.setProgress(100.0)
        return outputs

    def runJob(self, plan, parameters, context, progress):  # noqa: N802
        raise NotImplementedError

    def writeOutputs(self, result, parameters, context, feedback):  # noqa: N802
        raise NotImplementedError

class RouteInputs(IndoorTopoAlgorithm):
    """Base of the routing algorithms: START and GOAL points and the WEIGHTING choice."""

    START = "START"
    GOAL = "GOAL"
    WEIGHTING = "WEIGHTING"
    ROOMS = "ROOMS"
    LABELS = "LABELS"

    #: WEIGHTING enum index -> indoortopo.routing weighting
    WEIGHTINGS = ("height", "plain")
    WEIGHTING_NAMES = (
        "Height: keep to the middle of rooms and doors",
        "Plain: geometrically shortest (8 directions)",
    )

    def addRouteInputs(self):  # noqa: N802
        """Add the START and GOAL point parameters (any CRS) and WEIGHTING."""
        from qgis.core import QgsProcessingParameterEnum, QgsProcessingParameterPoint

        self.addParameter(QgsProcessingParameterPoint(self.START, "Start"))
        self.addParameter(QgsProcessingParameterPoint(self.GOAL, "Goal"))
        self.addParameter(QgsProcessingParameterEnum(
            self.WEIGHTING, "Weighting", options=list(self.WEIGHTING_NAMES), defaultValue=0))
        self.addRoomInputs()

    def addRoomInputs(self):  # noqa: N802
        """Add the optional ROOMS layer and LABELS raster of an earlier rooms run."""
        from qgis.core import QgsProcessing, QgsProcessingParameterFeatureSource

        self.addParameter(QgsProcessingParameterFeatureSource(
            self.ROOMS, "Rooms layer of an earlier rooms run",
            [QgsProcessing.TypeVectorPolygon], optional=True))
        self.addParameter(QgsProcessingParameterRasterLayer(
            self.LABELS, "Room labels of an earlier rooms run",
            optional=True))

    def roomInputs(self, parameters, context, plan, feedback=None):  # noqa: N802
        """The ``rooms`` argument of the routing jobs: None, or the given layer / raster (named)."""
        from indoortopo.routing.room_input import Named

        from .. import adapter

        has_rooms = self._optional(parameters, self.ROOMS) is not None
        has_labels = self._optional(parameters, self.LABELS) is not None
        if has_rooms and has_labels:
            raise QgsProcessingException(
                "give the Rooms layer or the Room labels, not both (two forms of one result)")
        if has_rooms:
            source = self.parameterAsSource(parameters, self.ROOMS, context)
            if source is None:
                raise QgsProcessingException(self.invalidSourceError(parameters, self.ROOMS))
            gdf = adapter.vector_layer_to_gdf(source, crs=self.outputCrs(plan),
                                              transform_context=context.transformContext(),
                                              feedback=feedback, what="Rooms layer")
            return Named(gdf, "the Rooms layer")
        if has_labels:
            layer = self.parameterAsRasterLayer(parameters, self.LABELS, context)
            path = adapter._file_path(layer) if layer is not None else None
            if path is None:
                raise QgsProcessingException(
                    "the Room labels must be a raster file (the --labels GeoTIFF of a rooms run)")
            return Named(path, "the Room labels")
        return None

    def routeInputs(self, parameters, context, plan):  # noqa: N802
        """(start, goal, weighting): the points transformed to the plan's CRS."""
        crs = self.outputCrs(plan)
        points = []
        for key in (self.START, self.GOAL):
            if self._optional(parameters, key) is None:
                raise QgsProcessingException(f"{key} is missing; pick a point on the map")
            p = self.parameterAsPoint(parameters, key, context, crs)
            points.append((p.x(), p.y()))
        weighting = self.WEIGHTINGS[self.parameterAsEnum(parameters, self.WEIGHTING, context)]
        return points[0], points[1], weighting
