"""Default styles applied to the algorithm outputs when QGIS loads them.

Through :class:`~qgis.core.QgsProcessingLayerPostProcessorInterface`
(:class:`.layer_order.OrderPostProcessor`, which also places the layer in the
layer tree); QGIS does not own the post-processor objects, so they are kept
alive there.
"""

from qgis.core import (
    QgsCategorizedSymbolRenderer,
    QgsFillSymbol,
    QgsLineSymbol,
    QgsMarkerSymbol,
    QgsProcessingLayerPostProcessorInterface,
    QgsRendererCategory,
    QgsSingleSymbolRenderer,
    QgsWkbTypes,
)
from qgis.PyQt.QtGui import QColor

__all__ = ["attach", "STYLES", "ROUTE_COLOUR", "RANK_COLOURS", "STEP_COLOUR"]

#: Shortest path / building route: a strong blue over a white casing.
ROUTE_COLOUR = "#0050ff"
#: Alternative routes by rank (1 = the shortest), colour-blind-safe, then repeated.
RANK_COLOURS = ("#0050ff", "#ff7f00", "#00a087", "#cc79a7", "#8c564b", "#56b4e9")
#: Route guidance steps (lines, numbered at their start).
STEP_COLOUR = "#1b7837"


def _room_colour(i):
    return QColor.fromHsv((i * 137) % 360, 110, 235)


def style_rooms(layer, field="room_id"):
    """Rooms (or components): one pastel colour per id, thin dark outline."""
    idx = layer.fields().indexOf(field)
    if idx < 0:
        return
    values = sorted(v for v in layer.uniqueValues(idx) if v is not None)
    cats = []
    for i, v in enumerate(values):
        sym = QgsFillSymbol.createSimple({
            "color": _room_colour(i).name(), "outline_color": "#404040", "outline_width": "0.2"})
        cats.append(QgsRendererCategory(v, sym, str(v)))
    layer.setRenderer(QgsCategorizedSymbolRenderer(field, cats))


def style_components(layer):
    style_rooms(layer, "comp_id")


def style_doors(layer):
    """Doors: thick red lines."""
    sym = QgsLineSymbol.createSimple({"line_color": "#e31a1c", "line_width": "1.2",
                                      "capstyle": "round"})
    layer.setRenderer(QgsSingleSymbolRenderer(sym))


def style_adjacency(layer):
    """Room graph: thin dashed dark blue lines."""
    sym = QgsLineSymbol.createSimple({"line_color": "#1f3d7a", "line_width": "0.5",
                                      "line_style": "dash"})
    layer.setRenderer(QgsSingleSymbolRenderer(sym))


def style_nodes(layer):
    sym = QgsMarkerSymbol.createSimple({"name": "circle", "color": "#ff7f00", "size": "1.6",
                                        "outline_color": "#000000", "outline_width": "0.1"})
    layer.setRenderer(QgsSingleSymbolRenderer(sym))


def style_links(layer):
    sym = QgsLineSymbol.createSimple({"line_color": "#6a3d9a", "line_width": "0.3"})
    layer.setRenderer(QgsSingleSymbolRenderer(sym))


#: Gi_Bin -> (colour of a diverging blue-white-red ramp, legend label).
GI_BINS = (
    (-3, "#2166ac", "Cold spot, 99 % confidence"),
    (-2, "#67a9cf", "Cold spot, 95 % confidence"),
    (-1, "#d1e5f0", "Cold spot, 90 % confidence"),
    (0, "#f7f7f7", "Not significant"),
    (1, "#fddbc7", "Hot spot, 90 % confidence"),
    (2, "#ef8a62", "Hot spot, 95 % confidence"),
    (3, "#b2182b", "Hot spot, 99 % confidence"),
)


def style_hotspots(layer, field="gi_bin"):
    """Room hot spots: Gi_Bin -3 (blue, cold) .. 0 (white) .. +3 (red, hot)."""
    from qgis.core import QgsGradientColorRamp, QgsGradientStop

    idx = layer.fields().lookupField(field)
    if idx < 0:
        return
    name = layer.fields().at(idx).name()
    ramp = QgsGradientColorRamp(QColor(GI_BINS[0][1]), QColor(GI_BINS[-1][1]), False,
                                [QgsGradientStop((b + 3) / 6.0, QColor(c)) for b, c, _ in GI_BINS[1:-1]])
    cats = []
    for b, colour, label in GI_BINS:
        sym = QgsFillSymbol.createSimple({
            "color": colour, "outline_color": "#606060", "outline_width": "0.2"})
        cats.append(QgsRendererCategory(b, sym, f"{b:+d} {label}" if b else f"0 {label}"))
    renderer = QgsCategorizedSymbolRenderer(name, cats)
    renderer.setSourceColorRamp(ramp)
    layer.setRenderer(renderer)


def _route_symbol(colour, width=1.2):
    """A line of ``colour`` over a white casing 1 mm wider (visible on any floorplan)."""
    sym = QgsLineSymbol.createSimple({"line_color": "#ffffff", "line_width": str(width + 1.0),
                                      "capstyle": "round", "joinstyle": "round"})
    top = QgsLineSymbol.createSimple({"line_color": colour, "line_width": str(width),
                                      "capstyle": "round", "joinstyle": "round"})
    sym.appendSymbolLayer(top.symbolLayer(0).clone())
    return sym


