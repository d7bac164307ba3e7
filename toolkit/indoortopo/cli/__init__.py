"""Command line: ``indoortopo rooms|pyramid|evaluate|demo|compile ...`` (also ``python -m indoortopo``)."""

import argparse
import importlib
import os
import sys
import time
from pathlib import Path

from .. import __version__
from ..errors import ArgumentError, IndoorTopoError, InputFileError

__all__ = ["main"]

#: Commands that live in their own module ``cli/<name>.py``.  Each module has
#: ``add_parser(subparsers, reading_options)``, which adds its parser and sets
#: ``run=function(args, progress)`` as a default on it.
_EXTRA_COMMANDS = ("route", "hotspots", "positioning", "guide", "building", "batch")

_READ_HELP = """\
reading the plan:
  PLAN is a GeoTIFF or any raster GDAL reads (keeps CRS and transform), a PNG,
  JPEG, BMP, GIF or PGM with a world file (.pgw, .jgw, .gfw, .wld ...), a ROS
  map_server YAML, or a Moving AI .map grid.  White (grey >= 250 on 8-bit
  images, >= 64250 on 16-bit, nonzero on 0/1 masks) is walkable; everything
  else, and nodata, is blocked.  A plan without a CRS gets a local frame, or
  the CRS of --crs."""


class _Formatter(argparse.HelpFormatter):
    """Shows ``--from X Y`` for options that take a fixed list of words (metavar "X Y")."""

    def _format_args(self, action, default_metavar):
        if action.nargs == "*" and isinstance(action.metavar, str) and " " in action.metavar:
            return action.metavar
        return super()._format_args(action, default_metavar)


class _RawFormatter(_Formatter, argparse.RawDescriptionHelpFormatter):
    pass


class _Parser(argparse.ArgumentParser):
    """ArgumentParser (and sub-parsers) with :class:`_Formatter`."""

    def __init__(self, *args, formatter_class=None, **kwargs):
        if formatter_class is argparse.RawDescriptionHelpFormatter:
            formatter_class = _RawFormatter
        super().__init__(*args, formatter_class=formatter_class or _Formatter, **kwargs)


