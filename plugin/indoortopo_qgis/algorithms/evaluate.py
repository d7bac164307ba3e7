"""Evaluate segmentation: score a room label raster against a ground truth."""

import importlib
import os

from qgis.core import (
    QgsFeature,
    QgsFeatureSink,
    QgsField,
    QgsFields,
    QgsProcessing,
    QgsProcessingException,
    QgsProcessingOutputNumber,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFeatureSink,
    QgsProcessingParameterNumber,
    QgsProcessingParameterRasterLayer,
    QgsWkbTypes,
)
from qgis.PyQt.QtCore import QVariant

from .. import deps
from .base import IndoorTopoBase

__all__ = ["EvaluateAlgorithm", "SCORES"]

#: (key, QVariant type) of the scalar scores, as SegmentationScores.as_dict() gives them.
SCORES = (
    ("recall", QVariant.Double), ("precision", QVariant.Double),
    ("recall_pixel", QVariant.Double), ("precision_pixel", QVariant.Double),
    ("mean_iou", QVariant.Double), ("f1", QVariant.Double),
    ("n_rooms", QVariant.Int), ("n_segments", QVariant.Int), ("n_matched", QVariant.Int),
    ("over_segmented", QVariant.Int), ("under_segmented", QVariant.Int),
)


def _layer_file(layer, what):
    path = layer.source().split("|")[0] if layer.providerType() == "gdal" else ""
    if not path or not os.path.isfile(path):
        raise QgsProcessingException(
            f"{what} ({layer.name()}) must be a raster file (GeoTIFF, PNG, ...); save it first"
        )
    return path


class EvaluateAlgorithm(IndoorTopoBase):
    PREDICTED = "PREDICTED"
    GROUND_TRUTH = "GROUND_TRUTH"
    GT_FORMAT = "GT_FORMAT"
    MIN_SIZE = "MIN_SIZE"
    OUTPUT = "OUTPUT"

    #: GT_FORMAT enum index -> indoortopo.evaluate.read_truth(fmt=...)
    FORMATS = ("lines", "labels", "colour")
    FORMAT_NAMES = (
        "Lines: white rooms, dark borders (IPA data set)",
        "Labels: one-band integer raster, 0 = not a room",
        "Colours: one colour per room (RGB(A), palette)",
    )

    NAME = "evaluate"
    DISPLAY_NAME = "Evaluate segmentation"
    HELP = (
        "<p>Scores a room segmentation (a label raster, e.g. the <i>Room labels raster</i> of "
        "<i>Rooms and doors</i>) against a ground truth of the same size, as in Bormann et al. "
        "(2016): recall, precision (plain and pixel-weighted), mean IoU and F1 of a one-to-one "
        "matching, over- and under-segmented rooms. Regions of at most <i>Minimum size</i> "
        "pixels are ignored.</p><p>Output: a table with one row of scores; the scores are also "
        "algorithm results.</p>"
    )

    def initAlgorithm(self, config=None):  # noqa: N802
        self.addParameter(QgsProcessingParameterRasterLayer(
            self.PREDICTED, "Predicted room labels (integer raster, 0 = none)"))
        self.addParameter(QgsProcessingParameterRasterLayer(self.GROUND_TRUTH, "Ground truth"))
        self.addParameter(QgsProcessingParameterEnum(
            self.GT_FORMAT, "Ground-truth format", options=list(self.FORMAT_NAMES),
            defaultValue=0))
        self.addParameter(QgsProcessingParameterNumber(
            self.MIN_SIZE, "Minimum size (pixels)", QgsProcessingParameterNumber.Integer, 100,
            minValue=0))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.OUTPUT, "Scores", QgsProcessing.TypeVector))
        for key, _ in SCORES:
            self.addOutput(QgsProcessingOutputNumber(key.upper(), key))

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802
        deps.require()
        from .. import adapter

        try:
            ev = importlib.import_module("indoortopo.evaluate")
        except ModuleNotFoundError:
            raise QgsProcessingException(
                "this indoortopo toolkit has no indoortopo.evaluate module; update the plugin"
            ) from None
        pred_layer = self.parameterAsRasterLayer(parameters, self.PREDICTED, context)
        gt_layer = self.parameterAsRasterLayer(parameters, self.GROUND_TRUTH, context)
        if pred_layer is None:
            raise QgsProcessingException(self.invalidRasterError(parameters, self.PREDICTED))
        if gt_layer is None:
            raise QgsProcessingException(self.invalidRasterError(parameters, self.GROUND_TRUTH))
        fmt = self.FORMATS[self.parameterAsEnum(parameters, self.GT_FORMAT, context)]
        min_size = self.parameterAsInt(parameters, self.MIN_SIZE, context)
        with adapter.toolkit_errors(self):
            predicted = ev.read_truth(_layer_file(pred_layer, "PREDICTED"), fmt="labels")
            feedback.setProgress(20)
            truth = ev.read_truth(_layer_file(gt_layer, "GROUND_TRUTH"), fmt=fmt)
            feedback.setProgress(40)
            if feedback.isCanceled():
                raise QgsProcessingException("Cancelled by the user")
            scores = ev.evaluate(predicted, truth, min_size=min_size).as_dict()
        feedback.setProgress(90)

        fields = QgsFields()
        for key, qtype in SCORES:
            fields.append(QgsField(key, qtype))
        sink, dest = self.parameterAsSink(parameters, self.OUTPUT, context, fields,
                                          QgsWkbTypes.NoGeometry)
        if sink is None:
            raise QgsProcessingException(self.invalidSinkError(parameters, self.OUTPUT))
        f = QgsFeature(fields)
        f.setAttributes([scores[key] for key, _ in SCORES])
        sink.addFeature(f, QgsFeatureSink.FastInsert)
        del sink
        feedback.pushInfo(", ".join(f"{k}={v:.4g}" for k, v in scores.items()))
        out = {self.OUTPUT: dest}
        out.update({key.upper(): scores[key] for key, _ in SCORES})
        return out
