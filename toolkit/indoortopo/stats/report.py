"""The HTML hotspot report and map exports of a :class:`indoortopo.stats.HotspotResult`.

:func:`render_report` makes one self-contained HTML page (no scripts, no
external files: the figures are PNGs embedded as ``data:`` URIs) with

* the map of rooms coloured by Gi_Bin, with the doors drawn,
* the LISA cluster map and the Moran scatter plot,
* the table of significant rooms,
* the global statistics (Moran's I, Geary's C) with their interpretation in
  plain words,
* the method and parameters, and the input provenance (files, CRS, counts),
* with a grid comparison, the grid Gi* map beside the room map.

:func:`write_report` writes it; :func:`save_maps` exports the maps as PNG or
PDF for slides.  For a building (:func:`indoortopo.stats.building_hotspots`),
:func:`render_building_report` / :func:`write_building_report` make one page
with a section per floor (its Gi* map, counts and hot and cold rooms) and a
building-wide section (totals per floor, Moran's I over the whole building,
the weights and how many neighbour pairs are vertical).  Figures are drawn with matplotlib's object API (no
``pyplot``, so no global backend is touched, e.g. inside QGIS).
"""

import base64
import datetime
import html
import io as _bio
import os
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection, PatchCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, PathPatch
from matplotlib.path import Path as MplPath

from .. import __version__
from ..io import atomic_output, check_output_path, write_text
from ..errors import ArgumentError, OutputPathError

__all__ = ["GI_COLOURS", "LISA_COLOURS", "gi_map_figure", "lisa_map_figure",
           "moran_scatter_figure", "maps_figure", "render_report", "write_report", "save_maps",
           "check_report_path", "check_maps_path", "render_building_report",
           "write_building_report", "neighbour_pairs", "FLOOR_TABLE_COLUMNS"]

#: Gi_Bin -> (colour, legend label), the usual red/blue diverging scheme.
GI_COLOURS = {
    3: ("#d62f27", "Hot spot, 99 % confidence"),
    2: ("#ed7551", "Hot spot, 95 %"),
    1: ("#fab984", "Hot spot, 90 %"),
    0: ("#f0f0f0", "Not significant"),
    -1: ("#c0ccbe", "Cold spot, 90 %"),
    -2: ("#849eba", "Cold spot, 95 %"),
    -3: ("#4575b5", "Cold spot, 99 %"),
}

#: LISA cluster -> (colour, legend label), GeoDa's colours.
LISA_COLOURS = {
    "HH": ("#d7191c", "High-High (hot cluster)"),
    "LL": ("#2c7bb6", "Low-Low (cold cluster)"),
    "HL": ("#fdae61", "High-Low (busy outlier)"),
    "LH": ("#abd9e9", "Low-High (quiet outlier)"),
    "ns": ("#f0f0f0", "Not significant"),
    "island": ("#bdbdbd", "Island (no neighbour)"),
}


# ---------------------------------------------------------------- drawing


def _ring(coords):
    xy = np.asarray(coords)[:, :2]
    codes = np.full(len(xy), MplPath.LINETO, dtype=MplPath.code_type)
    codes[0] = MplPath.MOVETO
    codes[-1] = MplPath.CLOSEPOLY
    return xy, codes


def _polygon_path(geom):
    parts = getattr(geom, "geoms", [geom])
    verts, codes = [], []
    for poly in parts:
        for ring in [poly.exterior, *poly.interiors]:
            v, c = _ring(ring.coords)
            verts.append(v)
            codes.append(c)
    return MplPath(np.concatenate(verts), np.concatenate(codes))


def _draw_polygons(ax, geoms, colours, *, edge="#555555", lw=0.4):
    patches = [PathPatch(_polygon_path(g)) for g in geoms]
    pc = PatchCollection(patches, facecolors=colours, edgecolors=edge, linewidths=lw)
    ax.add_collection(pc)


def _draw_doors(ax, doors):
    if doors is None or not len(doors):
        return False
    segs = [np.asarray(g.coords)[:, :2] for g in doors.geometry if g is not None and not g.is_empty]
    ax.add_collection(LineCollection(segs, colors="#111111", linewidths=1.6))
    return True


def _frame(ax, layer, title):
    x0, y0, x1, y1 = layer.total_bounds
    pad = 0.02 * max(x1 - x0, y1 - y0, 1e-9)
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=11)
    ax.set_xticks([])
    ax.set_yticks([])


def _label_rooms(ax, layer, mask, field="room_id"):
    for geom, rid in zip(layer.geometry[mask], layer[field][mask]):
        p = geom.representative_point()
        ax.annotate(str(rid), (p.x, p.y), ha="center", va="center", fontsize=7, weight="bold")


