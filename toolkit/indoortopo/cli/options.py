"""The options several commands share, each defined once, and what they turn into.

* the parser and help formatter of every command (:class:`Parser`, :func:`describe`);
* ``-o/--output`` (:func:`output`), ``--seed`` (:func:`seed`); ``-q/--quiet`` and
  ``--overwrite`` are added to every command by :mod:`indoortopo.cli` itself, and
  ``-q`` chooses the progress reporter (:class:`Reporter`);
* the floorplan reading options (:func:`reading`: ``--band``, ``--free-threshold``,
  ``--invert``, ``--pixel-size``, ``--crs``, ``--unknown``) and the plan they read
  (:func:`read_plan`);
* the route end points (:func:`endpoints`), the room inputs of route/guide
  (:func:`room_options`) and the significance options of the two hotspots
  commands (:func:`significance`, :func:`min_neighbours`);
* :func:`spelling`: a toolkit error's Python arguments spelled as the flags of the
  command (``invert=True`` -> ``--invert``), from the parser's own option table.

Light on purpose: it imports nothing of the toolkit at load (start-up time of
``indoortopo COMMAND --help``); the readers are imported when an option is used.
"""

import argparse
import math
import sys
import time
from pathlib import Path

from ..errors import ArgumentError

__all__ = []

READ_HELP = """\
reading the plan:
  PLAN is a GeoTIFF or any raster GDAL reads (keeps CRS and transform), a PNG,
  JPEG, BMP, GIF or PGM with a world file (.pgw, .jgw, .gfw, .wld ...), a ROS
  map_server YAML, or a Moving AI .map grid.  White (grey >= 250 on 8-bit
  images, >= 64250 on 16-bit, nonzero on 0/1 masks) is walkable; everything
  else, and nodata, is blocked.  A plan without a CRS gets a local frame, or
  the CRS of --crs."""


# --------------------------------------------------------------------------- parsers
class Formatter(argparse.HelpFormatter):
    """Shows ``--from X Y`` for options that take a fixed list of words (metavar "X Y")."""

    def _format_args(self, action, default_metavar):
        if action.nargs == "*" and isinstance(action.metavar, str) and " " in action.metavar:
            return action.metavar
        return super()._format_args(action, default_metavar)


class RawFormatter(Formatter, argparse.RawDescriptionHelpFormatter):
    """:class:`Formatter` keeping the line breaks of descriptions and epilogs."""


class Parser(argparse.ArgumentParser):
    """ArgumentParser (and sub-parsers) with :class:`Formatter`."""

    def __init__(self, *args, formatter_class=None, **kwargs):
        if formatter_class is argparse.RawDescriptionHelpFormatter:
            formatter_class = RawFormatter
        super().__init__(*args, formatter_class=formatter_class or Formatter, **kwargs)


def describe(p, description, epilog=None):
    """Set a command's description and epilog (an epilog keeps its line breaks)."""
    p.description = description
    if epilog is not None:
        p.epilog = epilog
        p.formatter_class = RawFormatter
    return p


# --------------------------------------------------------------------------- general options
def output(p, *, metavar, help, required=True, default=None):  # noqa: A002 - argparse's name
    """``-o/--output``: what the command writes."""
    return p.add_argument("-o", "--output", required=required, default=default, metavar=metavar, help=help)


def quiet(p):
    """``-q/--quiet`` (added to every command by :func:`indoortopo.cli._parser`)."""
    return p.add_argument("--quiet", "-q", action="store_true", help="no progress messages")


def seed(p, *, help="random seed (default 0)"):  # noqa: A002 - argparse's name
    """``--seed S`` (default 0)."""
    return p.add_argument("--seed", type=int, default=0, metavar="S", help=help)


class Reporter:
    """The progress callback of a command: ``[  1.2 s  40%] message`` on stderr, nothing with -q."""

    def __init__(self, quiet):
        self.quiet = quiet
        self.t0 = time.perf_counter()

    def __call__(self, fraction, message):
        if not self.quiet:
            print(f"[{time.perf_counter() - self.t0:6.1f} s {100 * fraction:3.0f}%] {message}",
                  file=sys.stderr, flush=True)


