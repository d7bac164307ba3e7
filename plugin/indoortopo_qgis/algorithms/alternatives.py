"""Alternative routes: a few really different routes between two points, as one line layer."""

from qgis.core import (
    QgsProcessing,
    QgsProcessingOutputNumber,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFeatureSink,
    QgsProcessingParameterNumber,
    QgsWkbTypes,
)

from .base import RouteInputs

__all__ = ["AlternativesAlgorithm"]


class AlternativesAlgorithm(RouteInputs):
    K = "K"
    METHOD = "METHOD"
    DISTINCT = "DISTINCT"
    TAU = "TAU"
    JACCARD = "JACCARD"
    MAX_STRETCH = "MAX_STRETCH"
    MAX_SHARING = "MAX_SHARING"
    MIN_LOCAL_OPT = "MIN_LOCAL_OPT"
    CORNER_CUTTING = "CORNER_CUTTING"
    SNAP_TOLERANCE = "SNAP_TOLERANCE"
    OUTPUT = "OUTPUT"
    COUNT = "COUNT"

    #: enum index -> toolkit name
    METHODS = ("penalty-topology", "penalty", "plateau-height", "plateau")
    METHOD_NAMES = (
        "Topology-aware penalty (avoid used rooms)",
        "Penalty: avoid the pixels already used",
        "Height-scaled plateau (height weighting)",
        "Plateau (plain weighting)",
    )
    DISTINCTS = ("rooms+homotopy", "homotopy", "rooms", "components", "sequence", "jaccard")
    DISTINCT_NAMES = (
        "Other side of an obstacle, or other rooms",
        "Other side of an obstacle (homotopy class)",
        "Different set of rooms",
        "Different set of threshold components (layer tau)",
        "Different sequence of components (layer tau)",
        "Jaccard similarity at most the threshold",
    )
    NAME = "alternatives"
    DISPLAY_NAME = "Alternative routes"
    HELP = (
        "<p>Finds up to <i>Number of routes</i> walkable routes from <i>Start</i> to <i>Goal</i> "
        "that are really different: through other rooms, corridors or doors, not just shifted "
        "by a pixel. The first route is the shortest path. <i>Method</i>: the topology-aware "
        "penalty (default) makes every corridor and room a route used more expensive, so the "
        "next search goes elsewhere; the plain penalty only the pixels used; the plateau "
        "methods combine a tree from the start and one from the goal and take one candidate "
        "per shared stretch (the height-scaled one gives fewer, more regular candidates). "
        "<i>Different by</i> (default): two routes are different when they pass a real "
        "obstacle (a blocked piece larger than pillars and furniture) on different sides, or "
        "cross different rooms; or only by rooms (or threshold components at layer "
        "<i>tau</i>, default from the plan's doors); the cheapest of each kind is kept.</p>"
        "<p>Filters (Abraham et al. 2013): <i>Max stretch</i> (cost / optimal cost; "
        "0 = off), <i>Max sharing</i> (length shared with a kept route / own length; 1 = off), "
        "<i>Min local optimality</i> (1 = every quarter-length window is a shortest path).</p>"
        "<p><b>Alternatives</b>: one line per route with rank, length, cost, stretch, "
        "len_ratio (length / length of route 1), h_sig, sharing "
        "(with the shortest), max_share, local_opt, method, and the components and rooms "
        "crossed (comma-separated, in route order).</p>"
    )

    def initOutputs(self):  # noqa: N802
        number = QgsProcessingParameterNumber
        self.addRouteInputs()
        self.addParameter(number(self.K, "Number of routes (the shortest included)",
                                 number.Integer, 3, minValue=1))
        self.addParameter(QgsProcessingParameterEnum(
            self.METHOD, "Method", options=list(self.METHOD_NAMES), defaultValue=0))
        self.addParameter(QgsProcessingParameterEnum(
            self.DISTINCT, "Different by", options=list(self.DISTINCT_NAMES), defaultValue=0))
        self.addParameter(number(self.TAU, "Component layer tau (default: from doors)",
                                 number.Integer, None, optional=True, minValue=0))
        self.addParameter(number(self.JACCARD, "Jaccard threshold", number.Double, 0.5,
                                 minValue=0.0, maxValue=1.0))
        self.addParameter(number(self.MAX_STRETCH, "Max stretch (0 = no limit)", number.Double,
                                 1.25, minValue=0.0))
        self.addParameter(number(self.MAX_SHARING, "Max sharing (1 = no limit)", number.Double,
                                 0.8, minValue=0.0, maxValue=1.0))
        self.addParameter(number(self.MIN_LOCAL_OPT, "Min local optimality (empty = no filter)",
                                 number.Double, None, optional=True, minValue=0.0, maxValue=1.0))
        self.addParameter(QgsProcessingParameterBoolean(
            self.CORNER_CUTTING, "Allow corner cutting (diagonals past corners)",
            False))
        self.addParameter(number(self.SNAP_TOLERANCE, "Snap tolerance (map units; default 5 px)",
                                 number.Double, None, optional=True, minValue=0.0))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.OUTPUT, "Alternatives", QgsProcessing.TypeVectorLine))
        self.addOutput(QgsProcessingOutputNumber(self.COUNT, "Routes found"))

    def runJob(self, plan, parameters, context, progress):  # noqa: N802
        from indoortopo.routing.alternatives import alternatives_job

        start, goal, weighting = self.routeInputs(parameters, context, plan)

        def opt(key, as_int=False):
            if self._optional(parameters, key) is None:
                return None
            get = self.parameterAsInt if as_int else self.parameterAsDouble
            return get(parameters, key, context)

        stretch = self.parameterAsDouble(parameters, self.MAX_STRETCH, context)
        sharing = self.parameterAsDouble(parameters, self.MAX_SHARING, context)
        return alternatives_job(
            plan, start, goal, k=self.parameterAsInt(parameters, self.K, context),
            method=self.METHODS[self.parameterAsEnum(parameters, self.METHOD, context)],
            distinct=self.DISTINCTS[self.parameterAsEnum(parameters, self.DISTINCT, context)],
            tau=opt(self.TAU, as_int=True),
            jaccard=self.parameterAsDouble(parameters, self.JACCARD, context),
            max_stretch=None if stretch == 0 else stretch,
            max_sharing=None if sharing >= 1 else sharing,
            min_local_opt=opt(self.MIN_LOCAL_OPT),
            weighting=weighting,
            corner_cutting=self.parameterAsBoolean(parameters, self.CORNER_CUTTING, context),
            snap_tolerance=opt(self.SNAP_TOLERANCE),
            rooms=self.roomInputs(parameters, context, plan), progress=progress)

    def writeOutputs(self, result, parameters, context, feedback):  # noqa: N802
        crs = self.outputCrs(result.plan)
        feedback.setProgressText("writing alternatives")
        dest, _ = self.writeSink(self.OUTPUT, result.layers["alternatives"], QgsWkbTypes.LineString,
                                 crs, parameters, context, feedback, style="alternatives")
        alts = result.alternatives
        for a in alts.routes:
            feedback.pushInfo(f"route {a.rank}: {a.length:.6g} map units, stretch {a.stretch:.3f} "
                              f"(length x{a.len_ratio:.3f}), "
                              f"sharing {a.sharing:.2f}, rooms {','.join(map(str, a.rooms))}")
        feedback.pushInfo(f"{alts.count} of {alts.k} routes ({alts.method}, different by "
                          f"{alts.distinct}; {alts.searches} searches, {alts.candidates} candidates)")
        return {self.OUTPUT: dest, self.COUNT: alts.count}
