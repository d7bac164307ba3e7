"""Command line: ``indoortopo rooms|pyramid|evaluate|demo ...`` (also ``python -m indoortopo``)."""

import argparse
import importlib
import sys
import time
from pathlib import Path

from . import __version__
from .errors import ArgumentError, IndoorTopoError

__all__ = ["main"]

#: Commands that live in their own module ``_cli_<name>.py``.  Each module has
#: ``add_parser(subparsers, reading_options)``, which adds its parser and sets
#: ``run=function(args, progress)`` as a default on it.
_EXTRA_COMMANDS = ("route", "hotspots", "positioning", "guide", "building", "batch")

_READ_HELP = """\
reading the plan:
  PLAN is a GeoTIFF or any raster GDAL reads (keeps CRS and transform), a PNG,
  JPEG, BMP or PGM with a world file (.pgw, .jgw, .wld ...), a ROS map_server
  YAML, or a Moving AI .map grid.  White (grey >= 250 on 8-bit images) is
  walkable; everything else, and nodata, is blocked."""


def _reading_options(p):
    g = p.add_argument_group("reading options")
    g.add_argument("--band", type=int, metavar="N",
                   help="raster band to read (1-based); needed for rasters with 5+ bands")
    g.add_argument("--free-threshold", type=float, metavar="T",
                   help="grey value at or above which a pixel is walkable (default 250 on 8-bit data)")
    g.add_argument("--invert", action="store_true",
                   help="swap walkable and blocked (for plans drawn white on black)")
    g.add_argument("--pixel-size", type=float, metavar="METRES",
                   help="metres per pixel, for plans without georeferencing (otherwise pixel units)")
    g.add_argument("--unknown", default="auto", metavar="GREY|auto|none",
                   help="grey value of unknown (unobserved) space in a robot's scan; 'auto' (default) "
                        "takes 205 or 127/128 when they cover 1%% of an 8-bit image, 'none' reads no "
                        "unknown space; a ROS YAML uses its thresholds")
    g.add_argument("--quiet", "-q", action="store_true", help="no progress messages")


def _unknown_arg(value):
    """The --unknown value as read_floorplan's unknown= (ArgumentError naming the flag)."""
    if value in (None, "auto"):
        return "auto"
    if str(value).lower() == "none":
        return None
    try:
        grey = int(value)
    except ValueError:
        raise ArgumentError(f"--unknown must be a grey value (0-65535), 'auto' or 'none', got {value!r}") from None
    if not 0 <= grey <= 65535:
        raise ArgumentError(f"--unknown must be a grey value in 0-65535, got {grey}")
    return grey


