"""HTML report of a trained room classifier (one self-contained file).

The page holds the cross-validated scores, the baselines, the per-room table
and three embedded PNG figures: the confusion matrix (rows normalised), a
map of the rooms coloured by their recall with the misclassified
fingerprints, and the baselines compared with the room classifier.

Examples
--------
>>> html = report_html(result)               # doctest: +SKIP
>>> write_report(result, "report.html")      # doctest: +SKIP
"""

import base64
import html
import io as _bytes_io
import math

import numpy as np

from .. import io
from .training import TrainingResult
from ..errors import ArgumentError

__all__ = ["report_html", "write_report", "figures"]


def _figure(width, height):
    from matplotlib.figure import Figure
    return Figure(figsize=(width, height), dpi=100, layout="constrained") if _has_layout() \
        else Figure(figsize=(width, height), dpi=100, constrained_layout=True)


def _has_layout():
    import matplotlib
    major, minor = (int(v) for v in matplotlib.__version__.split(".")[:2])
    return (major, minor) >= (3, 6)


def _png(fig):
    buf = _bytes_io.BytesIO()
    fig.savefig(buf, format="png")
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _confusion_figure(scores):
    conf = np.asarray(scores.confusion, dtype=float)
    k = len(scores.classes)
    norm = conf / np.maximum(conf.sum(axis=1, keepdims=True), 1)
    size = min(12.0, max(4.0, 0.28 * k + 2))
    fig = _figure(size + 1, size)
    ax = fig.subplots()
    im = ax.imshow(norm, cmap="Blues", vmin=0, vmax=1)
    ticks = np.arange(k)
    step = max(1, int(math.ceil(k / 40)))
    ax.set_xticks(ticks[::step])
    ax.set_yticks(ticks[::step])
    ax.set_xticklabels([str(c) for c in scores.classes[::step]], rotation=90, fontsize=7)
    ax.set_yticklabels([str(c) for c in scores.classes[::step]], fontsize=7)
    ax.set_xlabel("predicted room")
    ax.set_ylabel("true room")
    ax.set_title("Confusion matrix (share of each true room)")
    fig.colorbar(im, ax=ax, shrink=0.8)
    return fig


def _polygon_paths(geom):
    from matplotlib.path import Path
    from shapely.geometry.polygon import orient
    polys = getattr(geom, "geoms", [geom])
    paths = []
    for p in polys:
        p = orient(p, 1.0)
        rings = [np.asarray(p.exterior.coords)] + [np.asarray(r.coords) for r in p.interiors]
        paths.append(Path.make_compound_path(*[Path(r, closed=True) for r in rings]))
    return paths


def _map_figure(result):
    from matplotlib.collections import PathCollection
    from matplotlib import colormaps
    rooms = result.labelled.rooms.rooms
    recall = result.scores.per_room.set_index("room_id")["recall"]
    cmap = colormaps["RdYlGn"]
    x0, y0, x1, y1 = rooms.total_bounds
    aspect = (y1 - y0) / max(x1 - x0, 1e-12)
    w = 9.0
    fig = _figure(w, max(3.0, min(12.0, w * aspect)) + 0.8)
    ax = fig.subplots()
    paths, colors = [], []
    for rid, geom in zip(rooms["room_id"], rooms.geometry):
        r = recall.get(rid, np.nan)
        for p in _polygon_paths(geom):
            paths.append(p)
            colors.append((0.85, 0.85, 0.85, 1.0) if not np.isfinite(r) else cmap(float(r)))
    ax.add_collection(PathCollection(paths, facecolors=colors, edgecolors="k", linewidths=0.5))
    for rid, pt in zip(rooms["room_id"], rooms.geometry.representative_point()):
        r = recall.get(rid, np.nan)
        ax.annotate(f"{rid}\n{100 * r:.0f}%" if np.isfinite(r) else f"{rid}\n-", (pt.x, pt.y),
                    ha="center", va="center", fontsize=6)
    xy = np.asarray(result.labelled.fingerprints.xy)
    wrong = result.cv_room != result.labelled.room
    ax.scatter(xy[~wrong, 0], xy[~wrong, 1], s=2, c="0.3", linewidths=0, label="right room")
    ax.scatter(xy[wrong, 0], xy[wrong, 1], s=6, c="m", linewidths=0, label="wrong room")
    out = result.labelled.outside
    if len(out) and out.xy is not None:
        ax.scatter(out.xy[:, 0], out.xy[:, 1], s=10, marker="x", c="k", label="outside every room")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.ticklabel_format(useOffset=False, style="plain")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.06), ncol=3, fontsize=7, frameon=False)
    ax.set_title("Recall per room (cross-validated) and misclassified fingerprints")
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    fig.colorbar(ScalarMappable(norm=Normalize(0, 1), cmap=cmap), ax=ax, shrink=0.7, label="recall")
    return fig


def _baseline_figure(result):
    names = ["room classifier"] + [f"baseline: {b.name}" for b in result.baselines.values()]
    acc = [result.scores.accuracy] + [b.accuracy for b in result.baselines.values()]
    room = [result.scores.accuracy] + [b.room_accuracy for b in result.baselines.values()]
    fig = _figure(7, 3)
    ax = fig.subplots()
    y = np.arange(len(names))
    ax.barh(y - 0.2, acc, height=0.4, label="accuracy on own classes")
    ax.barh(y + 0.2, room, height=0.4, label="room accuracy")
    ax.set_yticks(y)
    ax.set_yticklabels(names)
    ax.set_xlim(0, 1)
    ax.invert_yaxis()
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title("Room classes against the baselines (same folds)")
    return fig