def say_shapefiles(output, layers, progress):
    """Say which files ``-o x.shp`` writes (one shapefile per layer, named x_<layer>.shp)."""
    p = Path(output)
    if p.suffix.lower() == ".shp":
        names = ", ".join(f"{p.stem}_{key}.shp" for key in layers)
        progress(0.99, f"-o {output}: a shapefile holds one layer, so this writes {names} "
                       f"in {p.parent}")


# --------------------------------------------------------------------------- reading the plan
def reading(p, *, crs=True):
    """The floorplan reading options, as one group (``--crs`` only where ``crs``)."""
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
    return g


def unknown_value(value):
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


def read_plan(args):
    """The floorplan ``args.plan`` read with the options of :func:`reading`."""
    from ..io import read_floorplan  # lazy: start-up: read when the option is used, not to parse
    plan = read_floorplan(args.plan, band=args.band, free_threshold=args.free_threshold,
                          invert=args.invert, pixel_size=args.pixel_size,
                          unknown=unknown_value(getattr(args, "unknown", "auto")))
    if getattr(args, "crs", None):
        from ..io import with_crs  # lazy: start-up: read when the option is used, not to parse
        plan = with_crs(plan, args.crs, option="--crs")
    return plan


def raster_crs(plan):
    """The CRS of the rasters written beside the layers: the plan's, or the same local frame."""
    from ..topology.vector import local_crs  # lazy: start-up: read when the option is used, not to parse
    return local_crs(plan.crs, plan.transform)


# --------------------------------------------------------------------------- points and rooms
def endpoints(p, *, floor=False):
    """Add --from, --to and repeatable --via: X Y (or X Y FLOOR with ``floor``); see :func:`points`."""
    what = "X Y FLOOR" if floor else "X Y"
    tail = " and floor id" if floor else ""
    p.add_argument("--from", dest="start", nargs="*", required=True, metavar=what,
                   help=f"start point (map coordinates){tail}")
    p.add_argument("--to", dest="goal", nargs="*", required=True, metavar=what,
                   help=f"goal point (map coordinates){tail}")
    p.add_argument("--via", action="append", nargs="*", metavar=what,
                   help=f"waypoint{' (map coordinates)' + tail if floor else ''}, visited in the order "
                        "given (repeat for more)")


def points(args, *, floor=False):
    """(start, goal, via) from the options of :func:`endpoints`, or a clear error naming the flag."""
    return (_point(args.start, "--from", floor), _point(args.goal, "--to", floor),
            [_point(v, "--via", floor) for v in (args.via or [])])


def number(text, option):
    """``text`` as a finite float, or an ArgumentError naming ``option``."""
    try:
        v = float(text)
    except ValueError:
        raise ArgumentError(
            f"{option}: {text!r} is not a number; give X Y in the plan's map units") from None
    if not math.isfinite(v):
        raise ArgumentError(f"{option}: {text!r} is not a finite number")
    return v


def _point(values, option, floor):
    if floor:
        if not values or len(values) != 3:
            raise ArgumentError(f"{option} needs X Y FLOOR (two map coordinates and a floor id), "
                                f"got {len(values or [])} value(s): {' '.join(values or [])}"
                                + ("; repeat --via for each waypoint" if option == "--via" else ""))
        return (number(values[0], option), number(values[1], option), values[2])
    if not values:
        raise ArgumentError(f"{option} needs two numbers X Y (map coordinates), got none")
    if len(values) != 2:
        raise ArgumentError(
            f"{option} needs exactly two numbers X Y, got {len(values)}: {' '.join(values)}"
            + ("; repeat --via for each waypoint" if option == "--via" else ""))
    return (number(values[0], option), number(values[1], option))


def snap_tolerance(p):
    """``--snap-tolerance D``."""
    p.add_argument("--snap-tolerance", type=float, metavar="D",
                   help="largest distance (map units) a point in a wall is moved (default 5 pixels)")


