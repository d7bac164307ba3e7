"""Room-level Wi-Fi positioning: *Train room classifier* and *Predict rooms*."""

import importlib
import importlib.util
import os

from qgis.core import (
    QgsCoordinateReferenceSystem,
    QgsProcessing,
    QgsProcessingException,
    QgsProcessingOutputNumber,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFeatureSink,
    QgsProcessingParameterFile,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterNumber,
    QgsProcessingParameterString,
    QgsProcessingParameterVectorLayer,
    QgsWkbTypes,
)

from .. import deps
from .base import IndoorTopoBase

__all__ = ["TrainRoomClassifierAlgorithm", "PredictRoomsAlgorithm"]

_FP_HELP = (
    "<p><b>Fingerprints</b>: one feature per survey point with one numeric field per access "
    "point holding the RSSI in dBm (fields named like ap_1, AP12, WAP001 or MAC addresses, or "
    "all fields starting with <i>Access point field prefix</i>). Not heard = NULL or the "
    "<i>Not-heard value</i> (100 as in UJIIndoorLoc).</p>"
)


def _require():
    deps.require()
    missing = [dist for mod, dist in (("sklearn", "scikit-learn"), ("joblib", "joblib"))
               if importlib.util.find_spec(mod) is None]
    if missing:
        raise QgsProcessingException(
            f"the room classifier needs {', '.join(missing)}, which QGIS's Python lacks; install it "
            f"with: {deps.install_command(missing)} and restart QGIS")
    try:
        return importlib.import_module("indoortopo.positioning")
    except ModuleNotFoundError:
        raise QgsProcessingException(
            "this indoortopo toolkit has no indoortopo.positioning module; update the toolkit") from None


def _file_source(layer):
    """(path, layer name) of an OGR file layer, or (None, None)."""
    if layer.providerType() != "ogr":
        return None, None
    parts = layer.source().split("|")
    path = parts[0]
    if not os.path.isfile(path):
        return None, None
    name = None
    for p in parts[1:]:
        if p.startswith("layername="):
            name = p[len("layername="):]
    return path, name


def _frame(layer, feedback=None):
    """A QgsVectorLayer as a GeoDataFrame (geometry through WKB; tables without geometry too)."""
    import geopandas as gpd
    import pandas as pd
    from shapely import wkb

    names = [f.name() for f in layer.fields()]
    rows, geoms = [], []
    has_geom = layer.isSpatial()
    for f in layer.getFeatures():
        rows.append([None if (v is None or (hasattr(v, "isNull") and v.isNull())) else v
                     for v in f.attributes()])
        if has_geom:
            g = f.geometry()
            geoms.append(None if g is None or g.isEmpty() else wkb.loads(bytes(g.asWkb())))
        if feedback is not None and feedback.isCanceled():
            raise QgsProcessingException("Cancelled by the user")
    df = pd.DataFrame(rows, columns=names)
    if not has_geom:
        return df
    crs = layer.crs().toWkt() if layer.crs().isValid() else None
    return gpd.GeoDataFrame(df, geometry=geoms, crs=crs)


def _rooms(pos, rooms_layer, adjacency_layer, id_field, feedback):
    path, name = _file_source(rooms_layer)
    if path is not None and adjacency_layer is None:
        rl = pos.read_rooms(path, layer=name, id_field=id_field)
    else:
        adjacency = _frame(adjacency_layer, feedback) if adjacency_layer is not None else None
        rl = pos.rooms_layer(_frame(rooms_layer, feedback), adjacency, id_field=id_field,
                             source=path or f"QGIS layer {rooms_layer.name()}")
    if rl.adjacency is None:
        feedback.pushWarning("no adjacency layer: the share of errors in door-adjacent rooms is "
                             "not reported (give the adjacency layer of 'Rooms and doors')")
    return rl