def figures(result):
    """The report's figures as base64 PNG strings: ``confusion``, ``map``, ``baselines``."""
    _check(result)
    out = {"confusion": _png(_confusion_figure(result.scores)), "map": _png(_map_figure(result))}
    if result.baselines:
        out["baselines"] = _png(_baseline_figure(result))
    return out


def _check(result):
    if not isinstance(result, TrainingResult):
        raise ArgumentError(f"result must be a TrainingResult (train_room_classifier), got "
                            f"{type(result).__name__}")


def _fmt(v, pct=False):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "&ndash;"
    if isinstance(v, float):
        return f"{100 * v:.1f}&nbsp;%" if pct else f"{v:.3g}"
    return html.escape(str(v))


def _table(header, rows):
    head = "".join(f"<th>{h}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


_CSS = """body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}
table{border-collapse:collapse;margin:0.5em 0 1.5em}td,th{border:1px solid #bbb;padding:3px 8px;
text-align:right}th{background:#eee}td:first-child,th:first-child{text-align:left}
img{max-width:100%}.note{color:#555;font-size:90%}"""


def report_html(result, *, title="Room classifier report"):
    """The report of a :class:`~indoortopo.positioning.TrainingResult` as an HTML string."""
    _check(result)
    figs = figures(result)
    s, m, p = result.scores, result.model, result.parameters
    e = html.escape
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{e(title)}</title>"
             f"<style>{_CSS}</style></head><body><h1>{e(title)}</h1>"]
    parts.append(_table(["", ""], [
        ["classifier", e(f"{m.classifier} (scaling {m.scaling}, not heard = {m.not_heard:g} dBm)")],
        ["fingerprints", e(f"{p['fingerprints']}: {len(result.labelled)} in rooms, "
                           f"{len(result.labelled.outside)} outside every room")],
        ["access points", e(f"{len(m.access_points)}: " + ", ".join(m.access_points[:20])
                            + (" ..." if len(m.access_points) > 20 else ""))],
        ["rooms", e(f"{m.rooms['source']}: {len(m.rooms['room_ids'])} rooms, {len(m.classes)} with "
                    f"samples (SHA-256 {m.rooms['checksum'][:16]}...)")],
        ["validation", e(f"{p['n_splits']}-fold cross-validation grouped by {p['cv']} "
                         f"({len(np.unique(result.groups))} groups)")],
        ["versions", e(", ".join(f"{k} {v}" for k, v in m.versions.items()))],
        ["trained", e(m.created)],
    ]))
    parts.append("<h2>Cross-validated scores</h2>")
    parts.append(_table(["score", "value"], [
        ["room accuracy", _fmt(s.accuracy, True)],
        ["balanced accuracy (mean recall over rooms)", _fmt(s.balanced_accuracy, True)],
        ["errors", f"{s.n_errors} of {s.n}"],
        ["errors in a room adjacent through a door", _fmt(s.door_adjacent, True)
         + ("" if result.labelled.rooms.adjacency is not None else " (no adjacency layer)")],
    ]))
    if p["cv"] == "none":
        parts.append("<p class='note'>Plain k-fold: neighbouring samples of one survey track are on "
                     "both sides of the split, so these scores are optimistic.</p>")
    if result.baselines:
        parts.append("<h2>Baselines</h2><p class='note'>Same folds. <i>grid</i>: the same classifier "
                     "with square grid cells of the rooms' mean area as classes (room accuracy: the "
                     "predicted cell's most common room); <i>nearest</i>: the mean position of the "
                     "nearest survey fingerprints in signal space, mapped to the room it falls in.</p>")
        rows = [["room classifier", _fmt(s.accuracy, True), str(len(s.classes)), _fmt(s.accuracy, True), "&ndash;"]]
        for b in result.baselines.values():
            rows.append([e(f"{b.name}: {b.description}"), _fmt(b.accuracy, True), str(b.n_classes),
                         _fmt(b.room_accuracy, True), _fmt(b.position_error)])
        parts.append(_table(["method", "accuracy (own classes)", "classes", "room accuracy",
                             "median position error"], rows))
        parts.append(f"<img alt='baselines' src='data:image/png;base64,{figs['baselines']}'>")
    parts.append("<h2>Per-room accuracy</h2>")
    parts.append(f"<img alt='per-room accuracy map' src='data:image/png;base64,{figs['map']}'>")
    pr = s.per_room
    parts.append(_table(["room", "samples", "predicted", "precision", "recall", "F1"], [
        [str(int(r.room_id)), str(int(r.support)), str(int(r.predicted)), _fmt(float(r.precision), True),
         _fmt(float(r.recall), True), _fmt(float(r.f1), True)] for r in pr.itertuples()]))
    parts.append("<h2>Confusion matrix</h2>")
    parts.append(f"<img alt='confusion matrix' src='data:image/png;base64,{figs['confusion']}'>")
    out = result.labelled.outside
    if len(out):
        ids = ", ".join(e(str(i)) for i in out.ids[:200]) + (" ..." if len(out) > 200 else "")
        parts.append(f"<h2>Fingerprints outside every room ({len(out)})</h2><p>Left out of training: {ids}</p>")
    parts.append("</body></html>\n")
    return "\n".join(parts)


def write_report(result, path, *, title="Room classifier report"):
    """Write :func:`report_html` to ``path`` (``.html``), atomically; returns the path."""
    _check(result)
    p = io.check_output_path(path, "html")
    return io.write_text(p, report_html(result, title=title), kind="html")
