"""Room hot spots: Getis-Ord Gi*, Local Moran's I (LISA) and the HTML report.

:class:`StatsAlgorithm` holds the inputs shared with *Global autocorrelation*
(room layer, events or a room field, spatial weights, permutations); the
conversion of the QGIS layers lives in :mod:`indoortopo_qgis.adapter`.
"""

import importlib
import importlib.util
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
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterNumber,
    QgsWkbTypes,
)

from .. import deps
from .base import IndoorTopoBase

__all__ = ["StatsAlgorithm", "HotspotsAlgorithm", "GLOBAL_OUTPUTS", "P_VALUES",
           "add_significance_parameters", "significance_options"]

#: P_VALUES enum index -> indoortopo.stats p_values.
P_VALUES = ("normal", "permutation")
P_VALUE_NAMES = (
    "normal: from the Gi* z-score (as ArcGIS's Gi_Bin)",
    "permutation: conditional permutations (two-sided)",
)


def add_significance_parameters(alg, *, fdr=True, min_permutations=1):
    """Add P_VALUES, PERMUTATIONS (empty = automatic), SEED, ALPHA and optionally FDR to ``alg``."""
    alg.addParameter(QgsProcessingParameterEnum(
        "P_VALUES", "p-values behind gi_bin and the interpretation", options=list(P_VALUE_NAMES),
        defaultValue=0))
    alg.addParameter(QgsProcessingParameterNumber(
        "PERMUTATIONS", "Permutations (empty: automatic)",
        QgsProcessingParameterNumber.Integer, None, optional=True,
        minValue=min_permutations, maxValue=999999))
    alg.addParameter(QgsProcessingParameterNumber(
        "SEED", "Random seed", QgsProcessingParameterNumber.Integer, 0, minValue=0))
    alg.addParameter(QgsProcessingParameterNumber(
        "ALPHA", "Significance level (LISA classes, interpretation)",
        QgsProcessingParameterNumber.Double, 0.05, minValue=1e-6, maxValue=0.5))
    if fdr:
        alg.addParameter(QgsProcessingParameterBoolean(
            "FDR", "FDR correction (Benjamini-Hochberg)", False))


def significance_options(alg, parameters, context, *, fdr=True):
    """The toolkit keywords of :func:`add_significance_parameters`' parameters."""
    perm = None
    if alg._optional(parameters, "PERMUTATIONS") is not None:
        perm = alg.parameterAsInt(parameters, "PERMUTATIONS", context)
    out = {"p_values": P_VALUES[alg.parameterAsEnum(parameters, "P_VALUES", context)],
           "permutations": perm, "seed": alg.parameterAsInt(parameters, "SEED", context),
           "alpha": alg.parameterAsDouble(parameters, "ALPHA", context)}
    if fdr:
        out["fdr"] = alg.parameterAsBoolean(parameters, "FDR", context)
    return out

#: Result values with the global statistics: (output name, attribute of GlobalAutocorrelation, description).
GLOBAL_OUTPUTS = (
    ("N_ROOMS", "n", "Rooms in the statistics (islands excluded)"),
    ("MORAN_I", "moran_i", "Moran's I"),
    ("MORAN_Z", "moran_z", "Moran's I z-score"),
    ("MORAN_P", "moran_p", "Moran's I p-value (two-sided; normal or permutations, as P_VALUES)"),
    ("GEARY_C", "geary_c", "Geary's C"),
    ("GEARY_Z", "geary_z", "Geary's C z-score"),
    ("GEARY_P", "geary_p", "Geary's C p-value (two-sided; normal or permutations, as P_VALUES)"),
)