def _legend(ax, entries, present, *, doors=False, extra=()):
    handles = [Patch(facecolor=c, edgecolor="#555555", label=lab)
               for key, (c, lab) in entries.items() if key in present]
    if doors:
        handles.append(Line2D([], [], color="#111111", lw=1.6, label="Door"))
    handles.extend(extra)
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8,
              frameon=False)


def _draw_gi(ax, result):
    _draw_gi_rooms(ax, result.layer, result.doors,
                   "Gi* hot and cold spots (rooms, door weights)"
                   if result.parameters.get("weights") == "doors" else "Gi* hot and cold spots (rooms)")


def _draw_gi_rooms(ax, lay, doors, title, *, label="room_id", extra=()):
    # rooms of ``lay`` coloured by gi_bin; the 95 %+ rooms labelled with ``label``
    bins = lay["gi_bin"].to_numpy()
    _draw_polygons(ax, lay.geometry, [GI_COLOURS[int(b)][0] for b in bins])
    has_doors = _draw_doors(ax, doors)
    _label_rooms(ax, lay, np.abs(bins) >= 2, field=label)
    _frame(ax, lay, title)
    _legend(ax, GI_COLOURS, set(range(-3, 4)), doors=has_doors, extra=extra)


def _draw_lisa(ax, result):
    lay = result.layer
    cl = lay["lisa_cl"].to_numpy()
    _draw_polygons(ax, lay.geometry, [LISA_COLOURS[str(c)][0] for c in cl])
    has_doors = _draw_doors(ax, result.doors)
    _label_rooms(ax, lay, ~np.isin(cl, ["ns", "island"]))
    _frame(ax, lay, "LISA clusters and outliers")
    _legend(ax, LISA_COLOURS, set(LISA_COLOURS) - ({"island"} if "island" not in cl else set()),
            doors=has_doors)


def _draw_grid(ax, result):
    grid = result.grid
    g = grid.layer
    _draw_polygons(ax, g.geometry, [GI_COLOURS[int(b)][0] for b in g["gi_bin"]], edge="#aaaaaa",
                   lw=0.2)
    rooms = result.layer
    segs = []
    for geom in rooms.geometry:
        for poly in getattr(geom, "geoms", [geom]):
            segs.append(np.asarray(poly.exterior.coords)[:, :2])
    ax.add_collection(LineCollection(segs, colors="#333333", linewidths=0.5))
    _frame(ax, rooms, f"Gi* on a {grid.cell:g} grid (same events)")
    _legend(ax, GI_COLOURS, set(range(-3, 4)))


def _figure(width, height):
    fig = Figure(figsize=(width, height), dpi=110)
    FigureCanvasAgg(fig)
    return fig


def gi_map_figure(result):
    """Figure: rooms coloured by Gi_Bin, doors drawn, hot/cold rooms labelled with their id."""
    fig = _figure(8.5, 5.5)
    _draw_gi(fig.add_subplot(1, 1, 1), result)
    fig.tight_layout()
    return fig


def lisa_map_figure(result):
    """Figure: rooms coloured by LISA cluster class."""
    fig = _figure(8.5, 5.5)
    _draw_lisa(fig.add_subplot(1, 1, 1), result)
    fig.tight_layout()
    return fig


def moran_scatter_figure(result):
    """Figure: Moran scatter plot (standardised value against its spatial lag)."""
    lisa = result.lisa
    keep = ~np.asarray(lisa.island)
    z, lag = np.asarray(lisa.z)[keep], np.asarray(lisa.lag)[keep]
    cl = np.asarray(lisa.cluster)[keep]
    fig = _figure(5.5, 5.0)
    ax = fig.add_subplot(1, 1, 1)
    ax.axhline(0, color="#888888", lw=0.8)
    ax.axvline(0, color="#888888", lw=0.8)
    ax.scatter(z, lag, c=[LISA_COLOURS[str(c)][0] for c in cl], edgecolors="#333333",
               linewidths=0.5, s=30)
    if len(z) > 1 and np.ptp(z) > 0:
        slope = float(np.polyfit(z, lag, 1)[0])
        xs = np.array([z.min(), z.max()])
        ax.plot(xs, slope * xs, color="#d62f27", lw=1.2, label=f"slope {slope:.3f}")
        ax.legend(fontsize=8, loc="lower right")
    g = result.global_stats
    ax.set_xlabel("value (standardised)")
    ax.set_ylabel("spatial lag (mean of the neighbours)")
    ax.set_title(f"Moran scatter plot, I = {g.moran_i:.3f}", fontsize=11)
    fig.tight_layout()
    return fig


def _grid_figure(result):
    fig = _figure(14, 5.5)
    _draw_gi(fig.add_subplot(1, 2, 1), result)
    _draw_grid(fig.add_subplot(1, 2, 2), result)
    fig.tight_layout()
    return fig


