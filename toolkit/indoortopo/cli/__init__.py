"""Command line: ``indoortopo COMMAND ...`` (also ``python -m indoortopo``), a thin layer over the jobs.

Each command lives in its own module ``indoortopo/cli/<command>.py`` with
``add_arguments(parser)``, which adds its options and sets ``run=function(args,
progress)`` as a default: it checks the options, calls one toolkit job and writes
what the job returns.  Options several commands share are defined once in
:mod:`.options`; ``-q/--quiet`` and ``--overwrite`` are added here to every
command that needs them.  :data:`COMMANDS` is the command table: only the
module of the command named on the command line is imported (the others get a
parser with their one-line help), so ``indoortopo rooms`` loads nothing it
does not use.  Toolkit errors are printed with the flags of the command
(``--invert``) instead of the Python arguments (``invert=True``).
"""

import importlib
import sys

from .. import __version__
from ..errors import IndoorTopoError, render
from . import guard, options

__all__ = ["main"]

#: command -> one-line help; the command's module is ``indoortopo.cli.<command>``.
COMMANDS = {
    "rooms": "rooms, doors and adjacency as GIS layers",
    "pyramid": "height and degree rasters, threshold components",
    "evaluate": "score a room label raster against a ground truth",
    "route": "shortest path through the plan as a line layer",
    "hotspots": "room hot spots (Gi*), LISA clusters, Moran's I and Geary's C",
    "positioning": "room-level Wi-Fi positioning: simulate, train, predict",
    "guide": "turn-by-turn instructions (at most N) and a schematic route map",
    "building": "multi-floor buildings: validate, rooms, routes across floors",
    "batch": "rooms (and hotspots) for many plans on a Dask cluster",
    "demo": "run the rooms job on the bundled sample floorplan",
    "compile": "compile the fast kernels ahead (once per machine; later runs start at once)",
}

#: Toolkit arguments a command's flag calls otherwise: {command: {argument: option dest}}.
ARGUMENT_ALIASES = {
    "route": {"band": "penalty_band", "k": "alternatives", "method": "room_method"},
    "guide": {"method": "room_method"},
}

_OVERWRITE_HELP = ("replace an existing shapefile set or folder output (other files in it are kept); "
                   "a GeoPackage output is always updated: the layers written are replaced, every "
                   "other layer is kept")


def _command_named(argv):
    """The command ``argv`` names (its first word that is not an option), or None."""
    for word in argv:
        if not word.startswith("-"):
            return word if word in COMMANDS else None
    return None


def _parser(argv=None):
    """The command line's parser; with ``argv``, only the command it names is built in full."""
    p = options.Parser(
        prog="indoortopo",
        description="Indoor topology from floorplan rasters: rooms, doors and the room graph, "
                    "from the contraction pyramid of the walkable space.",
        epilog="Run 'indoortopo COMMAND --help' for the options of a command.",
    )
    p.add_argument("--version", action="version", version=f"indoortopo {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    wanted = COMMANDS if argv is None else (_command_named(argv),)
    built = []
    for name, help in COMMANDS.items():  # noqa: A001 - argparse's name
        c = sub.add_parser(name, help=help)
        if name in wanted:
            importlib.import_module(f"{__name__}.{name}").add_arguments(c)
            built.append(c)
    for c in built:
        for leaf in guard.leaf_parsers(c):
            options.quiet(leaf)
            if any(guard.is_vector_output(a) for a in leaf._actions):
                leaf.add_argument("--overwrite", action="store_true", help=_OVERWRITE_HELP)
    return p


def _guard(args, parser):
    """Before any work: refuse outputs that are inputs or one another (see :mod:`.guard`)."""
    guard.check(args, parser)


def main(argv=None):
    """Run the command line; returns the exit status (0 ok, 2 bad input, 130 interrupted)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = _parser(argv)
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    progress = options.Reporter(args.quiet)
    try:
        _guard(args, parser)
        if args.command == "batch":  # resumable plan by plan: it commits each plan itself
            args.run(args, progress)
        else:
            from ..io import output_set  # lazy: start-up: io loads numpy when a command runs
            with output_set():  # every output of the command is replaced together, at the end
                args.run(args, progress)
    except IndoorTopoError as exc:
        spell = options.spelling(guard.leaf_parser(parser, args), ARGUMENT_ALIASES.get(args.command))
        print(f"indoortopo {args.command}: error: {render(exc, spell)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("indoortopo: interrupted; no output was left half-written", file=sys.stderr)
        return 130
    return 0