def _fingerprints(pos, layer, ap_prefix, missing, track_field, feedback):
    path, _ = _file_source(layer)
    return pos.fingerprints_from_frame(
        _frame(layer, feedback), ap_prefix=ap_prefix or None, missing=missing,
        track_field=track_field or "track", source=path or f"QGIS layer {layer.name()}")


class TrainRoomClassifierAlgorithm(IndoorTopoBase):
    ROOMS = "ROOMS"
    ADJACENCY = "ADJACENCY"
    ROOM_ID = "ROOM_ID"
    FINGERPRINTS = "FINGERPRINTS"
    AP_PREFIX = "AP_PREFIX"
    MISSING = "MISSING"
    TRACK_FIELD = "TRACK_FIELD"
    CLASSIFIER = "CLASSIFIER"
    CV = "CV"
    FOLDS = "FOLDS"
    SEED = "SEED"
    MODEL = "MODEL"
    REPORT = "REPORT"
    VALIDATION = "VALIDATION"

    CLASSIFIERS = ("knn", "rf", "extratrees", "logreg", "lda", "nb", "hgb")
    CLASSIFIER_NAMES = ("k-nearest neighbours", "Random forest", "Extra trees",
                        "Logistic regression", "Linear discriminant analysis", "Gaussian naive Bayes",
                        "Histogram gradient boosting")
    CV_GROUPS = ("track", "cluster", "none")
    CV_NAMES = ("By survey track", "By location cluster (k-means)", "None (plain k-fold, optimistic)")

    NAME = "train_room_classifier"
    DISPLAY_NAME = "Train room classifier"
    HELP = (
        "<p>Trains a classifier that tells the <i>room</i> of a Wi-Fi fingerprint. Each survey "
        "fingerprint is labelled with the room it lies in (points outside every room are "
        "reported and left out). Cross-validation is <b>grouped</b> by survey track (or by "
        "location cluster), so neighbouring samples never sit on both sides of a split.</p>"
        "<p>Outputs: the <b>model</b> (.joblib, for <i>Predict rooms</i>), an optional HTML "
        "<b>report</b> (scores, confusion matrix, per-room accuracy map, baselines: grid cells "
        "as classes and nearest-fingerprint positions), and the fingerprints with their "
        "cross-validated room (cv_room, cv_prob, correct, door_err).</p>"
        "<p><b>Room adjacency</b>: lines with room_a, room_b (door_err counts doors between the "
        "true and the predicted room); by default the adjacency layer beside the rooms in their "
        "GeoPackage.</p>" + _FP_HELP
    )

    def group(self):
        return "Wi-Fi positioning"

    def groupId(self):  # noqa: N802
        return "positioning"

    def initAlgorithm(self, config=None):  # noqa: N802
        self.addParameter(QgsProcessingParameterVectorLayer(
            self.ROOMS, "Rooms (polygons, e.g. from Rooms and doors)", [QgsProcessing.TypeVectorPolygon]))
        self.addParameter(QgsProcessingParameterVectorLayer(
            self.ADJACENCY, "Room adjacency (default: rooms' file)",
            [QgsProcessing.TypeVectorLine], optional=True))
        self.addParameter(QgsProcessingParameterString(
            self.ROOM_ID, "Room id field", "room_id"))
        self.addParameter(QgsProcessingParameterVectorLayer(
            self.FINGERPRINTS, "Survey fingerprints (points)", [QgsProcessing.TypeVectorPoint]))
        self.addParameter(QgsProcessingParameterString(
            self.AP_PREFIX, "Access point field prefix (default: auto)", optional=True))
        self.addParameter(QgsProcessingParameterNumber(
            self.MISSING, "Not-heard value", QgsProcessingParameterNumber.Double, 100.0))
        self.addParameter(QgsProcessingParameterString(
            self.TRACK_FIELD, "Survey track field (CV groups)", "track",
            optional=True))
        self.addParameter(QgsProcessingParameterEnum(
            self.CLASSIFIER, "Classifier", options=list(self.CLASSIFIER_NAMES), defaultValue=0))
        self.addParameter(QgsProcessingParameterEnum(
            self.CV, "Cross-validation groups", options=list(self.CV_NAMES), defaultValue=0))
        self.addParameter(QgsProcessingParameterNumber(
            self.FOLDS, "Folds", QgsProcessingParameterNumber.Integer, 5, minValue=2))
        self.addParameter(QgsProcessingParameterNumber(
            self.SEED, "Random seed", QgsProcessingParameterNumber.Integer, 0, minValue=0))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.MODEL, "Model file", "Model (*.joblib)"))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.REPORT, "HTML report", "HTML (*.html)", optional=True, createByDefault=False))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.VALIDATION, "Cross-validated fingerprints", QgsProcessing.TypeVectorPoint,
            optional=True, createByDefault=True))
        for key, desc in (("ACCURACY", "Room accuracy (cross-validated)"),
                          ("BALANCED_ACCURACY", "Balanced accuracy"),
                          ("DOOR_ADJACENT", "Share of errors in a door-adjacent room"),
                          ("N_OUTSIDE", "Fingerprints outside every room")):
            self.addOutput(QgsProcessingOutputNumber(key, desc))

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802
        pos = _require()
        from .. import adapter
        from indoortopo.positioning.report import write_report

        rooms_layer = self.parameterAsVectorLayer(parameters, self.ROOMS, context)
        fp_layer = self.parameterAsVectorLayer(parameters, self.FINGERPRINTS, context)
        if rooms_layer is None:
            raise QgsProcessingException(self.invalidSourceError(parameters, self.ROOMS))
        if fp_layer is None:
            raise QgsProcessingException(self.invalidSourceError(parameters, self.FINGERPRINTS))
        adjacency = self.parameterAsVectorLayer(parameters, self.ADJACENCY, context) \
            if parameters.get(self.ADJACENCY) else None
        model_path = self.parameterAsFileOutput(parameters, self.MODEL, context)
        report_path = self.parameterAsFileOutput(parameters, self.REPORT, context) \
            if parameters.get(self.REPORT) else None
        classifier = self.CLASSIFIERS[self.parameterAsEnum(parameters, self.CLASSIFIER, context)]
        cv = self.CV_GROUPS[self.parameterAsEnum(parameters, self.CV, context)]
        with adapter.toolkit_errors(self):
            from indoortopo import io as tio
            tio.check_output_path(model_path, "model")
            if report_path:
                tio.check_output_path(report_path, "html")
            rl = _rooms(pos, rooms_layer, adjacency,
                        self.parameterAsString(parameters, self.ROOM_ID, context) or "room_id", feedback)
            fp = _fingerprints(pos, fp_layer, self.parameterAsString(parameters, self.AP_PREFIX, context),
                               self.parameterAsDouble(parameters, self.MISSING, context),
                               self.parameterAsString(parameters, self.TRACK_FIELD, context), feedback)
            import warnings
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", pos.OutsideRoomsWarning)
                labelled = pos.label_fingerprints(fp, rl)
            for w in caught:
                feedback.pushWarning(str(w.message))
            feedback.setProgress(10)
            result = pos.train_room_classifier(
                labelled, rl, classifier=classifier, cv=cv,
                n_splits=self.parameterAsInt(parameters, self.FOLDS, context),
                seed=self.parameterAsInt(parameters, self.SEED, context),
                progress=adapter.progress_callback(feedback, 10.0, 85.0))
            if feedback.isCanceled():
                raise QgsProcessingException("Cancelled by the user")
            for line in result.summary().splitlines():
                feedback.pushInfo(line)
            result.model.save(model_path)
            outputs = {self.MODEL: model_path}
            if report_path:
                write_report(result, report_path)
                outputs[self.REPORT] = report_path
        if parameters.get(self.VALIDATION):
            crs = QgsCoordinateReferenceSystem(rooms_layer.crs())
            dest, _ = self.writeSink(self.VALIDATION, result.validation_layer, QgsWkbTypes.Point, crs,
                                 parameters, context, feedback)
            outputs[self.VALIDATION] = dest
        s = result.scores
        outputs.update({"ACCURACY": s.accuracy, "BALANCED_ACCURACY": s.balanced_accuracy,
                        "DOOR_ADJACENT": s.door_adjacent, "N_OUTSIDE": len(labelled.outside)})
        feedback.setProgress(100)
        return outputs