def maps_figure(result):
    """Figure for slides: the Gi* map and the LISA map (and the grid Gi* map) side by side."""
    n = 3 if result.grid is not None else 2
    fig = _figure(7.5 * n, 5.5)
    _draw_gi(fig.add_subplot(1, n, 1), result)
    _draw_lisa(fig.add_subplot(1, n, 2), result)
    if result.grid is not None:
        _draw_grid(fig.add_subplot(1, n, 3), result)
    fig.tight_layout()
    return fig


def _png(fig):
    buf = _bio.BytesIO()
    fig.savefig(buf, format="png")
    return base64.b64encode(buf.getvalue()).decode("ascii")


# ---------------------------------------------------------------- HTML

_CSS = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 2em auto;
       max-width: 1100px; color: #222; line-height: 1.45; padding: 0 1em; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { font-size: 1.2em; margin-top: 1.8em;
     border-bottom: 1px solid #ddd; padding-bottom: 0.2em; }
.sub { color: #666; margin-top: 0; }
img { max-width: 100%; height: auto; display: block; margin: 0.5em 0; }
table { border-collapse: collapse; font-size: 0.9em; margin: 0.5em 0; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
th { background: #f4f4f4; } td.l, th.l { text-align: left; }
.box { background: #f7f7f2; border-left: 4px solid #d62f27; padding: 0.6em 1em; }
.note { color: #8a4b00; }
.row { display: flex; flex-wrap: wrap; gap: 1em; align-items: flex-start; }
.row > div { flex: 1 1 420px; }
"""


def _e(x):
    return html.escape(str(x))


def _fmt(v, digits=3):
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        if v != v:
            return ""
        return f"{v:.{digits}g}" if abs(v) < 1e-3 and v != 0 else f"{v:.{digits}f}"
    return str(v)


def _table(rows, header, left=()):
    out = ["<table><tr>" + "".join(f'<th class="{"l" if h in left else ""}">{_e(h)}</th>'
                                   for h in header) + "</tr>"]
    for r in rows:
        out.append("<tr>" + "".join(f'<td class="{"l" if h in left else ""}">{_e(_fmt(v))}</td>'
                                    for h, v in zip(header, r)) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def _img(fig, alt):
    return f'<img alt="{_e(alt)}" src="data:image/png;base64,{_png(fig)}">'


def render_report(result, *, title=None):
    """The report as one self-contained HTML string (figures embedded, no scripts).

    Parameters
    ----------
    result : indoortopo.stats.HotspotResult
    title : str, optional
        Page title (default: "Indoor hotspot report").

    Returns
    -------
    str
    """
    if not hasattr(result, "global_stats") or not hasattr(result, "layer"):
        raise ArgumentError(f"result must be an indoortopo.stats.HotspotResult, got "
                            f"{type(result).__name__}")
    title = title or "Indoor hotspot report"
    g, gi, lisa, params, prov = (result.global_stats, result.gi, result.lisa, result.parameters,
                                 result.provenance)
    hot, cold = gi.hot(), gi.cold()
    counts = lisa.counts()
    when = datetime.datetime.now().strftime("%Y-%m-%d %H:%M")
    parts = [_head(title),
             f'<p class="sub">{_e(result.values.n)} rooms &middot; values: {_e(result.values.label)}'
             f" &middot; made {when} with indoortopo {_e(__version__)}</p>"]
    fdr = " after False Discovery Rate correction" if gi.fdr else ""
    summary = [f"<b>{len(hot)}</b> room(s) are hot spots with 95 % confidence or more{fdr}"
               + (f" (room {', '.join(map(str, hot))})" if len(hot) else ""),
               f"<b>{len(cold)}</b> room(s) are cold spots"
               + (f" (room {', '.join(map(str, cold))})" if len(cold) else ""),
               f"LISA: {counts['HH']} High-High, {counts['LL']} Low-Low, {counts['HL']} High-Low "
               f"and {counts['LH']} Low-High room(s) at {100 * (1 - lisa.alpha):.0f} %"]
    parts.append('<div class="box"><ul>' + "".join(f"<li>{s}</li>" for s in summary)
                 + "".join(f"<li>{_e(s)}</li>" for s in g.interpretation()) + "</ul></div>")
    for note in prov.get("notes", []):
        parts.append(f'<p class="note">Note: {_e(note)}</p>')
    if prov.get("islands"):
        parts.append(f'<p class="note">Note: room(s) {_e(", ".join(map(str, prov["islands"])))} '
                     "have no neighbour (islands); they are left out of the statistics.</p>")

    parts.append("<h2>Hot and cold spots (Getis-Ord Gi*)</h2>")
    if result.grid is not None:
        parts.append("<p>Left: rooms; right: the same Gi* on a regular grid over the same events. "
                     "A grid hot spot marks a dense patch of floor wherever the walls are; a room "
                     "hot spot marks a room that is busier than the average room, judged "
                     "together with the rooms it opens onto.</p>")
        parts.append(_img(_grid_figure(result), "Gi* map of the rooms and of a regular grid"))
    else:
        parts.append(_img(gi_map_figure(result), "Gi* map of the rooms with the doors"))
    parts.append("<p>Gi* compares the total of a room and its neighbours with what the average "
                 "room would give. Red rooms are hot spots (a busy neighbourhood), blue rooms "
                 "cold spots; the shade is the confidence (99, 95, 90 %). Labelled rooms are "
                 "significant at 95 % or more.</p>")
    parts.append("<h2>Clusters and outliers (Local Moran's I)</h2><div class=\"row\"><div>")
    parts.append(_img(lisa_map_figure(result), "LISA cluster map"))
    parts.append("</div><div>")
    parts.append(_img(moran_scatter_figure(result), "Moran scatter plot"))
    parts.append("</div></div><p>High-High: a busy room among busy rooms; Low-Low: a quiet room "
                 "among quiet rooms; High-Low: a busy room surrounded by quiet ones (an "
                 "outlier); Low-High: a quiet room among busy ones. The scatter plot shows each "
                 "room's value against the mean of its neighbours; the slope of the line is "
                 "Moran's I.</p>")

    parts.append("<h2>Significant rooms</h2>")
    sig = result.significant()
    if len(sig):
        header = list(sig.columns)
        parts.append(_table(sig.itertuples(index=False), header, left=("lisa_cl",)))
    else:
        parts.append("<p>No room is significant.</p>")

    parts.append("<h2>Global statistics</h2>")
    parts.append(_global_table(g))
    parts.append("<ul>" + "".join(f"<li>{_e(s)}</li>" for s in g.interpretation()) + "</ul>")

    parts.append("<h2>Method and parameters</h2>")
    parts.append(_table(_method_rows(params), ["parameter", "value"], left=("parameter", "value")))
    parts.append("<h2>Inputs</h2>")
    parts.append(_inputs_table(prov))
    parts.append("</body></html>\n")
    return "\n".join(parts)


def _head(title):
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{_e(title)}</title><style>{_CSS}</style></head><body>\n<h1>{_e(title)}</h1>")


def _global_table(g):
    def perm(p):
        return min(1.0, 2.0 * p) if p == p else p
    quoted = g.p_kind
    return _table(
        [("Moran's I", g.moran_i, g.moran_ei, g.moran_z, g.moran_p_norm, perm(g.moran_p_sim)),
         ("Geary's C", g.geary_c, g.geary_ec, g.geary_z, g.geary_p_norm, perm(g.geary_p_sim))],
        ["statistic", "value", "expected", "z",
         "p (normal, two-sided)" + (" - quoted" if quoted == "normal" else ""),
         "p (permutations, two-sided)" + (" - quoted" if quoted == "permutations" else "")],
        left=("statistic",))


def _inputs_table(prov):
    return _table([(k, ", ".join(map(str, v)) if isinstance(v, (list, tuple)) else v)
                   for k, v in prov.items() if k != "notes"],
                  ["input", "value"], left=("input", "value"))


def _method_rows(params):
    return [
        ("values", params.get("values")),
        ("weights", params.get("weights") + (f" (distance {params['distance']:g})"
                                              if params.get("distance") is not None else "")
         + (f" (k = {params['k']})" if params.get("k") is not None else "")),
        ("weights detail", params.get("weights_detail")),
        ("transform (LISA, Moran, Geary)", {"r": "row-standardised", "b": "binary"}.get(
            params.get("transform"), params.get("transform"))),
        ("Gi*", "binary weights with the room itself included (star); z from esda"),
        ("permutations", params.get("permutations")),
        ("seed", params.get("seed")),
        ("p-value for Gi_Bin and the interpretation",
         "conditional permutations, two-sided (2 x pseudo p)"
         if params.get("p_values") == "permutation"
         else "normal, from the z-score, two-sided (as ArcGIS Gi_Bin)"),
        ("False Discovery Rate", "Benjamini-Hochberg" if params.get("fdr") else "no"),
        ("significance level (LISA, interpretation)", params.get("alpha")),
        ("grid comparison cell", params.get("grid")),
        ("esda / libpysal", f"{params.get('esda')} / {params.get('libpysal')}"),
    ]


def check_report_path(path):
    """Validate an HTML report path (``.html``/``.htm``) before any work; returns it."""
    return check_output_path(path, "html")


def check_maps_path(path):
    """Validate a map export path (``.png``/``.pdf``) before any work; returns it."""
    try:
        suffix = Path(os.fspath(path)).suffix.lower()
    except TypeError:
        raise ArgumentError(f"map export path must be a str or os.PathLike, got {path!r}") from None
    if suffix not in (".png", ".pdf"):
        raise OutputPathError(f"map export {path} must end in .png or .pdf")
    return check_output_path(path, suffix[1:])


def write_report(result, path, *, title=None):
    """Write :func:`render_report` to ``path`` (``.html``) atomically; returns the path."""
    p = check_report_path(path)
    text = render_report(result, title=title)
    return write_text(p, text, kind="html")


def save_maps(result, path, *, dpi=200):
    """Export the maps (:func:`maps_figure`) as ``.png`` or ``.pdf`` for slides; returns the path."""
    p = check_maps_path(path)
    fig = maps_figure(result)
    with atomic_output(p, p.suffix.lower()[1:]) as tmp:
        fig.savefig(tmp, dpi=dpi, format=p.suffix.lower()[1:])
    return p


# ---------------------------------------------------------------- buildings

#: Columns of a floor's table of hot and cold rooms in the building report (those present).
FLOOR_TABLE_COLUMNS = ("room_key", "room_id", "value", "n_events", "gi_z", "gi_p", "gi_bin",
                       "lisa_cl")


def _check_building_result(result):
    lay = getattr(result, "layer", None)
    params = getattr(result, "parameters", None)
    if (not hasattr(result, "global_stats") or not hasattr(result, "weights")
            or not isinstance(params, dict) or "floors" not in params
            or "floor" not in getattr(lay, "columns", ())):
        raise ArgumentError(
            "result must be the HotspotResult of indoortopo.stats.building_hotspots (rooms with "
            f"a floor column), got {type(result).__name__}"
            + ("" if not hasattr(result, "global_stats") else
               " of one floor; write_report makes the report of one floor"))


def _check_brooms(brooms, floors):
    layers = getattr(brooms, "layers", None)
    building = getattr(brooms, "building", None)
    if not isinstance(layers, dict) or building is None or not hasattr(brooms, "vertical"):
        raise ArgumentError(f"brooms must be the indoortopo.building.BuildingRooms the hotspots "
                            f"were computed on, got {type(brooms).__name__}")
    ids = [f.id for f in building.floors]
    if ids != list(floors):
        raise ArgumentError(f"brooms has the floors {', '.join(ids)} but the result the floors "
                            f"{', '.join(map(str, floors))}; pass the BuildingRooms the hotspots "
                            "were computed on")


def _room_keys(lay):
    if "room_key" in lay.columns:
        return lay["room_key"].astype(str).to_numpy()
    own = lay["floor_room"] if "floor_room" in lay.columns else lay["room_id"]
    return np.array([f"{f}:{r}" for f, r in zip(lay["floor"], own)], dtype=object)


def neighbour_pairs(result):
    """The neighbouring rooms of a building hotspot result, and which pairs are vertical.

    Parameters
    ----------
    result : indoortopo.stats.HotspotResult
        From :func:`indoortopo.stats.building_hotspots`.

    Returns
    -------
    pandas.DataFrame
        One row per unordered pair of neighbours in ``result.weights`` (the
        weights Gi*, LISA and Moran's I used): ``room_a`` < ``room_b``
        (building room numbers, the layer's ``room_id``), ``room_key_a``,
        ``room_key_b`` (``"F1:12"``), ``floor_a``, ``floor_b`` and
        ``vertical`` (the rooms are on different floors: a stairs, elevator or
        ramp joins them).

    Raises
    ------
    ArgumentError
        ``result`` is not from :func:`~indoortopo.stats.building_hotspots`.
    """
    import pandas as pd

    _check_building_result(result)
    lay = result.layer
    floor_of = dict(zip(lay["room_id"].tolist(), lay["floor"].astype(str).tolist()))
    key_of = dict(zip(lay["room_id"].tolist(), _room_keys(lay).tolist()))
    pairs = sorted({(min(i, j), max(i, j)) for i, nbrs in result.weights.neighbors.items()
                    for j in nbrs if i != j})
    a = [p[0] for p in pairs]
    b = [p[1] for p in pairs]
    fa, fb = [floor_of[i] for i in a], [floor_of[j] for j in b]
    return pd.DataFrame({
        "room_a": np.array(a, dtype=np.int64), "room_b": np.array(b, dtype=np.int64),
        "room_key_a": [key_of[i] for i in a], "room_key_b": [key_of[j] for j in b],
        "floor_a": fa, "floor_b": fb,
        "vertical": np.array([x != y for x, y in zip(fa, fb)], dtype=bool)})


def _on_floor(layer, floor):
    if layer is None or not len(layer) or "floor" not in layer.columns:
        return None
    return layer[layer["floor"].astype(str) == str(floor)]


def _floor_figure(result, floor, brooms):
    lay = result.layer[result.layer["floor"].astype(str) == str(floor)]
    doors = conns = None
    if brooms is not None:
        doors = _on_floor(brooms.layers.get("doors"), floor)
        conns = _on_floor(brooms.layers.get("connectors"), floor)
    fig = _figure(8.5, 5.5)
    ax = fig.add_subplot(1, 1, 1)
    extra = []
    if conns is not None and len(conns):
        pts = [g.representative_point() for g in conns.geometry]
        ax.scatter([p.x for p in pts], [p.y for p in pts], marker="^", s=45, c="#111111",
                   zorder=3)
        for p, cid in zip(pts, conns["connector"]):
            ax.annotate(str(cid), (p.x, p.y), xytext=(4, 4), textcoords="offset points",
                        fontsize=7, zorder=4)
        extra.append(Line2D([], [], marker="^", color="#111111", lw=0, markersize=7,
                            label="Connector (stairs, elevator, ramp)"))
    weights = result.parameters.get("weights")
    what = ("door and connector weights" if weights == "doors" and result.parameters.get("vertical")
            else f"{weights} weights")
    _draw_gi_rooms(ax, lay, doors, f"Floor {floor}: Gi* hot and cold spots ({what})",
                   label="floor_room" if "floor_room" in lay.columns else "room_id", extra=extra)
    fig.tight_layout()
    return fig


def _floor_heading(lay, floor):
    bits = []
    if len(lay) and "level" in lay.columns:
        bits.append(f"level {int(lay['level'].iloc[0])}")
    if len(lay) and "elevation" in lay.columns:
        bits.append(f"elevation {float(lay['elevation'].iloc[0]):g} m")
    return f"Floor {floor}" + (f" ({', '.join(bits)})" if bits else "")


def render_building_report(result, *, brooms=None, title=None):
    """The building hotspot report as one self-contained HTML string.

    A building-wide section (``<section class="building">``: totals per
    floor, Moran's I and Geary's C over the whole building with the Moran
    scatter plot, the weights used and how many neighbour pairs are
    vertical), one section per floor (``<section class="floor"
    data-floor="F1">``: the map of the floor's rooms coloured by Gi_Bin with
    the doors and connectors, the counts, the table of its hot and cold
    rooms), then the method and the inputs.  Figures are embedded PNGs; the
    page has no scripts and loads nothing.

    Parameters
    ----------
    result : indoortopo.stats.HotspotResult
        From :func:`indoortopo.stats.building_hotspots`.
    brooms : indoortopo.building.BuildingRooms, optional
        The rooms the hotspots were computed on: the maps then show the
        doors and the connectors, and the vertical pairs name their
        connector.
    title : str, optional
        Page title (default: "Indoor hotspot report: <building name>").

    Returns
    -------
    str

    Raises
    ------
    ArgumentError
        ``result`` is not from :func:`~indoortopo.stats.building_hotspots`,
        or ``brooms`` has other floors.

    Notes
    -----
    A floor's hot and cold rooms are those with ``|gi_bin| >= 2`` (95 %
    confidence or more), as counted by
    :func:`indoortopo.stats.floor_summary`.  Room keys (``"F1:12"``) are
    the floor id and the room's id on its floor (the number on the map);
    ``room_id`` is the room's building-wide number.
    """
    from .building import floor_summary  # lazy: building loads routing; only building reports need it

    _check_building_result(result)
    params, prov, g, gi, lisa = (result.parameters, result.provenance, result.global_stats,
                                 result.gi, result.lisa)
    floors = [str(f) for f in params["floors"]]
    if brooms is not None:
        _check_brooms(brooms, floors)
    name = getattr(getattr(brooms, "building", None), "name", None)
    title = title or (f"Indoor hotspot report: {name}" if name else "Indoor hotspot report: building")
    lay = result.layer
    keys = _room_keys(lay)
    key_of = dict(zip(lay["room_id"].tolist(), keys.tolist()))
    pairs = neighbour_pairs(result)
    n_pairs, n_vert = int(len(pairs)), int(pairs["vertical"].sum())
    totals = floor_summary(result).set_index("floor")
    has_events = "n_events" in lay.columns
    on = {f: lay[lay["floor"].astype(str) == f] for f in floors}
    when = datetime.datetime.now().strftime("%Y-%m-%d %H:%M")
    fdr = " after False Discovery Rate correction" if gi.fdr else ""
    vertical_on = bool(params.get("vertical")) and params.get("weights") == "doors"

    parts = [_head(title),
             f'<p class="sub">{len(lay)} rooms on {len(floors)} floor(s) &middot; values: '
             f"{_e(result.values.label)} &middot; made {when} with indoortopo {_e(__version__)}</p>"]
    hot_keys = [key_of[i] for i in gi.hot()]
    cold_keys = [key_of[i] for i in gi.cold()]
    summary = [f"<b>{len(hot_keys)}</b> room(s) are hot spots with 95 % confidence or more{fdr}"
               + (f" ({_e(', '.join(hot_keys))})" if hot_keys else ""),
               f"<b>{len(cold_keys)}</b> room(s) are cold spots"
               + (f" ({_e(', '.join(cold_keys))})" if cold_keys else "")]
    if vertical_on:
        summary.append(f"<b>{n_vert}</b> of the {n_pairs} neighbour pairs are vertical (rooms "
                       "joined by stairs, elevators or ramps)")
    else:
        summary.append(f"neighbours only on one floor ({n_pairs} pairs, {n_vert} vertical)")
    parts.append('<div class="box"><ul>' + "".join(f"<li>{s}</li>" for s in summary)
                 + "".join(f"<li>{_e(s)}</li>" for s in g.interpretation()) + "</ul></div>")
    for note in prov.get("notes", []):
        parts.append(f'<p class="note">Note: {_e(note)}</p>')
    if prov.get("islands"):
        isl = ", ".join(key_of.get(int(i), str(i)) for i in prov["islands"])
        parts.append(f'<p class="note">Note: room(s) {_e(isl)} have no neighbour (islands); they '
                     "are left out of the statistics.</p>")
    parts.append("<p>Contents: " + " &middot; ".join(
        ['<a href="#building">Whole building</a>']
        + [f'<a href="#floor-{i + 1}">Floor {_e(f)}</a>' for i, f in enumerate(floors)]
        + ['<a href="#method">Method and parameters</a>']) + "</p>")

    # ---- the whole building
    parts.append('<section class="building" id="building">\n<h2>Whole building</h2>')
    parts.append("<h3>Totals per floor</h3>")
    header = ["floor", "level", "rooms"] + (["events"] if has_events else []) + [
        "hot spots", "cold spots", "mean value"]
    rows = []
    for f in floors + ["building"]:
        sub = lay if f == "building" else on[f]
        t = totals.loc[f] if f in totals.index else None
        level = int(sub["level"].iloc[0]) if f != "building" and len(sub) and "level" in sub else None
        row = [f, level, int(t["rooms"]) if t is not None else 0]
        if has_events:
            row.append(int(sub["n_events"].sum()))
        row += [int(t["hot"]) if t is not None else 0, int(t["cold"]) if t is not None else 0,
                float(t["mean_value"]) if t is not None else None]
        rows.append(row)
    parts.append(_table(rows, header, left=("floor",)))
    parts.append("<p>Hot and cold spots: rooms with Gi_Bin &ge; 2 or &le; -2 (95 % confidence or "
                 "more). Events: the events counted in the floor's rooms.</p>")

    parts.append("<h3>Global autocorrelation over the whole building</h3>")
    parts.append(f"<p>Moran's I and Geary's C over all {g.n} rooms of all floors together, with "
                 "the weights below" + (": rooms joined by a connector count as neighbours like "
                                        "rooms joined by a door" if vertical_on else "") + ".</p>")
    parts.append(_global_table(g))
    parts.append("<ul>" + "".join(f"<li>{_e(s)}</li>" for s in g.interpretation()) + "</ul>")
    parts.append(_img(moran_scatter_figure(result), "Moran scatter plot of the whole building"))
    counts = lisa.counts()
    parts.append(f"<p>LISA over the building: {counts['HH']} High-High, {counts['LL']} Low-Low, "
                 f"{counts['HL']} High-Low and {counts['LH']} Low-High room(s) at "
                 f"{100 * (1 - lisa.alpha):.0f} %.</p>")

    parts.append("<h3>Weights</h3>")
    weights = params.get("weights")
    if weights != "doors":
        vtext = f"not used: {weights} weights stay on one floor"
    elif params.get("vertical"):
        vtext = "on: rooms joined by stairs, elevators or ramps are neighbours"
    else:
        vtext = "off: neighbours only through doors on one floor"
    parts.append(_table([
        ("weights", f"{weights} ({params.get('weights_detail')})"),
        ("vertical adjacency", vtext),
        ("neighbour pairs", n_pairs),
        ("pairs on one floor", n_pairs - n_vert),
        ("vertical pairs (between floors)", n_vert),
        ("transform (LISA, Moran, Geary)", {"r": "row-standardised", "b": "binary"}.get(
            params.get("transform"), params.get("transform"))),
        ("Gi*", "binary weights with the room itself included (star)"),
    ], ["weights", "value"], left=("weights", "value")))
    if n_vert:
        vert = pairs[pairs["vertical"]]
        header = ["room_key_a", "room_key_b", "room_a", "room_b"]
        rows = [list(r) for r in vert[header].itertuples(index=False)]
        if brooms is not None:
            own = dict(zip(lay["room_id"].tolist(), (lay["floor_room"] if "floor_room" in lay
                                                     else lay["room_id"]).tolist()))
            via = {}
            for v in brooms.vertical:
                for k in ((v["floor_a"], v["room_a"], v["floor_b"], v["room_b"]),
                          (v["floor_b"], v["room_b"], v["floor_a"], v["room_a"])):
                    via.setdefault(tuple(map(str, k)), []).append(f"{v['connector']} ({v['kind']})")
            header = header + ["connector"]
            for r, (a, b, fa, fb) in zip(rows, vert[["room_a", "room_b", "floor_a", "floor_b"]]
                                         .itertuples(index=False)):
                r.append(", ".join(via.get((fa, str(own[a]), fb, str(own[b])), [])))
        parts.append("<p>Vertical neighbour pairs:</p>")
        parts.append(_table(rows, header, left=("room_key_a", "room_key_b", "connector")))

    parts.append("</section>")

    # ---- one section per floor
    cols = [c for c in FLOOR_TABLE_COLUMNS if c in lay.columns]
    for i, f in enumerate(floors):
        sub = on[f]
        parts.append(f'<section class="floor" id="floor-{i + 1}" data-floor="{_e(f)}">\n'
                     f"<h2>{_e(_floor_heading(sub, f))}</h2>")
        t = totals.loc[f] if f in totals.index else None
        head = ["rooms"] + (["events"] if has_events else []) + ["hot spots", "cold spots",
                                                                 "mean value"]
        row = [len(sub)] + ([int(sub["n_events"].sum())] if has_events else []) + [
            int((sub["gi_bin"] >= 2).sum()), int((sub["gi_bin"] <= -2).sum()),
            float(t["mean_value"]) if t is not None else None]
        parts.append(_table([row], head))
        if not len(sub):
            parts.append("<p>This floor has no rooms.</p></section>")
            continue
        parts.append(_img(_floor_figure(result, f, brooms), f"Gi* map of floor {f}"))
        parts.append("<p>Red rooms are hot spots, blue rooms cold spots, judged with their "
                     "neighbours" + (" on this floor and, through the connectors, on the other "
                                     "floors" if vertical_on else "")
                     + "; the shade is the confidence (99, 95, 90 %). Labelled rooms (their id on "
                     "the floor) are significant at 95 % or more.</p>")
        parts.append(f"<h3>Hot and cold rooms on floor {_e(f)}</h3>")
        sig = sub.loc[sub["gi_bin"].abs() >= 2, cols].sort_values("gi_z", ascending=False)
        if len(sig):
            parts.append(_table(sig.itertuples(index=False), cols, left=("room_key", "lisa_cl")))
        else:
            parts.append("<p>No room on this floor is a hot or cold spot with 95 % confidence.</p>")
        parts.append("</section>")

    parts.append('<h2 id="method">Method and parameters</h2>')
    parts.append(_table(_method_rows(params) + [("floors", ", ".join(floors))],
                        ["parameter", "value"], left=("parameter", "value")))
    parts.append("<h2>Inputs</h2>")
    parts.append(_inputs_table({k: v for k, v in prov.items() if k != "islands"}))
    parts.append("</body></html>\n")
    return "\n".join(parts)


def write_building_report(result, path, *, brooms=None, title=None):
    """Write :func:`render_building_report` to ``path`` (``.html``) atomically.

    Parameters
    ----------
    result : indoortopo.stats.HotspotResult
        From :func:`indoortopo.stats.building_hotspots`.
    path : str or os.PathLike
        ``.html`` or ``.htm`` file in an existing, writable folder.
    brooms : indoortopo.building.BuildingRooms, optional
        The rooms the hotspots were computed on (doors and connectors on
        the maps, connector names of the vertical pairs).
    title : str, optional

    Returns
    -------
    pathlib.Path

    Raises
    ------
    OutputPathError
        Bad path (checked before the report is made); nothing is written.
    ArgumentError
        As for :func:`render_building_report`.

    Examples
    --------
    >>> from indoortopo.building import building_rooms  # doctest: +SKIP
    >>> from indoortopo.stats import building_hotspots  # doctest: +SKIP
    >>> brooms = building_rooms(building)  # doctest: +SKIP
    >>> hs = building_hotspots(brooms, events, permutations=999)  # doctest: +SKIP
    >>> write_building_report(hs, "building_hot.html", brooms=brooms)  # doctest: +SKIP
    """
    p = check_report_path(path)
    text = render_building_report(result, brooms=brooms, title=title)
    return write_text(p, text, kind="html")