_VALUES_HELP = (
    "<p><b>Rooms</b>: a polygon layer of rooms, e.g. the <i>Rooms</i> output of <i>Rooms and "
    "doors</i> or the <i>rooms</i> layer of a GeoPackage written by <tt>indoortopo rooms</tt>; "
    "rooms are identified by the field <i>Room id field</i> (default room_id, else the rows are "
    "numbered 1..n). <b>Values</b>: either <i>Events</i>, a point layer in any CRS (transformed "
    "to the rooms' CRS) whose points are counted per room (each with <i>Event weight field</i> "
    "if set), or a numeric <i>Room field</i>. <i>Per area</i> divides by the room area (per "
    "m&sup2; in a metric CRS).</p>"
    "<p><b>Weights</b> (which rooms are neighbours): <i>doors</i> - rooms joined through a door, "
    "from the <i>Room adjacency</i> line layer (fields room_a, room_b: the <i>Room adjacency</i> "
    "output of <i>Rooms and doors</i>, or the <i>adjacency</i> layer beside <i>rooms</i> in the "
    "same GeoPackage, which is found automatically); <i>walls</i> - rooms at most <i>Distance</i> "
    "map units apart; <i>knn</i> - the <i>K</i> rooms with the nearest centroids. With doors "
    "or walls weights, a room with fewer than <i>Minimum neighbours per room</i> (default 2; "
    "a dead-end room, one door) also gets the rooms one more door away, nearest centroid "
    "first, until it has that many; rooms with more doors keep theirs; 0 or 1: plain "
    "contiguity. LISA, Moran "
    "and Geary use row-standardised weights unless <i>Binary weights</i> is ticked; Gi* always "
    "uses binary weights including the room itself. Rooms without a neighbour (islands) are "
    "left out and reported.</p>"
    "<p><b>p-values</b>: <i>normal</i> (the default) takes gi_bin and the interpretation from "
    "the z-scores' normal p-values, with <i>FDR</i> applied to those, as ArcGIS's Hot Spot "
    "Analysis does; <i>permutation</i> from <i>Permutations</i> conditional permutations with "
    "<i>Seed</i> (same seed, same result), which hold each room's own value fixed, so a busy "
    "room with one door to a quiet corridor is not significant by them. LISA always uses "
    "permutations. Leave <i>Permutations</i> empty to get 999, or with FDR as many as the "
    "correction needs for a room to pass.</p>"
)


def _stats_module():
    """indoortopo.stats, or a QgsProcessingException saying how to install esda/libpysal."""
    deps.require()
    try:
        return importlib.import_module("indoortopo.stats")
    except ImportError as exc:
        missing = [d for m, d in (("esda", "esda"), ("libpysal", "libpysal"))
                   if importlib.util.find_spec(m) is None] or ["esda"]
        raise QgsProcessingException(
            f"the spatial statistics need {', '.join(missing)}, which QGIS's Python cannot import "
            f"({exc}); install it with: {deps.install_command(missing)} and restart QGIS") from None


