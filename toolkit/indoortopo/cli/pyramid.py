"""``indoortopo pyramid``: height and degree rasters, threshold components."""

from ..errors import ArgumentError
from . import options

__all__ = []


def add_arguments(p):
    options.describe(
        p, "Compute the contraction pyramid: the height of each pixel (layers it "
           "survives = chessboard distance to the nearest wall), optionally the degree "
           "map and the threshold-connected components of layer TAU as polygons.",
        options.READ_HELP + "\n\nexample:\n  indoortopo pyramid floor2.tif -o height.tif --tau 10 "
        "--components comps.gpkg")
    p.add_argument("plan", metavar="PLAN", help="floorplan raster")
    options.output(p, metavar="HEIGHT.tif", help="height map GeoTIFF (int32)")
    p.add_argument("--degree", metavar="DEGREE.tif", help="also write the degree map (uint8)")
    p.add_argument("--tau", type=int, metavar="N", help="layer index for --components (0 = free space)")
    p.add_argument("--components", metavar="OUT.gpkg", help="polygons of the components of layer TAU")
    options.reading(p)
    p.set_defaults(run=run)


def run(args, progress):
    from .. import io  # lazy: start-up: the command's work, not its parser
    from ..topology.jobs import pyramid_job  # lazy: start-up: the command's work, not its parser
    if (args.tau is None) != (args.components is None):
        raise ArgumentError("--tau and --components go together: give both or neither")
    io.check_output_path(args.output, "raster")
    if args.degree:
        io.check_output_path(args.degree, "raster")
    if args.components:
        io.check_output_path(args.components, "vector")
    progress(0.0, f"reading {args.plan}")
    plan = options.read_plan(args)
    result = pyramid_job(plan, tau=args.tau, progress=progress)
    t, crs = plan.transform, options.raster_crs(plan)
    written = [io.write_raster(args.output, result.pyramid.height, transform=t, crs=crs)]
    if args.degree:
        written.append(io.write_raster(args.degree, result.pyramid.degree, transform=t, crs=crs))
    if args.components:
        written += io.write_layers(args.components, {"components": result.component_layer})
    progress(1.0, f"{result.pyramid.levels} layers; wrote " + ", ".join(str(w) for w in written))