def room_options(p):
    """Add --rooms, --labels and the segmentation options of ``indoortopo rooms`` (see :func:`rooms`)."""
    g = p.add_argument_group(
        "rooms", "the rooms named in segments, alternatives and guidance: by default the plan is "
                 "segmented exactly as 'indoortopo rooms' segments it with the same options, so the "
                 "room ids are those of its rooms layer; or give that earlier result")
    g.add_argument("--rooms", metavar="ROOMS.gpkg",
                   help="rooms layer of an earlier 'indoortopo rooms' run on this plan (GeoPackage "
                        "with layer 'rooms', or a rooms shapefile)")
    g.add_argument("--labels", metavar="LABELS.tif",
                   help="room label raster (--labels) of an earlier 'indoortopo rooms' run on this plan")
    g.add_argument("--room-method", default=None, choices=("merge", "paper"),
                   help="room method, as 'indoortopo rooms --method' (default merge)")
    g.add_argument("--openings", action=argparse.BooleanOptionalAction, default=None,
                   help="as 'indoortopo rooms --openings' (default: on for a plan in metres)")
    g.add_argument("--furniture", action=argparse.BooleanOptionalAction, default=None,
                   help="as 'indoortopo rooms --furniture' (default: as --openings)")


def rooms(args):
    """``(rooms, room_options)`` for the jobs from the options of :func:`room_options`."""
    from ..routing.room_input import Named  # lazy: start-up: read when the option is used, not to parse

    if args.rooms and args.labels:
        raise ArgumentError("give --rooms or --labels, not both (they are two forms of one result)")
    given = "--rooms" if args.rooms else "--labels" if args.labels else None
    options = {k: v for k, v in (("method", args.room_method), ("openings", args.openings),
                                 ("furniture", args.furniture)) if v is not None}
    if given:
        if options:
            flags = [f for f, v in (("--room-method", args.room_method), ("--openings", args.openings),
                                    ("--furniture", args.furniture)) if v is not None]
            raise ArgumentError(f"{' '.join(flags)} segment the plan; with {given} the rooms are already "
                                f"made, leave {' '.join(flags)} out")
        return Named(args.rooms or args.labels, given), None
    return None, options or None


# --------------------------------------------------------------------------- statistics
def significance(p):
    """--p-values, --permutations, --seed, --fdr, --alpha (hotspots and 'building hotspots')."""
    p.add_argument("--p-values", choices=("normal", "permutation"), default="normal",
                   help="p-value behind gi_bin and the interpretation: 'normal' (the default, "
                        "from the Gi* z-score, as ArcGIS's Gi_Bin) or 'permutation' "
                        "(conditional permutations, two-sided); gi_psim and gi_pnorm are "
                        "written either way")
    p.add_argument("--permutations", type=int, default=None, metavar="N",
                   help="permutations for the pseudo p-values (default: 999, or with --fdr "
                        "enough for the best room to pass the FDR threshold)")
    seed(p)
    p.add_argument("--fdr", action="store_true",
                   help="False Discovery Rate correction (Benjamini-Hochberg)")
    p.add_argument("--alpha", type=float, default=0.05, metavar="A",
                   help="significance level for LISA and the interpretation (default 0.05)")


def min_neighbours(p):
    """--min-neighbours (hotspots and 'building hotspots')."""
    p.add_argument("--min-neighbours", type=int, default=None, metavar="N",
                   help="fewest neighbours of a room under doors/walls weights (default 2): a "
                        "dead-end room also gets the nearest room one more door away; 0 or 1: "
                        "plain door contiguity")


# --------------------------------------------------------------------------- errors
def spelling(parser, aliases=None):
    """``spell(arg)`` for :func:`indoortopo.errors.render`: a toolkit argument as this command's flag.

    The flag is found in ``parser``'s own option table: the option whose
    ``dest`` is the argument's name (``free_threshold`` -> ``--free-threshold``),
    or ``aliases[name]`` where the command calls it otherwise (route's
    ``band`` is ``--penalty-band``).  A value is spelled as typed
    (``--snap-tolerance 0.25``); a switch as itself or ``without --invert``
    (``--no-openings`` for a ``--x/--no-x`` pair).  An argument the command
    has no flag for gets None (the message keeps the Python spelling).
    """
    aliases = aliases or {}
    actions = {a.dest: a for a in parser._actions if a.option_strings}

    def spell(arg):
        action = actions.get(aliases.get(arg.name, arg.name))
        if action is None:
            return None
        flag = next((o for o in action.option_strings if o.startswith("--")), action.option_strings[0])
        if isinstance(action, argparse.BooleanOptionalAction):
            return flag if not arg.has_value or arg.value else "--no-" + flag[2:]
        if action.nargs == 0:  # store_true
            return flag if not arg.has_value or arg.value else f"without {flag}"
        return f"{flag} {arg.value_text()}" if arg.has_value else flag

    return spell