class StatsAlgorithm(IndoorTopoBase):
    """Inputs shared by the room statistics algorithms, and their parsing."""

    ROOMS = "ROOMS"
    ID_FIELD = "ID_FIELD"
    EVENTS = "EVENTS"
    EVENT_WEIGHT = "EVENT_WEIGHT"
    FIELD = "FIELD"
    PER_AREA = "PER_AREA"
    WEIGHTS = "WEIGHTS"
    DISTANCE = "DISTANCE"
    K = "K"
    MIN_NEIGHBOURS = "MIN_NEIGHBOURS"
    ADJACENCY = "ADJACENCY"
    BINARY = "BINARY"
    PERMUTATIONS = "PERMUTATIONS"
    SEED = "SEED"
    ALPHA = "ALPHA"
    P_VALUES = "P_VALUES"
    FDR = "FDR"
    HAS_FDR = False

    #: WEIGHTS enum index -> indoortopo.stats weights method.
    WEIGHT_METHODS = ("doors", "walls", "knn")
    WEIGHT_NAMES = (
        "doors: rooms joined through a door",
        "walls: rooms at most Distance apart",
        "knn: the K nearest rooms (centroids)",
    )
    MIN_PERMUTATIONS = 1

    def initAlgorithm(self, config=None):  # noqa: N802
        self.addParameter(QgsProcessingParameterFeatureSource(
            self.ROOMS, "Rooms (polygons)", [QgsProcessing.TypeVectorPolygon]))
        self.addParameter(QgsProcessingParameterField(
            self.ID_FIELD, "Room id field (default: room_id)", None,
            self.ROOMS, QgsProcessingParameterField.Numeric, optional=True))
        self.addParameter(QgsProcessingParameterFeatureSource(
            self.EVENTS, "Events (points, any CRS) to count per room",
            [QgsProcessing.TypeVectorPoint], optional=True))
        self.addParameter(QgsProcessingParameterField(
            self.EVENT_WEIGHT, "Event weight field", None,
            self.EVENTS, QgsProcessingParameterField.Numeric, optional=True))
        self.addParameter(QgsProcessingParameterField(
            self.FIELD, "Room field to analyse instead of events", None, self.ROOMS,
            QgsProcessingParameterField.Numeric, optional=True))
        self.addParameter(QgsProcessingParameterBoolean(
            self.PER_AREA, "Per area (divide by the room area)", False))
        self.addParameter(QgsProcessingParameterEnum(
            self.WEIGHTS, "Weights (neighbouring rooms)", options=list(self.WEIGHT_NAMES),
            defaultValue=0))
        self.addParameter(QgsProcessingParameterNumber(
            self.DISTANCE, "Distance for walls weights (map units)",
            QgsProcessingParameterNumber.Double, 0.5, minValue=0.0))
        self.addParameter(QgsProcessingParameterNumber(
            self.K, "K for knn weights", QgsProcessingParameterNumber.Integer, 4, minValue=1))
        self.addParameter(QgsProcessingParameterNumber(
            self.MIN_NEIGHBOURS, "Minimum neighbours per room (doors/walls)",
            QgsProcessingParameterNumber.Integer, 2, minValue=0, maxValue=1000))
        self.addParameter(QgsProcessingParameterFeatureSource(
            self.ADJACENCY, "Room adjacency (for doors weights)",
            [QgsProcessing.TypeVectorLine], optional=True))
        self.addParameter(QgsProcessingParameterBoolean(
            self.BINARY, "Binary weights for LISA, Moran and Geary",
            False))
        add_significance_parameters(self, fdr=self.HAS_FDR,
                                    min_permutations=self.MIN_PERMUTATIONS)
        self.initOutputs()

    # ------------------------------------------------------------ parsing

    def _field(self, parameters, key, context):
        if self._optional(parameters, key) is None:
            return None
        return self.parameterAsString(parameters, key, context) or None

    def _source(self, parameters, key, context, what):
        source = self.parameterAsSource(parameters, key, context)
        if source is None:
            raise QgsProcessingException(self.invalidSourceError(parameters, key))
        return source

    def readInputs(self, stats, parameters, context, feedback):  # noqa: N802
        """Parse the shared parameters; returns the keyword arguments for the toolkit."""
        from .. import adapter

        rooms_src = self._source(parameters, self.ROOMS, context, "rooms")
        gtype = QgsWkbTypes.geometryType(rooms_src.wkbType())
        if gtype != QgsWkbTypes.PolygonGeometry:
            raise QgsProcessingException(
                f"ROOMS must be a polygon layer of rooms, but {rooms_src.sourceName()} holds "
                f"{QgsWkbTypes.geometryDisplayString(gtype).lower()} geometries; use the Rooms "
                "output of 'Rooms and doors' (or the 'rooms' layer of its GeoPackage)")
        rooms_crs = rooms_src.sourceCrs()
        room_fields = [f.name() for f in rooms_src.fields()]
        id_field = self._field(parameters, self.ID_FIELD, context)
        field = self._field(parameters, self.FIELD, context)
        for key, name in ((self.ID_FIELD, id_field), (self.FIELD, field)):
            if name is not None and name not in room_fields:
                raise QgsProcessingException(
                    f"{key}: the room layer {rooms_src.sourceName()} has no field {name!r}; its "
                    f"fields are {', '.join(room_fields) or 'none'}")
        has_events = self._optional(parameters, self.EVENTS) is not None
        if has_events == (field is not None):
            raise QgsProcessingException(
                "give exactly one of EVENTS (a point layer to count per room) and FIELD (a "
                "numeric field of the room layer)" + (", not both" if has_events else ""))
        weight = self._field(parameters, self.EVENT_WEIGHT, context)
        if weight is not None and not has_events:
            raise QgsProcessingException("EVENT_WEIGHT is a field of EVENTS; it needs EVENTS")

        feedback.setProgressText("reading the rooms")
        rooms = adapter.vector_layer_to_gdf(rooms_src, feedback=feedback, what="ROOMS")
        layers = {"rooms": rooms}
        provenance = {"rooms_layer": rooms_src.sourceName(),
                      "rooms_crs": rooms_crs.authid() or rooms_crs.description() or None}
        events = None
        if has_events:
            events_src = self._source(parameters, self.EVENTS, context, "events")
            if QgsWkbTypes.geometryType(events_src.wkbType()) != QgsWkbTypes.PointGeometry:
                raise QgsProcessingException(
                    f"EVENTS must be a point layer, but {events_src.sourceName()} is not; use "
                    "'Centroids' or 'Create points layer from table' first")
            ev_fields = [f.name() for f in events_src.fields()]
            if weight is not None and weight not in ev_fields:
                raise QgsProcessingException(
                    f"EVENT_WEIGHT: the events layer {events_src.sourceName()} has no field "
                    f"{weight!r}; its fields are {', '.join(ev_fields) or 'none'}")
            ecrs = events_src.sourceCrs()
            feedback.setProgressText("reading the events")
            events = adapter.vector_layer_to_gdf(
                events_src, crs=rooms_crs, transform_context=context.transformContext(),
                feedback=feedback, what="EVENTS")
            if ecrs.isValid() and rooms_crs.isValid() and ecrs != rooms_crs:
                feedback.pushInfo(f"events transformed from {ecrs.authid() or ecrs.description()} "
                                  f"to the rooms' CRS {rooms_crs.authid() or rooms_crs.description()}")
            provenance["events_layer"] = events_src.sourceName()
            provenance["events_crs"] = ecrs.authid() or ecrs.description() or None

        method = self.WEIGHT_METHODS[self.parameterAsEnum(parameters, self.WEIGHTS, context)]
        if method == "doors":
            layers["adjacency"] = self._adjacency(parameters, context, feedback, rooms_src)
        return {
            "layers": layers, "events": events, "field": field, "weight": weight,
            "per_area": self.parameterAsBoolean(parameters, self.PER_AREA, context),
            "id_field": id_field or "room_id", "method": method,
            "distance": self.parameterAsDouble(parameters, self.DISTANCE, context),
            "k": self.parameterAsInt(parameters, self.K, context),
            "min_neighbours": self.parameterAsInt(parameters, self.MIN_NEIGHBOURS, context),
            "transform": "b" if self.parameterAsBoolean(parameters, self.BINARY, context) else "r",
            "provenance": provenance,
            **significance_options(self, parameters, context, fdr=self.HAS_FDR),
        }

    def _adjacency(self, parameters, context, feedback, rooms_src):
        from .. import adapter

        source = None
        name = None
        if self._optional(parameters, self.ADJACENCY) is not None:
            source = self._source(parameters, self.ADJACENCY, context, "adjacency")
            name = source.sourceName()
        else:
            rooms_layer = self.parameterAsVectorLayer(parameters, self.ROOMS, context)
            source = adapter.sibling_layer(rooms_layer, "adjacency")
            if source is not None:
                name = source.name()
                feedback.pushInfo(f"doors weights: using the 'adjacency' layer beside the rooms "
                                  f"({source.source()})")
        if source is None:
            raise QgsProcessingException(
                "doors weights need the room adjacency (which rooms are joined by a door), and "
                "ADJACENCY is empty: run 'Rooms and doors' (indoortopo:rooms) on the floorplan and "
                "give its 'Room adjacency' output as ADJACENCY (or use the rooms layer of a "
                "GeoPackage written by 'indoortopo rooms PLAN -o ROOMS.gpkg', whose 'adjacency' "
                "layer is found automatically), or choose the weights 'walls' or 'knn'")
        fields = [f.name() for f in source.fields()]
        if "room_a" not in fields or "room_b" not in fields:
            raise QgsProcessingException(
                f"ADJACENCY ({name}) needs the fields room_a and room_b (the 'Room adjacency' "
                f"output of 'Rooms and doors'); it has {', '.join(fields) or 'no fields'}")
        return adapter.vector_layer_to_gdf(source, feedback=feedback, what="ADJACENCY")

    @staticmethod
    def weightsSpec(inputs):  # noqa: N802
        """The toolkit weights spec string (``doors``, ``walls:D``, ``knn:K``)."""
        m = inputs["method"]
        if m == "walls":
            return f"walls:{inputs['distance']!r}"
        if m == "knn":
            return f"knn:{inputs['k']}"
        return "doors"

    @staticmethod
    def forwardWarnings(caught, feedback, stats):  # noqa: N802
        for w in caught:
            if issubclass(w.category, stats.StatsWarning):
                push = getattr(feedback, "pushWarning", None) or feedback.pushInfo
                push(f"Warning: {w.message}")
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)

    @staticmethod
    def globalOutputs(g):  # noqa: N802
        return {name: (int(getattr(g, attr)) if attr == "n" else float(getattr(g, attr)))
                for name, attr, _ in GLOBAL_OUTPUTS}


