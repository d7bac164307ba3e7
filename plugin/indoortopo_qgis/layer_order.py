"""Where the loaded results go in the layer tree: stacked the way a map is read.

QGIS adds each layer an algorithm loads on completion above the current layer
(or at the end of the results group), in no particular order, so a room fill
could hide the doors and the room graph.  A layer post-processor
(:class:`~qgis.core.QgsProcessingLayerPostProcessorInterface`, run by QGIS
3.22 just after it added the layer to the project) gives every result a *rank*
(:data:`RANKS`: tables, which draw nothing, then points, routes and other
lines, polygons and rasters) and moves it within the contiguous block of results around it: above
the first result of the same or a higher rank.  A run's results therefore read
top-down as

    steps / points  >  routes  >  adjacency  >  doors  >  rooms  >  the floorplan

and the newest of equal rank comes first.  Layers the algorithm did not make
(the floorplan, a basemap) are never moved; results are not moved past them.
"""

from qgis.core import (
    QgsLayerTreeLayer,
    QgsMapLayerType,
    QgsProcessingLayerPostProcessorInterface,
    QgsWkbTypes,
)

__all__ = ["RANKS", "PROPERTY", "rank_of", "place", "attach_all"]

#: Layer custom property holding a result's rank (smaller = drawn on top).
PROPERTY = "indoortopo/rank"

#: Rank of each styled output (the style keys of :mod:`.styles`).
RANKS = {
    "steps": 0, "nodes": 0, "connectors": 0,
    "route": 1, "alternatives": 1, "building_route": 1,
    "segments": 2, "links": 2,
    "adjacency": 3,
    "doors": 4,
    "hotspots": 6,
    "rooms": 7, "components": 7,
}

#: Rank by geometry for the outputs without a style of their own.
_BY_GEOMETRY = {QgsWkbTypes.PointGeometry: 0, QgsWkbTypes.LineGeometry: 3,
                QgsWkbTypes.PolygonGeometry: 7, QgsWkbTypes.NullGeometry: -1}
RASTER_RANK = 9

# QGIS does not own post-processor objects: keep the recent ones alive.
_KEEP = []


def rank_of(layer, style=None):
    """The rank of a result layer: by its style key, else by geometry (tables -1: on top, not drawn)."""
    if style in RANKS:
        return RANKS[style]
    if layer.type() == QgsMapLayerType.RasterLayer:
        return RASTER_RANK
    if layer.type() == QgsMapLayerType.VectorLayer:
        return _BY_GEOMETRY.get(layer.geometryType())
    return None


def _rank(node):
    """Rank of a layer-tree node that holds a ranked result, else None."""
    if not isinstance(node, QgsLayerTreeLayer) or node.layer() is None:
        return None
    value = node.layer().customProperty(PROPERTY)
    try:
        return None if value is None else int(value)
    except (TypeError, ValueError):
        return None


def place(layer, project, rank):
    """Tag ``layer`` with ``rank`` and move it to its place among the results around it."""
    if rank is None or project is None:
        return
    layer.setCustomProperty(PROPERTY, int(rank))
    node = project.layerTreeRoot().findLayer(layer.id())
    if node is None:
        return
    parent = node.parent()
    kids = parent.children()
    i = next(k for k, n in enumerate(kids) if isinstance(n, QgsLayerTreeLayer)
             and n.layerId() == layer.id())
    lo = i
    while lo > 0 and _rank(kids[lo - 1]) is not None:
        lo -= 1
    hi = i
    while hi + 1 < len(kids) and _rank(kids[hi + 1]) is not None:
        hi += 1
    pos = next((j for j in range(lo, hi + 1) if j != i and _rank(kids[j]) >= rank), hi + 1)
    if pos in (i, i + 1):
        return  # already in place
    parent.insertChildNode(pos, node.clone())
    parent.removeChildNode(node)


class OrderPostProcessor(QgsProcessingLayerPostProcessorInterface):
    """Optionally style a loaded result (``func(layer)``), then place it by its rank."""

    def __init__(self, func=None, style=None):
        super().__init__()
        self.func = func
        self.style = style

    def postProcessLayer(self, layer, context, feedback):  # noqa: N802
        if layer is None or not layer.isValid():
            return
        if self.func is not None and layer.type() == QgsMapLayerType.VectorLayer:
            self.func(layer)
            layer.setCustomProperty("indoortopo/style", self.style)
            layer.triggerRepaint()
        place(layer, context.project(), rank_of(layer, self.style))


def keep(proc):
    """Keep ``proc`` alive while QGIS may still call it (the last 100 are kept)."""
    _KEEP.append(proc)
    del _KEEP[:-100]
    return proc


def attach_all(context):
    """Give every output that will be loaded and has no post-processor an ordering one."""
    for dest in context.layersToLoadOnCompletion():
        details = context.layerToLoadOnCompletionDetails(dest)
        if details.postProcessor() is None:
            details.setPostProcessor(keep(OrderPostProcessor()))
