"""Global autocorrelation of a room value: Moran's I and Geary's C."""

import warnings

from qgis.core import (
    QgsProcessing,
    QgsProcessingException,
    QgsProcessingOutputNumber,
    QgsProcessingOutputString,
    QgsProcessingParameterFeatureSink,
    QgsWkbTypes,
)

from .hotspots import _VALUES_HELP, GLOBAL_OUTPUTS, StatsAlgorithm, _stats_module

__all__ = ["AutocorrelationAlgorithm"]


class AutocorrelationAlgorithm(StatsAlgorithm):
    OUTPUT = "OUTPUT"
    INTERPRETATION = "INTERPRETATION"

    NAME = "autocorrelation"
    DISPLAY_NAME = "Global autocorrelation (Moran's I, Geary's C)"
    HELP = (
        "<p>Tells whether a room value is clustered over the floor (busy rooms next to busy "
        "rooms: Moran's I above its expectation -1/(n-1), Geary's C below 1), dispersed like a "
        "checkerboard, or random, with analytical (normal) and permutation p-values.</p>"
        + _VALUES_HELP
        + "<p><b>Output</b>: a table with one row per statistic (statistic, value, expected, z, "
        "p_norm, p_sim, p, p_values, n, permutations, seed, weights; p is the two-sided p-value "
        "the interpretation quotes); the values are also returned as "
        "results (MORAN_I, MORAN_Z, MORAN_P, GEARY_C, ...) and explained in the log. "
        "<i>Permutations</i> 0 gives the analytical p-values only.</p>"
    )
    MIN_PERMUTATIONS = 0

    def initOutputs(self):  # noqa: N802
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.OUTPUT, "Global statistics", QgsProcessing.TypeVector))
        for name, _, desc in GLOBAL_OUTPUTS:
            self.addOutput(QgsProcessingOutputNumber(name, desc))
        self.addOutput(QgsProcessingOutputString(self.INTERPRETATION, "Interpretation"))

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802
        import geopandas as gpd

        stats = _stats_module()
        from .. import adapter

        inputs = self.readInputs(stats, parameters, context, feedback)
        feedback.setProgress(10.0)
        weights = {"method": inputs["method"]}
        if inputs["method"] == "walls":
            weights["distance"] = inputs["distance"]
        elif inputs["method"] == "knn":
            weights["k"] = inputs["k"]
        layers = inputs["layers"]
        with adapter.toolkit_errors(self), warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            feedback.setProgressText("values per room")
            values = stats.room_values(layers, inputs["events"], field=inputs["field"],
                                       weight=inputs["weight"], per_area=inputs["per_area"],
                                       id_field=inputs["id_field"])
            feedback.setProgressText(f"{inputs['method']} weights")
            w = stats.room_weights(layers, transform=inputs["transform"],
                                   id_field=inputs["id_field"],
                                   min_neighbours=inputs["min_neighbours"], **weights)
            if feedback.isCanceled():
                raise QgsProcessingException("Cancelled by the user")
            feedback.setProgress(30.0)
            permutations = inputs["permutations"]
            if permutations is None:
                permutations = stats.DEFAULT_PERMUTATIONS
            feedback.setProgressText(f"Moran's I and Geary's C ({permutations} permutations)")
            g = stats.global_autocorrelation(values, w, permutations=permutations,
                                             seed=inputs["seed"], alpha=inputs["alpha"],
                                             p_values=inputs["p_values"])
        self.forwardWarnings(caught, feedback, stats)
        for note in values.notes:
            feedback.pushInfo(f"Note: {note}")
        if feedback.isCanceled():
            raise QgsProcessingException("Cancelled by the user")
        feedback.setProgress(90.0)
        table = g.table()
        frame = gpd.GeoDataFrame(table, geometry=gpd.GeoSeries([None] * len(table)))
        rooms_src = self.parameterAsSource(parameters, self.ROOMS, context)
        outputs = {}
        outputs[self.OUTPUT], _ = self.writeSink(
            self.OUTPUT, frame, QgsWkbTypes.NoGeometry, rooms_src.sourceCrs(), parameters,
            context, feedback)
        outputs.update(self.globalOutputs(g))
        lines = g.interpretation()
        outputs[self.INTERPRETATION] = " ".join(lines)
        feedback.pushInfo(f"{values.n} rooms, values: {values.label}")
        for line in lines:
            feedback.pushInfo(line)
        feedback.setProgress(100.0)
        return outputs