def _reading_options(p, *, crs=True):
    g = p.add_argument_group("reading options")
    g.add_argument("--band", type=int, metavar="N",
                   help="raster band to read (1-based); needed for rasters with 5+ bands")
    g.add_argument("--free-threshold", type=float, metavar="T",
                   help="grey value at or above which a pixel is walkable (default 250 on 8-bit "
                        "data, 64250 on 16-bit data; 0/1 masks: nonzero is walkable)")
    g.add_argument("--invert", action="store_true",
                   help="swap walkable and blocked (for plans drawn white on black)")
    g.add_argument("--pixel-size", type=float, metavar="METRES",
                   help="metres per pixel, for plans without georeferencing (otherwise pixel units)")
    if crs:
        g.add_argument("--crs", metavar="EPSG:XXXX",
                       help="CRS of a plan that has none (e.g. a PNG with a world file but no "
                            ".prj); default: a local frame ('Local floorplan frame')")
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
    p = _Parser(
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
                   help="output .gpkg (layers rooms, doors, adjacency), a folder (rooms.shp, "
                        "doors.shp, adjacency.shp) or x.shp, which writes x_rooms.shp, "
                        "x_doors.shp and x_adjacency.shp (a shapefile holds one layer)")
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
        importlib.import_module(f"{__package__}.{name}").add_parser(sub, _reading_options)

    d = sub.add_parser(
        "demo", help="run the rooms job on the bundled sample floorplan",
        description="Run the rooms job on the bundled sample (a synthetic office floor, "
                    "GeoTIFF in ETRS89 / UTM 32N) and write its outputs into a folder.")
    d.add_argument("-o", "--output", default="indoortopo-demo", metavar="FOLDER",
                   help="output folder (created; default ./indoortopo-demo)")
    d.add_argument("--quiet", "-q", action="store_true", help="no progress messages")

    c = sub.add_parser(
        "compile", help="compile the fast kernels ahead (once per machine; later runs start at once)",
        description="Compile every numba kernel of indoortopo into numba's on-disk cache, so that "
                    "the first real command does not wait for it.  Commands compile what they need "
                    "on first use anyway (and say so); this does it ahead, in parallel worker "
                    "processes.  Kernels compiled already are skipped.",
        epilog="The cache is numba's: NUMBA_CACHE_DIR if set, otherwise __pycache__ next to the "
               "installed sources.  It stays valid until indoortopo or numba is updated.",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    c.add_argument("--processes", "-j", type=int, metavar="N",
                   help="worker processes compiling at once (default: the number of CPUs)")
    c.add_argument("--quiet", "-q", action="store_true", help="no progress messages")
    for leaf in _leaf_parsers(p):
        if any(_is_vector_output(a) for a in leaf._actions):
            leaf.add_argument("--overwrite", action="store_true",
                              help="replace an existing shapefile set or folder output (other files "
                                   "in it are kept); a GeoPackage output is always updated: the "
                                   "layers written are replaced, every other layer is kept")
    return p


# --------------------------------------------------------------------------- data safety
#: Options that name a file or folder the command writes (every command's; checked together).
_OUTPUT_DESTS = ("output", "labels", "height", "degree", "tree", "components", "rooms_output",
                 "validation", "profile", "table", "text", "json", "map", "report", "maps",
                 "counts", "merge")
#: Options (besides the positional arguments) that name a file the command reads.
_INPUT_DESTS = ("events", "rooms")
#: Commands whose --output is a folder receiving several files (not a shapefile folder).
_CONTAINER_OUTPUTS = ("batch", "demo")


def _leaf_parsers(parser):
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield parser
    for a in subs:
        for child in dict.fromkeys(a.choices.values()):
            yield from _leaf_parsers(child)


def _leaf_parser(parser, args):
    """The (sub)parser that parsed ``args``."""
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            name = getattr(args, a.dest, None)
            if name in a.choices:
                return _leaf_parser(a.choices[name], args)
    return parser


def _is_vector_output(action):
    return action.dest in _OUTPUT_DESTS and (
        str(action.metavar or "").lower().endswith(".gpkg") or ".shp" in str(action.help or ""))


def _outputs_and_inputs(args, leaf):
    """([(flag, path, kind)], [(name, path)]) of the parsed command line."""
    outputs, inputs = [], []
    for a in leaf._actions:
        value = getattr(args, a.dest, None)
        if not isinstance(value, str) or not value:
            continue
        flag = a.option_strings[-1] if a.option_strings else (a.metavar or a.dest.upper())
        if a.dest in _OUTPUT_DESTS:
            kind = ("folder" if a.dest == "output" and args.command in _CONTAINER_OUTPUTS
                    else "vector" if _is_vector_output(a) else "file")
            outputs.append((flag, value, kind))
        elif not a.option_strings or a.dest in _INPUT_DESTS:
            inputs.append((flag, value))
    if args.command == "hotspots":  # the global statistics, beside --output unless --table
        out = Path(args.output)
        table = Path(args.table) if args.table else out.with_name(
            (out.name if out.suffix.lower() not in (".gpkg", ".shp") else out.stem) + "_global.csv")
        if not args.table:
            outputs.append(("--table", str(table), "file"))
        outputs.append(("--table (.json)", str(table.with_suffix(".json")), "file"))
    if args.command == "batch":
        out = Path(args.output)
        outputs += [("--output (summary.csv)", str(out / "summary.csv"), "file"),
                    ("--output (errors.csv)", str(out / "errors.csv"), "file")]
    if args.command == "demo":
        out = Path(args.output)
        outputs = [("--output", str(out / n), "file")
                   for n in ("rooms.gpkg", "room_labels.tif", "height.tif", "tree.json")]
    return outputs, inputs


def _guard(args, parser):
    """Before any work: refuse outputs that are inputs or one another; repair interrupted runs."""
    from .. import io

    outputs, inputs = _outputs_and_inputs(args, _leaf_parser(parser, args))
    for name, path in inputs:
        try:
            os.fsencode(path).decode("utf-8")
        except UnicodeError:
            raise ArgumentError(
                f"{name}: the file name {os.fsencode(path).decode('utf-8', 'backslashreplace')} "
                "is not valid UTF-8 (GDAL and QGIS need UTF-8 file names); rename the file") from None
    if not outputs:
        return
    io.check_output_set(outputs, inputs, overwrite=bool(getattr(args, "overwrite", False)))
    for message in io.recover_outputs([path for _, path, _ in outputs]):
        print(f"indoortopo: {message}", file=sys.stderr)


class _Reporter:
    def __init__(self, quiet):
        self.quiet = quiet
        self.t0 = time.perf_counter()

    def __call__(self, fraction, message):
        if not self.quiet:
            print(f"[{time.perf_counter() - self.t0:6.1f} s {100 * fraction:3.0f}%] {message}",
                  file=sys.stderr, flush=True)


def _read(args):
    from ..io import read_floorplan
    plan = read_floorplan(args.plan, band=args.band, free_threshold=args.free_threshold,
                          invert=args.invert, pixel_size=args.pixel_size,
                          unknown=_unknown_arg(getattr(args, "unknown", "auto")))
    if getattr(args, "crs", None):
        from ..io import with_crs
        plan = with_crs(plan, args.crs, option="--crs")
    return plan


def _say_shapefiles(output, layers, progress):
    """Say which files ``-o x.shp`` writes (one shapefile per layer, named x_<layer>.shp)."""
    p = Path(output)
    if p.suffix.lower() == ".shp":
        names = ", ".join(f"{p.stem}_{key}.shp" for key in layers)
        progress(0.99, f"-o {output}: a shapefile holds one layer, so this writes {names} "
                       f"in {p.parent}")


def _raster_crs(plan):
    """The CRS of the rasters written beside the layers: the plan's, or the same local frame."""
    from ..vector import local_crs
    return local_crs(plan.crs, plan.transform)


def _rooms(args, progress):
    from .. import io
    from ..jobs import rooms_job
    from ..rooms import METHODS
    from .._validate import choice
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
    _say_shapefiles(args.output, result.layers, progress)
    written = io.write_layers(args.output, result.layers)
    t, crs = plan.transform, _raster_crs(plan)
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
    from .. import io
    from ..jobs import pyramid_job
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
    t, crs = plan.transform, _raster_crs(plan)
    written = [io.write_raster(args.output, result.pyramid.height, transform=t, crs=crs)]
    if args.degree:
        written.append(io.write_raster(args.degree, result.pyramid.degree, transform=t, crs=crs))
    if args.components:
        written += io.write_layers(args.components, {"components": result.component_layer})
    progress(1.0, f"{result.pyramid.levels} layers; wrote " + ", ".join(str(w) for w in written))


def _evaluate(args, progress):
    from .. import io
    from ..evaluate import evaluate, read_truth
    if args.output:
        io.check_output_path(args.output, "json")
    progress(0.0, f"reading {args.predicted} and {args.truth}")
    predicted = Path(args.predicted).expanduser()
    if not predicted.is_file():  # read_truth would call it the ground-truth file
        what = "is a folder" if predicted.is_dir() else "does not exist"
        raise InputFileError(f"predicted label raster PRED {predicted} {what}; give the labels "
                             "written by 'indoortopo rooms PLAN -o ROOMS.gpkg --labels PRED.tif'")
    pred = read_truth(predicted, fmt="labels")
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
    from ..synthetic import sample_path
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


def _compile_command(args, progress):
    from .. import _compile
    if args.processes is not None and args.processes < 1:
        raise ArgumentError(f"--processes must be at least 1, got {args.processes}")
    todo = _compile.cold()
    total = len(_compile.kernel_names())
    if not todo:
        progress(1.0, f"all {total} kernels are compiled already (cache: {_compile.cache_dir()})")
        return
    p = args.processes or os.cpu_count() or 1
    progress(0.0, f"compiling {len(todo)} of {total} kernels in {min(p, len(todo))} processes: "
                  f"about {_compile.estimate(todo, p):.0f} s")
    done = _compile.compile_kernels(todo, processes=p, progress=progress)
    failed = {k: v for k, v in done.items() if isinstance(v, str)}
    progress(1.0, f"compiled {len(done) - len(failed)} kernels into {_compile.cache_dir()}"
                  + (f"; {len(failed)} could not be compiled ahead and compile on first use"
                     if failed else ""))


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
            "rooms": _rooms, "pyramid": _pyramid, "evaluate": _evaluate, "demo": _demo,
            "compile": _compile_command}[args.command]
        _guard(args, parser)
        if args.command == "batch":  # resumable plan by plan: it commits each plan itself
            run(args, progress)
        else:
            from ..io import output_set
            with output_set():  # every output of the command is replaced together, at the end
                run(args, progress)
    except IndoorTopoError as exc:
        print(f"indoortopo {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("indoortopo: interrupted; no output was left half-written", file=sys.stderr)
        return 130
    return 0