class HotspotsAlgorithm(StatsAlgorithm):
    HAS_FDR = True
    GRID = "GRID"
    OUTPUT = "OUTPUT"
    GRID_OUTPUT = "GRID_OUTPUT"
    REPORT = "REPORT"
    HOT = "HOT_SPOTS"
    COLD = "COLD_SPOTS"

    NAME = "hotspots"
    DISPLAY_NAME = "Room hotspots (Gi*, LISA)"
    HELP = (
        "<p>Finds the rooms where many more events are found than the average room would "
        "suggest, judged together with the rooms they open onto: Getis-Ord Gi* hot and cold "
        "spots, Local Moran's I clusters (High-High, Low-Low) and outliers (High-Low, "
        "Low-High), and whether the pattern is clustered overall (Moran's I, Geary's C).</p>"
        + _VALUES_HELP
        + "<p><b>Output</b>: the rooms with value, n_events, island, gi_z, gi_p, gi_psim, "
        "gi_pnorm, <b>gi_bin</b> (-3..+3: cold/hot spot at 99/95/90 % confidence, styled blue "
        "to red), lisa_i, lisa_z, lisa_p, lisa_q, lisa_cl. <i>FDR</i> applies the "
        "Benjamini-Hochberg False Discovery Rate correction. <i>Grid cell</i> also runs Gi* on "
        "a regular grid over the same events (shown in the report; optional grid output). "
        "<b>Report</b>: a self-contained HTML page with the maps, the Moran scatter plot, the "
        "significant rooms and the global statistics in plain words.</p>"
    )

    def initOutputs(self):  # noqa: N802
        self.addParameter(QgsProcessingParameterNumber(
            self.GRID, "Grid cell for a grid comparison (map units)",
            QgsProcessingParameterNumber.Double, None, optional=True, minValue=1e-9))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.OUTPUT, "Room hotspots", QgsProcessing.TypeVectorPolygon))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.GRID_OUTPUT, "Grid hotspots", QgsProcessing.TypeVectorPolygon, optional=True,
            createByDefault=False))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.REPORT, "HTML report", "HTML files (*.html *.htm)", optional=True,
            createByDefault=True))
        for name, _, desc in GLOBAL_OUTPUTS:
            self.addOutput(QgsProcessingOutputNumber(name, desc))
        self.addOutput(QgsProcessingOutputString(self.HOT, "Hot spot rooms (95 %+), comma separated"))
        self.addOutput(QgsProcessingOutputString(self.COLD, "Cold spot rooms (95 %+), comma separated"))

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802
        stats = _stats_module()
        from indoortopo.stats import report

        from .. import adapter

        grid = None
        if self._optional(parameters, self.GRID) is not None:
            grid = self.parameterAsDouble(parameters, self.GRID, context)
        report_path = self.parameterAsFileOutput(parameters, self.REPORT, context) or None
        if report_path:
            with adapter.toolkit_errors(self):
                report.check_report_path(report_path)
        inputs = self.readInputs(stats, parameters, context, feedback)
        if grid is not None and inputs["events"] is None:
            raise QgsProcessingException("GRID counts events on a regular grid: it needs EVENTS, "
                                         "not FIELD")
        feedback.setProgress(10.0)
        with adapter.toolkit_errors(self), warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = stats.hotspots(
                inputs["layers"], inputs["events"], field=inputs["field"],
                weight=inputs["weight"], per_area=inputs["per_area"],
                weights=self.weightsSpec(inputs), transform=inputs["transform"],
                min_neighbours=inputs["min_neighbours"], permutations=inputs["permutations"],
                seed=inputs["seed"], fdr=inputs["fdr"],
                alpha=inputs["alpha"], p_values=inputs["p_values"], grid=grid,
                id_field=inputs["id_field"],
                provenance=inputs["provenance"],
                progress=adapter.progress_callback(feedback, 10.0, 80.0))
        self.forwardWarnings(caught, feedback, stats)
        if feedback.isCanceled():
            raise QgsProcessingException("Cancelled by the user")

        rooms_src = self.parameterAsSource(parameters, self.ROOMS, context)
        crs = rooms_src.sourceCrs()
        outputs = {}
        feedback.setProgressText("writing the room hotspots")
        outputs[self.OUTPUT], _ = self.writeSink(
            self.OUTPUT, result.layer, QgsWkbTypes.MultiPolygon, crs, parameters, context,
            feedback, style="hotspots")
        if result.grid is not None and self._optional(parameters, self.GRID_OUTPUT) is not None:
            dest, _ = self.writeSink(self.GRID_OUTPUT, result.grid.layer, QgsWkbTypes.Polygon,
                                     crs, parameters, context, feedback, style="hotspots")
            outputs[self.GRID_OUTPUT] = dest
        feedback.setProgress(85.0)
        if report_path:
            feedback.setProgressText("writing the HTML report")
            with adapter.toolkit_errors(self):
                outputs[self.REPORT] = str(report.write_report(result, report_path))
        outputs.update(self.globalOutputs(result.global_stats))
        outputs[self.HOT] = ", ".join(map(str, result.gi.hot()))
        outputs[self.COLD] = ", ".join(map(str, result.gi.cold()))
        for line in result.summary():
            feedback.pushInfo(line)
        feedback.setProgress(100.0)
        return outputs