def _parser():
    p = argparse.ArgumentParser(
        prog="indoortopo",
        description="Indoor topology from floorplan rasters: rooms, doors and the room graph, "
                    "from the contraction pyramid of the walkable space.",
        epilog="Run 'indoortopo COMMAND --help' for the options of a command.",
    )
    p.add_argument("--version", action="version", version=f"indoortopo {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    r = sub.add_parser(
        "rooms", help="rooms, doors and adjacency as GIS layers",
        description="Segment a floorplan into rooms and doors and write them as vector layers "
                    "(rooms: polygons; doors: lines across each opening; adjacency: lines between "
                    "room points through their door) in the plan's CRS.",
        epilog=_READ_HELP + "\n\noutputs:\n  OUT.gpkg writes one GeoPackage with layers rooms, doors, "
               "adjacency;\n  a .shp path or a folder writes one shapefile per layer.\n\n"
               "example:\n  indoortopo rooms floor2.tif -o floor2.gpkg --labels floor2_rooms.tif",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("plan", metavar="PLAN", help="floorplan raster")
    r.add_argument("-o", "--output", required=True, metavar="OUT",
                   help="output .gpkg, .shp or folder")
    r.add_argument("--labels", metavar="LABELS.tif", help="also write the room label raster (uint32, 0 = blocked)")
    r.add_argument("--height", metavar="HEIGHT.tif", help="also write the height map")
    r.add_argument("--degree", metavar="DEGREE.tif", help="also write the degree map")
    r.add_argument("--tree", metavar="TREE.json", help="also write the component tree (.json or .graphml)")
    r.add_argument("--method", default="merge",
                   help="room method: merge (default; joins kernels that are not rooms of their own) "
                        "or paper (one room per kernel, as published)")
    r.add_argument("--openings", action=argparse.BooleanOptionalAction, default=None,
                   help="cut wide openings between wall ends into doors: open cubicles, rooms open "
                        "along one side, doors as wide as the corridor (default: on for the merge "
                        "method on a plan in metres; --no-openings turns it off)")
    r.add_argument("--furniture", action=argparse.BooleanOptionalAction, default=None,
                   help="draw each room over its furniture: blocked pieces short in every direction "
                        "(tables, shelves, also against a wall) that touch only that room join it, so "
                        "room polygons have no holes for them (default: as --openings; "
                        "--no-furniture keeps rooms to the walkable pixels)")
    r.add_argument("--scan", action=argparse.BooleanOptionalAction, default=None,
                   help="segment the plan as a robot's scan: turned upright when its walls are off the "
                        "axes, clutter-tolerant merging, ray fragments left unassigned, no furniture "
                        "(default: on when the plan has unknown space, see --unknown; --no-scan "
                        "segments it as a drawing)")
    _reading_options(r)

    y = sub.add_parser(
        "pyramid", help="height and degree rasters, threshold components",
        description="Compute the contraction pyramid: the height of each pixel (layers it "
                    "survives = chessboard distance to the nearest wall), optionally the degree "
                    "map and the threshold-connected components of layer TAU as polygons.",
        epilog=_READ_HELP + "\n\nexample:\n  indoortopo pyramid floor2.tif -o height.tif --tau 10 "
               "--components comps.gpkg",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    y.add_argument("plan", metavar="PLAN", help="floorplan raster")
    y.add_argument("-o", "--output", required=True, metavar="HEIGHT.tif", help="height map GeoTIFF (int32)")
    y.add_argument("--degree", metavar="DEGREE.tif", help="also write the degree map (uint8)")
    y.add_argument("--tau", type=int, metavar="N", help="layer index for --components (0 = free space)")
    y.add_argument("--components", metavar="OUT.gpkg", help="polygons of the components of layer TAU")
    _reading_options(y)

    e = sub.add_parser(
        "evaluate", help="score a room label raster against a ground truth",
        description="Score a predicted room segmentation (a label raster such as the --labels "
                    "output of 'indoortopo rooms') against a ground truth: recall and precision "
                    "of Bormann et al. 2016 (per room / per segment, and pixel-weighted), greedy "
                    "one-to-one IoU matching with mean IoU and F1 at IoU >= 0.5, and counts of "
                    "over- and under-segmented rooms.  Regions of MIN_SIZE pixels or less are "
                    "ignored on both sides.",
        epilog="ground-truth formats:\n  lines   rooms white, borders drawn as dark lines "
               "(the IPA data set)\n  labels  integer label raster, 0 = not a room\n"
               "  colour  one RGB colour per room\n\nexample:\n  indoortopo evaluate "
               "rooms.tif office_a_gt_segmentation.png --gt-format lines -o scores.json",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    e.add_argument("predicted", metavar="PRED", help="predicted room label raster")
    e.add_argument("truth", metavar="GT", help="ground-truth raster")
    e.add_argument("--gt-format", default="lines", choices=("lines", "labels", "colour"),
                   help="how the ground truth is drawn (default: lines)")
    e.add_argument("--min-size", type=int, default=100, metavar="PX",
                   help="ignore regions of this many pixels or fewer (default 100)")
    e.add_argument("-o", "--output", metavar="SCORES.json", help="also write the scores as JSON")
    e.add_argument("--quiet", "-q", action="store_true", help="no progress messages")

    for name in _EXTRA_COMMANDS:
        importlib.import_module(f"{__package__}._cli_{name}").add_parser(sub, _reading_options)

    d = sub.add_parser(
        "demo", help="run the rooms job on the bundled sample floorplan",
        description="Run the rooms job on the bundled sample (a synthetic office floor, "
                    "GeoTIFF in ETRS89 / UTM 32N) and write its outputs into a folder.")
    d.add_argument("-o", "--output", default="indoortopo-demo", metavar="FOLDER",
                   help="output folder (created; default ./indoortopo-demo)")
    d.add_argument("--quiet", "-q", action="store_true", help="no progress messages")
    return p


class _Reporter:
    def __init__(self, quiet):
        self.quiet = quiet
        self.t0 = time.perf_counter()

    def __call__(self, fraction, message):
        if not self.quiet:
            print(f"[{time.perf_counter() - self.t0:6.1f} s {100 * fraction:3.0f}%] {message}",
                  file=sys.stderr, flush=True)


def _read(args):
    from .io import read_floorplan
    return read_floorplan(args.plan, band=args.band, free_threshold=args.free_threshold,
                          invert=args.invert, pixel_size=args.pixel_size,
                          unknown=_unknown_arg(getattr(args, "unknown", "auto")))


def _rooms(args, progress):
    from . import io
    from .jobs import rooms_job
    from .rooms import METHODS
    from ._validate import choice
    choice(args.method, tuple(METHODS), "--method")
    io.check_output_path(args.output, "vector")
    rasters = {k: getattr(args, k) for k in ("labels", "height", "degree") if getattr(args, k)}
    for path in rasters.values():
        io.check_output_path(path, "raster")
    if args.tree:
        io.check_output_path(args.tree, "graph")
    progress(0.0, f"reading {args.plan}")
    plan = _read(args)
    result = rooms_job(plan, method=args.method, openings=args.openings, furniture=args.furniture,
                       scan=getattr(args, "scan", None), progress=progress)
    written = io.write_layers(args.output, result.layers)
    t, crs = plan.transform, plan.crs
    if "labels" in rasters:
        written.append(io.write_raster(rasters["labels"], result.rooms.labels.astype("uint32"),
                                       transform=t, crs=crs, nodata=0))
    if "height" in rasters:
        written.append(io.write_raster(rasters["height"], result.pyramid.height, transform=t, crs=crs))
    if "degree" in rasters:
        written.append(io.write_raster(rasters["degree"], result.pyramid.degree, transform=t, crs=crs))
    if args.tree:
        written.append(io.write_graph(args.tree, result.tree))
    progress(1.0, f"{result.rooms.count} rooms, {result.rooms.doors.count} doors; wrote "
                  + ", ".join(str(w) for w in written))
    return result


def _pyramid(args, progress):
    from . import io
    from .jobs import pyramid_job
    if (args.tau is None) != (args.components is None):
        raise ArgumentError("--tau and --components go together: give both or neither")
    io.check_output_path(args.output, "raster")
    if args.degree:
        io.check_output_path(args.degree, "raster")
    if args.components:
        io.check_output_path(args.components, "vector")
    progress(0.0, f"reading {args.plan}")
    plan = _read(args)
    result = pyramid_job(plan, tau=args.tau, progress=progress)
    t, crs = plan.transform, plan.crs
    written = [io.write_raster(args.output, result.pyramid.height, transform=t, crs=crs)]
    if args.degree:
        written.append(io.write_raster(args.degree, result.pyramid.degree, transform=t, crs=crs))
    if args.components:
        written += io.write_layers(args.components, {"components": result.component_layer})
    progress(1.0, f"{result.pyramid.levels} layers; wrote " + ", ".join(str(w) for w in written))


def _evaluate(args, progress):
    from . import io
    from .evaluate import evaluate, read_truth
    if args.output:
        io.check_output_path(args.output, "json")
    progress(0.0, f"reading {args.predicted} and {args.truth}")
    pred = read_truth(args.predicted, fmt="labels")
    truth = read_truth(args.truth, fmt=args.gt_format)
    scores = evaluate(pred, truth, min_size=args.min_size)
    d = scores.as_dict()
    for k, v in d.items():
        print(f"{k:>16}  {v:.4f}" if isinstance(v, float) else f"{k:>16}  {v}")
    if args.output:
        io.write_json(args.output, d)
    progress(1.0, "done")
    return scores


def _demo(args, progress):
    from .synthetic import sample_path
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    ns = argparse.Namespace(
        plan=str(sample_path()), output=str(out / "rooms.gpkg"), labels=str(out / "room_labels.tif"),
        height=str(out / "height.tif"), degree=None, tree=str(out / "tree.json"), method="merge",
        openings=None, furniture=None, band=None, free_threshold=None, invert=False, pixel_size=None)
    result = _rooms(ns, progress)
    rooms = result.layers["rooms"]
    print(f"sample: {result.plan!r}")
    print(f"{len(rooms)} rooms ({rooms.area.sum():.1f} m2 of {result.plan.free_area:.1f} m2 free), "
          f"{result.rooms.doors.count} doors, {result.tree.n_nodes} tree nodes; outputs in {out}/")


def main(argv=None):
    """Run the command line; returns the exit status (0 ok, 2 bad input, 130 interrupted)."""
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    progress = _Reporter(args.quiet)
    try:
        run = getattr(args, "run", None) or {
            "rooms": _rooms, "pyramid": _pyramid, "evaluate": _evaluate, "demo": _demo}[args.command]
        run(args, progress)
    except IndoorTopoError as exc:
        print(f"indoortopo {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("indoortopo: interrupted; no output was left half-written", file=sys.stderr)
        return 130
    return 0
