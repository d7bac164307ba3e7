"""Threshold components of one pyramid layer."""

from qgis.core import (
    QgsProcessing,
    QgsProcessingOutputNumber,
    QgsProcessingParameterFeatureSink,
    QgsProcessingParameterNumber,
    QgsWkbTypes,
)

from .base import IndoorTopoAlgorithm

__all__ = ["ComponentsAlgorithm"]


class ComponentsAlgorithm(IndoorTopoAlgorithm):
    TAU = "TAU"
    OUTPUT = "OUTPUT"
    COUNT = "COUNT"

    NAME = "components"
    DISPLAY_NAME = "Threshold components"
    HELP = (
        "<p>The 8-connected components of pyramid layer <i>tau</i>: the walkable pixels at "
        "chessboard distance &gt; tau pixels from every wall. tau = 0 gives the connected parts "
        "of the walkable space; larger tau cut the plan at its narrow passages (doors).</p>"
        "<p><b>Components</b>: polygons with comp_id, tau, area (map units).</p>"
    )

    def initOutputs(self):  # noqa: N802
        self.addParameter(QgsProcessingParameterNumber(
            self.TAU, "Layer tau (pixels)", QgsProcessingParameterNumber.Integer, 1, minValue=0))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.OUTPUT, "Components", QgsProcessing.TypeVectorPolygon))
        self.addOutput(QgsProcessingOutputNumber(self.COUNT, "Number of components"))

    def runJob(self, plan, parameters, context, progress):  # noqa: N802
        from indoortopo.topology.jobs import pyramid_job

        tau = self.parameterAsInt(parameters, self.TAU, context)
        result = pyramid_job(plan, tau=tau, progress=progress)
        result.component_layer  # noqa: B018 - vectorise inside the job
        return result

    def writeOutputs(self, result, parameters, context, feedback):  # noqa: N802
        dest, count = self.writeSink(self.OUTPUT, result.component_layer, QgsWkbTypes.MultiPolygon,
                                     self.outputCrs(result.plan), parameters, context, feedback,
                                     style="components")
        return {self.OUTPUT: dest, self.COUNT: count}