class PredictRoomsAlgorithm(TrainRoomClassifierAlgorithm):
    MODEL = "MODEL"
    FINGERPRINTS = "FINGERPRINTS"
    PREDICTIONS = "PREDICTIONS"
    ROOM_COUNTS = "ROOM_COUNTS"

    NAME = "predict_rooms"
    DISPLAY_NAME = "Predict rooms"
    HELP = (
        "<p>Predicts the room of each fingerprint with a model from <i>Train room "
        "classifier</i>: <b>Predictions</b> (points: fp_id, room_id, prob, runner_up, "
        "runner_pr, located; fingerprints without a position are placed in their predicted "
        "room) and <b>Room counts</b> (the model's room polygons with count, share and "
        "mean_prob, ready for the hot-spot statistics). Fingerprints must have exactly the "
        "access points the model was trained on.</p>" + _FP_HELP
    )

    def initAlgorithm(self, config=None):  # noqa: N802
        self.addParameter(QgsProcessingParameterFile(
            self.MODEL, "Model file (.joblib)", extension="joblib"))
        self.addParameter(QgsProcessingParameterVectorLayer(
            self.FINGERPRINTS, "Fingerprints (points or a table)", [QgsProcessing.TypeVector]))
        self.addParameter(QgsProcessingParameterString(
            self.AP_PREFIX, "Access point field prefix (default: auto)", optional=True))
        self.addParameter(QgsProcessingParameterNumber(
            self.MISSING, "Not-heard value", QgsProcessingParameterNumber.Double, 100.0))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.PREDICTIONS, "Predictions", QgsProcessing.TypeVectorPoint))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.ROOM_COUNTS, "Room counts", QgsProcessing.TypeVectorPolygon))
        self.addOutput(QgsProcessingOutputNumber("COUNT", "Fingerprints predicted"))
        self.addOutput(QgsProcessingOutputNumber("MEAN_PROB", "Mean probability"))

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802
        pos = _require()
        from .. import adapter

        fp_layer = self.parameterAsVectorLayer(parameters, self.FINGERPRINTS, context)
        if fp_layer is None:
            raise QgsProcessingException(self.invalidSourceError(parameters, self.FINGERPRINTS))
        path = self.parameterAsFile(parameters, self.MODEL, context)
        with adapter.toolkit_errors(self):
            model = pos.load_model(path)
            feedback.pushInfo(repr(model))
            fp = _fingerprints(pos, fp_layer, self.parameterAsString(parameters, self.AP_PREFIX, context),
                               self.parameterAsDouble(parameters, self.MISSING, context), "track", feedback)
            feedback.setProgress(30)
            pred = model.predict(fp)
            layer, counts = pred.layer, pred.counts_layer
        feedback.setProgress(60)
        crs = QgsCoordinateReferenceSystem.fromWkt(model.rooms["crs"]) if model.rooms["crs"] \
            else QgsCoordinateReferenceSystem()
        dest_p, n = self.writeSink(self.PREDICTIONS, layer, QgsWkbTypes.Point, crs, parameters, context, feedback)
        dest_c, _ = self.writeSink(self.ROOM_COUNTS, counts, QgsWkbTypes.MultiPolygon, crs,
                                   parameters, context, feedback)
        feedback.setProgress(100)
        return {self.PREDICTIONS: dest_p, self.ROOM_COUNTS: dest_c, "COUNT": n,
                "MEAN_PROB": float(pred.probability.mean())}
