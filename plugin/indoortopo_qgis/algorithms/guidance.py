"""Route guidance: at most N turn-by-turn instructions for a route, with a schematic map."""

from qgis.core import (
    QgsProcessing,
    QgsProcessingOutputNumber,
    QgsProcessingOutputString,
    QgsProcessingParameterFeatureSink,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterNumber,
    QgsWkbTypes,
)

from .base import RouteInputs

__all__ = ["GuidanceAlgorithm"]


class GuidanceAlgorithm(RouteInputs):
    MAX_INSTRUCTIONS = "MAX_INSTRUCTIONS"
    FACING = "FACING"
    STEPS = "STEPS"
    MAP = "MAP"
    TEXT = "TEXT"
    COUNT = "COUNT"
    LENGTH = "LENGTH"

    NAME = "guidance"
    DISPLAY_NAME = "Route guidance"
    HELP = (
        "<p>Finds the route from <i>Start</i> to <i>Goal</i> (points in any CRS) and describes "
        "it in at most <i>Maximum instructions</i> plain-English steps, whatever its length: "
        "leave the room, go through the door, follow the corridor, cross the hall, turn "
        "left/right, arrive. The contraction pyramid chooses the level of detail: narrow doors "
        "split the route first, then wide openings and turns; with 1 the answer is a single "
        "'go to' step. Turn directions come from the route's heading over a window of twice "
        "the local clearance, so the pixel staircase is ignored. <i>Facing at the start</i> "
        "(a compass bearing in degrees) makes the first step start from the person's view: "
        "'leave the room through the door on your left'.</p>"
        "<p><b>Instruction segments</b>: one line per step, in order, with step, kind, "
        "direction, length (metres when the plan's units are known), unit, doors, turns and "
        "the sentence (text). <b>Schematic map</b>: a PNG or SVG of the plan with the rooms the "
        "route crosses in colour, the rest faded, the route and the numbered steps. "
        "<b>Instructions</b>: the numbered text.</p>"
    )

    def initOutputs(self):  # noqa: N802
        self.addRouteInputs()
        self.addParameter(QgsProcessingParameterNumber(
            self.MAX_INSTRUCTIONS, "Maximum instructions", QgsProcessingParameterNumber.Integer,
            5, minValue=1))
        self.addParameter(QgsProcessingParameterNumber(
            self.FACING, "Facing at the start (bearing, 0 = north)",
            QgsProcessingParameterNumber.Double, None, optional=True, minValue=-360.0,
            maxValue=360.0))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.STEPS, "Instruction segments", QgsProcessing.TypeVectorLine))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.MAP, "Schematic map", "PNG (*.png);;SVG (*.svg)", optional=True,
            createByDefault=False))
        self.addOutput(QgsProcessingOutputString(self.TEXT, "Instructions"))
        self.addOutput(QgsProcessingOutputNumber(self.COUNT, "Number of instructions"))
        self.addOutput(QgsProcessingOutputNumber(self.LENGTH, "Route length (map units)"))

    def runJob(self, plan, parameters, context, progress):  # noqa: N802
        from indoortopo.routing.guidance import guidance_job

        start, goal, weighting = self.routeInputs(parameters, context, plan)
        n = self.parameterAsInt(parameters, self.MAX_INSTRUCTIONS, context)
        facing = None
        if parameters.get(self.FACING) not in (None, ""):
            facing = self.parameterAsDouble(parameters, self.FACING, context)
        return guidance_job(plan, start, goal, max_instructions=n, weighting=weighting,
                            rooms=self.roomInputs(parameters, context, plan), facing=facing,
                            progress=progress)

    def writeOutputs(self, result, parameters, context, feedback):  # noqa: N802
        from indoortopo.routing.guidance import write_map

        from .. import adapter

        crs = self.outputCrs(result.plan)
        outputs = {}
        feedback.setProgressText("writing instruction segments")
        outputs[self.STEPS], _ = self.writeSink(self.STEPS, result.layers["steps"],
                                                QgsWkbTypes.LineString, crs, parameters,
                                                context, feedback, style="steps")
        path = self.parameterAsFileOutput(parameters, self.MAP, context)
        if path:
            feedback.setProgressText("drawing the schematic map")
            with adapter.toolkit_errors(self):
                write_map(path, result.router, result.route, result.guidance)
            outputs[self.MAP] = path
        g = result.guidance
        outputs[self.TEXT] = g.text
        outputs[self.COUNT] = g.count
        outputs[self.LENGTH] = float(result.route.length)
        for line in g.text.splitlines():
            feedback.pushInfo(line)
        return outputs