def style_route(layer):
    """Shortest path: a thick blue line on a white casing."""
    layer.setRenderer(QgsSingleSymbolRenderer(_route_symbol(ROUTE_COLOUR)))


def style_segments(layer):
    """Route segments (rooms and doors passed): thin dark dashes over the route."""
    sym = QgsLineSymbol.createSimple({"line_color": "#202020", "line_width": "0.3",
                                      "line_style": "dash"})
    layer.setRenderer(QgsSingleSymbolRenderer(sym))


def style_alternatives(layer, field="rank"):
    """Alternative routes: one colour per rank, rank 1 (the shortest) widest and on top."""
    idx = layer.fields().indexOf(field)
    if idx < 0:
        style_route(layer)
        return
    ranks = sorted(int(v) for v in layer.uniqueValues(idx) if v is not None)
    cats = []
    for r in ranks:
        sym = _route_symbol(RANK_COLOURS[(r - 1) % len(RANK_COLOURS)], max(0.6, 1.4 - 0.2 * (r - 1)))
        for k in range(sym.symbolLayerCount()):  # draw rank 1 last (on top)
            sym.symbolLayer(k).setRenderingPass(2 * (len(ranks) - r) + k)
        cats.append(QgsRendererCategory(r, sym, f"Route {r}" + (" (shortest)" if r == 1 else "")))
    renderer = QgsCategorizedSymbolRenderer(field, cats)
    renderer.setUsingSymbolLevels(True)
    layer.setRenderer(renderer)


def style_steps(layer, field="step"):
    """Route guidance: green step lines, each numbered in a circle at its start."""
    from qgis.core import (QgsMarkerLineSymbolLayer, QgsPalLayerSettings, QgsTextBufferSettings,
                           QgsTextFormat, QgsVectorLayerSimpleLabeling)
    from qgis.PyQt.QtGui import QFont

    sym = _route_symbol(STEP_COLOUR, 1.0)
    start = QgsMarkerLineSymbolLayer()
    start.setPlacement(QgsMarkerLineSymbolLayer.FirstVertex)
    start.setSubSymbol(QgsMarkerSymbol.createSimple({
        "name": "circle", "color": "#ffffff", "outline_color": STEP_COLOUR,
        "outline_width": "0.5", "size": "4.2"}))
    sym.appendSymbolLayer(start)
    layer.setRenderer(QgsSingleSymbolRenderer(sym))
    if layer.fields().indexOf(field) < 0:
        return
    fmt = QgsTextFormat()
    font = QFont()
    font.setBold(True)
    fmt.setFont(font)
    fmt.setSize(8)
    fmt.setColor(QColor(STEP_COLOUR))
    buf = QgsTextBufferSettings()
    buf.setEnabled(True)
    buf.setSize(0.6)
    buf.setColor(QColor("#ffffff"))
    fmt.setBuffer(buf)
    pal = QgsPalLayerSettings()
    pal.fieldName = field
    pal.setFormat(fmt)
    pal.geometryGeneratorEnabled = True
    pal.geometryGeneratorType = QgsWkbTypes.PointGeometry
    pal.geometryGenerator = "start_point($geometry)"
    pal.placement = QgsPalLayerSettings.OverPoint
    layer.setLabeling(QgsVectorLayerSimpleLabeling(pal))
    layer.setLabelsEnabled(True)


def style_building_route(layer):
    """Building route: like Shortest path, or by rank when it holds alternatives."""
    if layer.fields().indexOf("rank") >= 0:
        style_alternatives(layer)
    else:
        style_route(layer)


def style_connectors(layer):
    """Stairs, elevators and ramps: gold squares with a black outline."""
    sym = QgsMarkerSymbol.createSimple({"name": "square", "color": "#ffd700", "size": "2.4",
                                        "outline_color": "#000000", "outline_width": "0.3"})
    layer.setRenderer(QgsSingleSymbolRenderer(sym))


STYLES = {
    "hotspots": style_hotspots,
    "rooms": style_rooms,
    "components": style_components,
    "doors": style_doors,
    "adjacency": style_adjacency,
    "nodes": style_nodes,
    "links": style_links,
    "route": style_route,
    "segments": style_segments,
    "alternatives": style_alternatives,
    "steps": style_steps,
    "building_route": style_building_route,
    "connectors": style_connectors,
}


def attach(context, dest_id, style):
    """Style ``dest_id`` with ``STYLES[style]`` if QGIS loads it when the algorithm ends.

    The same post-processor then places the layer in the layer tree by its rank
    (:mod:`.layer_order`), so results stack the way a map is read.
    """
    from .layer_order import OrderPostProcessor, keep

    if not context.willLoadLayerOnCompletion(dest_id):
        return
    proc = keep(OrderPostProcessor(STYLES[style], style))
    context.layerToLoadOnCompletionDetails(dest_id).setPostProcessor(proc)
