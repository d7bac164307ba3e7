"""Component tree of the contraction pyramid."""

from qgis.core import (
    QgsProcessing,
    QgsProcessingOutputNumber,
    QgsProcessingParameterFeatureSink,
    QgsProcessingParameterFileDestination,
    QgsWkbTypes,
)

from .base import IndoorTopoAlgorithm

__all__ = ["TreeAlgorithm"]


class TreeAlgorithm(IndoorTopoAlgorithm):
    NODES = "NODES"
    LINKS = "LINKS"
    GRAPH = "GRAPH"
    NODE_COUNT = "NODE_COUNT"

    NAME = "tree"
    DISPLAY_NAME = "Component tree"
    HELP = (
        "<p>The component tree of the contraction pyramid: one node per 8-connected component "
        "of every layer (pixels of height &gt; level), linked to the component of the layer "
        "below that contains it.</p>"
        "<p><b>Nodes</b>: points at a pixel of each component with node_id, level, area_px, "
        "parent (-1 for roots), peak, kernel (1 = a leaf, a room kernel), maximal. "
        "<b>Links</b>: lines parent &rarr; child with child, parent, level. <b>Graph</b> "
        "(optional): the tree as .json or .graphml (networkx, Gephi, yEd).</p>"
    )

    def initOutputs(self):  # noqa: N802
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.NODES, "Tree nodes", QgsProcessing.TypeVectorPoint))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.LINKS, "Tree links", QgsProcessing.TypeVectorLine))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.GRAPH, "Tree as graph file", "JSON (*.json);;GraphML (*.graphml)",
            optional=True, createByDefault=False))
        self.addOutput(QgsProcessingOutputNumber(self.NODE_COUNT, "Number of tree nodes"))

    def runJob(self, plan, parameters, context, progress):  # noqa: N802
        from indoortopo.topology.jobs import tree_job

        result = tree_job(plan, progress=progress)
        result.tree_layers  # noqa: B018 - vectorise inside the job
        return result

    def writeOutputs(self, result, parameters, context, feedback):  # noqa: N802
        from .. import adapter

        crs = self.outputCrs(result.plan)
        layers = result.tree_layers
        outputs = {}
        outputs[self.NODES], _ = self.writeSink(self.NODES, layers["nodes"], QgsWkbTypes.Point,
                                                crs, parameters, context, feedback, style="nodes")
        outputs[self.LINKS], _ = self.writeSink(self.LINKS, layers["links"],
                                                QgsWkbTypes.LineString, crs, parameters, context,
                                                feedback, style="links")
        graph = self.parameterAsFileOutput(parameters, self.GRAPH, context)
        if graph:
            adapter.write_graph(graph, result.tree)
            outputs[self.GRAPH] = graph
        outputs[self.NODE_COUNT] = int(result.tree.n_nodes)
        return outputs
