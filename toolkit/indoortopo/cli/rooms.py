"""``indoortopo rooms``: rooms, doors and adjacency of a floorplan as GIS layers."""

import argparse

from . import options

__all__ = []

EPILOG = options.READ_HELP + """

outputs:
  OUT.gpkg writes one GeoPackage with layers rooms, doors, adjacency;
  a .shp path or a folder writes one shapefile per layer.

example:
  indoortopo rooms floor2.tif -o floor2.gpkg --labels floor2_rooms.tif"""


def add_arguments(p):
    options.describe(
        p, "Segment a floorplan into rooms and doors and write them as vector layers "
           "(rooms: polygons; doors: lines across each opening; adjacency: lines between "
           "room points through their door) in the plan's CRS.", EPILOG)
    p.add_argument("plan", metavar="PLAN", help="floorplan raster")
    options.output(p, metavar="OUT",
                   help="output .gpkg (layers rooms, doors, adjacency), a folder (rooms.shp, "
                        "doors.shp, adjacency.shp) or x.shp, which writes x_rooms.shp, "
                        "x_doors.shp and x_adjacency.shp (a shapefile holds one layer)")
    p.add_argument("--labels", metavar="LABELS.tif", help="also write the room label raster (uint32, 0 = blocked)")
    p.add_argument("--height", metavar="HEIGHT.tif", help="also write the height map")
    p.add_argument("--degree", metavar="DEGREE.tif", help="also write the degree map")
    p.add_argument("--tree", metavar="TREE.json", help="also write the component tree (.json or .graphml)")
    p.add_argument("--method", default="merge",
                   help="room method: merge (default; joins kernels that are not rooms of their own) "
                        "or paper (one room per kernel, as published)")
    p.add_argument("--openings", action=argparse.BooleanOptionalAction, default=None,
                   help="cut wide openings between wall ends into doors: open cubicles, rooms open "
                        "along one side, doors as wide as the corridor (default: on for the merge "
                        "method on a plan in metres; --no-openings turns it off)")
    p.add_argument("--furniture", action=argparse.BooleanOptionalAction, default=None,
                   help="draw each room over its furniture: blocked pieces short in every direction "
                        "(tables, shelves, also against a wall) that touch only that room join it, so "
                        "room polygons have no holes for them (default: as --openings; "
                        "--no-furniture keeps rooms to the walkable pixels)")
    p.add_argument("--scan", action=argparse.BooleanOptionalAction, default=None,
                   help="segment the plan as a robot's scan: turned upright when its walls are off the "
                        "axes, clutter-tolerant merging, ray fragments left unassigned, no furniture "
                        "(default: on when the plan has unknown space, see --unknown; --no-scan "
                        "segments it as a drawing)")
    options.reading(p)
    p.set_defaults(run=run)


def run(args, progress):
    from .. import io  # lazy: start-up: the command's work, not its parser
    from .._validate import choice  # lazy: start-up: the command's work, not its parser
    from ..topology.jobs import rooms_job  # lazy: start-up: the command's work, not its parser
    from ..topology.rooms import METHODS  # lazy: start-up: the command's work, not its parser
    choice(args.method, tuple(METHODS), "--method")
    io.check_output_path(args.output, "vector")
    rasters = {k: getattr(args, k) for k in ("labels", "height", "degree") if getattr(args, k)}
    for path in rasters.values():
        io.check_output_path(path, "raster")
    if args.tree:
        io.check_output_path(args.tree, "graph")
    progress(0.0, f"reading {args.plan}")
    plan = options.read_plan(args)
    result = rooms_job(plan, method=args.method, openings=args.openings, furniture=args.furniture,
                       scan=getattr(args, "scan", None), progress=progress)
    options.say_shapefiles(args.output, result.layers, progress)
    written = io.write_layers(args.output, result.layers)
    t, crs = plan.transform, options.raster_crs(plan)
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
