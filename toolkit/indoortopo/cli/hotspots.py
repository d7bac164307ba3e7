"""``indoortopo hotspots``: room hot spots (Gi*), LISA and global autocorrelation."""

import sys
import warnings

from ..errors import ArgumentError
from . import options

__all__ = []

_EPILOG = """\
values:
  --events counts the points of EVENTS in each room (spatial join; points
  outside every room are reported); --weight-field counts each point with
  that field; --field analyses a numeric field of the room layer instead.
  --per-area divides by the room area (a rate per m2 in a metric CRS).

weights:
  doors     rooms joined through a door (the 'adjacency' layer that
            'indoortopo rooms' writes beside 'rooms'; the default)
  walls[:D] rooms whose polygons are at most D map units apart (default 0.5)
  knn:K     the K rooms with the nearest centroids
  --min-neighbours N (default 2): under doors or walls weights a room with
  fewer neighbours (a dead-end room, one door) also gets the rooms one more
  door away, nearest centroid first, until it has N; rooms with N or more
  doors keep exactly their door neighbours.  0 or 1: plain door contiguity.

significance:
  gi_bin (-3..3) comes from the Gi* z-score and its normal p-value (gi_p =
  gi_pnorm), with --fdr applied to those, as ArcGIS's Hot Spot Analysis does;
  --p-values permutation uses the conditional-permutation p-value instead
  (gi_p = 2 x gi_psim), which holds each room's own value fixed and tests its
  neighbours only.  With --fdr
  and permutation p-values the permutations are chosen so that a room can
  pass (an explicit --permutations too small for that is refused).

outputs:
  OUT.gpkg   layer 'hotspots': the rooms with value, gi_z, gi_p, gi_bin
             (-3..3), lisa_i, lisa_p, lisa_q, lisa_cl ... (and 'grid' with
             --grid); a .shp path or a folder writes shapefiles
  OUT_global.csv / .json   Moran's I and Geary's C (or --table PATH.csv)
  --report   self-contained HTML report; --maps PNG or PDF of the maps

example:
  indoortopo rooms floor2.tif -o floor2.gpkg
  indoortopo hotspots floor2.gpkg --events wifi_fixes.gpkg --fdr \\
      -o floor2_hot.gpkg --report floor2_hot.html --grid 2"""


def add_arguments(p):
    options.describe(
        p, "Find the rooms where many more events are found than the average room "
           "would suggest (Getis-Ord Gi*, with rooms joined through doors as "
           "neighbours), the clusters and outliers (Local Moran's I) and whether the "
           "pattern is clustered overall (Moran's I, Geary's C).", _EPILOG)
    p.add_argument("rooms", metavar="ROOMS.gpkg",
                   help="room layer (GeoPackage of 'indoortopo rooms', or a .shp / folder)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--events", metavar="EVENTS.gpkg", help="point layer of events to count per room")
    src.add_argument("--field", metavar="FIELD", help="numeric field of the room layer to analyse")
    p.add_argument("--events-layer", metavar="NAME", help="layer of a multi-layer events file")
    p.add_argument("--rooms-layer", metavar="NAME", help="room layer name (default: rooms)")
    p.add_argument("--weight-field", metavar="FIELD", help="numeric field of the events: weight of each event")
    p.add_argument("--weights", default="doors", metavar="doors|walls|knn:K",
                   help="neighbours of a room (default: doors)")
    options.min_neighbours(p)
    p.add_argument("--binary", action="store_true",
                   help="binary weights for LISA/Moran/Geary (default: row-standardised)")
    options.significance(p)
    p.add_argument("--per-area", action="store_true", help="values per m2 of room area")
    options.output(p, metavar="OUT.gpkg",
                   help="output .gpkg, a folder, or x.shp, which writes x_hotspots.shp (and "
                        "x_grid.shp with --grid)")
    p.add_argument("--table", metavar="STATS.csv",
                   help="global statistics table (a .json is written beside it)")
    p.add_argument("--report", metavar="REPORT.html", help="also write the HTML report")
    p.add_argument("--maps", metavar="MAPS.png", help="also export the maps as .png or .pdf")
    p.add_argument("--grid", type=float, metavar="CELL",
                   help="also run Gi* on a regular grid of this cell size (map units)")
    p.set_defaults(run=run)


def run(args, progress):
    from .. import io, stats  # lazy: start-up: the command's work, not its parser
    from ..stats import report  # lazy: start-up: the command's work, not its parser

    if args.grid is not None and args.events is None:
        raise ArgumentError("--grid counts events: it needs --events, not --field")
    if args.weight_field and args.events is None:
        raise ArgumentError("--weight-field is a field of the events: it needs --events")
    out = io.check_output_path(args.output, "vector")
    if args.report:
        report.check_report_path(args.report)
    if args.maps:
        report.check_maps_path(args.maps)
    progress(0.0, f"reading {args.rooms}")
    layers = stats.read_room_layers(args.rooms, layer=args.rooms_layer)
    events = None
    provenance = {"rooms_file": str(args.rooms)}
    if args.events:
        progress(0.05, f"reading {args.events}")
        events = stats.read_events(args.events, layer=args.events_layer)
        provenance["events_file"] = str(args.events)
    spec = stats.parse_weights(args.weights)
    if spec["method"] == "doors" and layers.get("adjacency") is None:
        raise ArgumentError(
            f"{args.rooms} has no 'adjacency' layer, which --weights doors needs (the rooms "
            "joined through each door, fields room_a/room_b): make the GeoPackage with "
            "'indoortopo rooms PLAN -o ROOMS.gpkg' (it writes rooms, doors and adjacency), or "
            "use --weights walls or --weights knn:K")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = stats.hotspots(
            layers, events, field=args.field, weight=args.weight_field, per_area=args.per_area,
            weights=args.weights, transform="b" if args.binary else "r",
            min_neighbours=args.min_neighbours,
            permutations=args.permutations, seed=args.seed, fdr=args.fdr, alpha=args.alpha,
            p_values=args.p_values, grid=args.grid, provenance=provenance, progress=lambda f, m: progress(0.1 + 0.7 * f, m))
    for w in caught:
        if issubclass(w.category, stats.StatsWarning):
            print(f"indoortopo hotspots: warning: {w.message}", file=sys.stderr)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    html = report.render_report(result) if args.report else None
    progress(0.85, "writing outputs")
    options.say_shapefiles(out, {"hotspots": None, **({"grid": None} if result.grid is not None else {})},
                    progress)
    written = stats.write_hotspots(result, out, table=args.table)
    if html is not None:
        p = report.check_report_path(args.report)
        written.append(io.write_text(p, html, kind="html"))
    if args.maps:
        written.append(report.save_maps(result, args.maps))
    for line in result.summary():
        print(line)
    progress(1.0, "wrote " + ", ".join(str(w) for w in written))
    return result
