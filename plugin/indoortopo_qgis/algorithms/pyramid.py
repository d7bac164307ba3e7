"""Contraction pyramid: height and degree rasters."""

from qgis.core import (
    QgsProcessingOutputNumber,
    QgsProcessingParameterRasterDestination,
)

from .base import IndoorTopoAlgorithm

__all__ = ["PyramidAlgorithm"]


class PyramidAlgorithm(IndoorTopoAlgorithm):
    HEIGHT = "HEIGHT"
    DEGREE = "DEGREE"
    LEVELS = "LEVELS"

    NAME = "pyramid"
    DISPLAY_NAME = "Contraction pyramid"
    HELP = (
        "<p>The contraction pyramid of a floorplan. <b>Height</b> (Int32 GeoTIFF): the number of "
        "layers each walkable pixel survives, i.e. its chessboard distance in pixels to the "
        "nearest blocked pixel (the raster edge counts as blocked); 0 on walls. "
        "<b>Degree</b> (Byte GeoTIFF, optional): walkable 8-neighbours of each walkable pixel.</p>"
    )

    def initOutputs(self):  # noqa: N802
        self.addParameter(QgsProcessingParameterRasterDestination(self.HEIGHT, "Height"))
        self.addParameter(QgsProcessingParameterRasterDestination(
            self.DEGREE, "Degree", optional=True, createByDefault=True))
        self.addOutput(QgsProcessingOutputNumber(self.LEVELS, "Number of layers"))

    def runJob(self, plan, parameters, context, progress):  # noqa: N802
        from indoortopo.topology.jobs import pyramid_job

        return pyramid_job(plan, progress=progress)

    def writeOutputs(self, result, parameters, context, feedback):  # noqa: N802
        from .. import adapter

        outputs = {}
        height = self.parameterAsOutputLayer(parameters, self.HEIGHT, context)
        adapter.write_raster(height, result.pyramid.height, result.plan)
        outputs[self.HEIGHT] = height
        degree = self.parameterAsOutputLayer(parameters, self.DEGREE, context)
        if degree:
            feedback.setProgressText("computing degrees")
            adapter.write_raster(degree, result.pyramid.degree, result.plan)
            outputs[self.DEGREE] = degree
        outputs[self.LEVELS] = int(result.pyramid.levels)
        return outputs
