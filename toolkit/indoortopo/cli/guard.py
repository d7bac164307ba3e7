"""Data safety before a command runs: no output may be an input or another output.

Every option that names a file the command writes is listed in
:data:`OUTPUT_DESTS`; :func:`check` compares them with the inputs before any
work and finishes an interrupted earlier run's replacement of them.
"""

import argparse
import os
import sys
from pathlib import Path

from ..errors import ArgumentError

__all__ = []

#: Options that name a file or folder the command writes (every command's; checked together).
OUTPUT_DESTS = ("output", "labels", "height", "degree", "tree", "components", "rooms_output",
                "validation", "profile", "table", "text", "json", "map", "report", "maps",
                "counts", "merge")
#: Options (besides the positional arguments) that name a file the command reads.
INPUT_DESTS = ("events", "rooms")
#: Commands whose --output is a folder receiving several files (not a shapefile folder).
CONTAINER_OUTPUTS = ("batch", "demo")


def leaf_parsers(parser):
    """Every parser of ``parser``'s tree that has no sub-commands (each command and action)."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield parser
    for a in subs:
        for child in dict.fromkeys(a.choices.values()):
            yield from leaf_parsers(child)


def leaf_parser(parser, args):
    """The (sub)parser that parsed ``args``."""
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            name = getattr(args, a.dest, None)
            if name in a.choices:
                return leaf_parser(a.choices[name], args)
    return parser


def is_vector_output(action):
    return action.dest in OUTPUT_DESTS and (
        str(action.metavar or "").lower().endswith(".gpkg") or ".shp" in str(action.help or ""))


def outputs_and_inputs(args, leaf):
    """([(flag, path, kind)], [(name, path)]) of the parsed command line."""
    outputs, inputs = [], []
    for a in leaf._actions:
        value = getattr(args, a.dest, None)
        if not isinstance(value, str) or not value:
            continue
        flag = a.option_strings[-1] if a.option_strings else (a.metavar or a.dest.upper())
        if a.dest in OUTPUT_DESTS:
            kind = ("folder" if a.dest == "output" and args.command in CONTAINER_OUTPUTS
                    else "vector" if is_vector_output(a) else "file")
            outputs.append((flag, value, kind))
        elif not a.option_strings or a.dest in INPUT_DESTS:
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


def check(args, parser):
    """Before any work: refuse outputs that are inputs or one another; repair interrupted runs."""
    from .. import io  # lazy: start-up: io loads numpy when a command runs

    outputs, inputs = outputs_and_inputs(args, leaf_parser(parser, args))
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
