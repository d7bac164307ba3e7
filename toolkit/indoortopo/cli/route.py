"""``indoortopo route``: shortest path through a floorplan as GIS layers."""

from ..errors import ArgumentError
from . import options

__all__ = []

_EPILOG = """\
coordinates:
  X Y are map coordinates in the plan's CRS (pixel units with y pointing down
  for a plan without georeferencing: a pixel's centre is col + 0.5, row + 0.5).
  A point in a wall is moved to the nearest walkable pixel within
  --snap-tolerance (default 5 pixel sizes).

outputs:
  -o ROUTE.gpkg writes layer 'route' (length, cost, weighting, start/goal) and,
  with --segments, layer 'segments' (kind room/corridor/door, room_id, length);
  a .shp path or a folder writes one shapefile per layer.  --profile writes the
  height profile plot (PNG), --table the profile (distance, height) as CSV.

examples:
  indoortopo route floor2.tif --from 512034.2 5700101.5 --to 512080.0 5700065.3 \\
      -o route.gpkg --segments --profile profile.png
  indoortopo route floor2.tif --from 10 20 --via 30 40 --to 50 20 --weighting plain -o r.gpkg

alternative routes:
  --alternatives K writes layer 'alternatives' instead: up to K really different
  routes (the optimal one first; rank, length, stretch, sharing, max_share,
  local_opt, method, components and rooms crossed, h_sig).  --method
  penalty-topology (default) penalises whole corridors/rooms a route used and a
  band around it; penalty only the band (--penalty-band W, width); plateau /
  plateau-height combine a forward and a backward tree (plain / height
  weighting).  --distinct rooms+homotopy (default: the other side of a real
  obstacle of at least --min-obstacle, or other rooms) | homotopy | rooms |
  components:TAU | sequence:TAU | jaccard:J says when two routes are
  different; --tau sets the component layer for penalty-topology and jaccard
  (default: from the doors).  --max-stretch (cost / optimal cost, default
  1.25), --max-sharing (0.8), --min-local-opt filter.
  indoortopo route floor2.tif --from 10 20 --to 50 20 --alternatives 3 \\
      --method plateau-height --distinct rooms --max-stretch 1.4 -o alt.gpkg"""


def add_arguments(p):
    options.describe(
        p, "Find the shortest walkable route between two points (optionally through "
           "waypoints) and write it as a line layer in the plan's CRS.  The default "
           "'height' weighting makes open space cheap (cost w / (h_i + h_j)), so the "
           "route keeps to the middle of rooms and doors; 'plain' is the shortest "
           "8-connected path.  Optionally the route cut into room, corridor and door "
           "segments, and its height profile with bottlenecks.", _EPILOG)
    p.add_argument("plan", metavar="PLAN", help="floorplan raster")
    options.endpoints(p)
    p.add_argument("--weighting", default="height", choices=("height", "plain", "blend"),
                   help="edge weights (default: height)")
    p.add_argument("--blend", type=float, default=0.5, metavar="B",
                   help="share in [0, 1] of the height term for --weighting blend (default 0.5)")
    p.add_argument("--corner-cutting", action="store_true",
                   help="allow diagonal steps past a blocked corner")
    options.snap_tolerance(p)
    options.output(p, metavar="ROUTE.gpkg", help="output .gpkg, .shp or folder")
    p.add_argument("--segments", action="store_true", help="also write the 'segments' layer")
    p.add_argument("--tau", type=int, metavar="N",
                   help="segment by the threshold components of layer N instead of by rooms")
    p.add_argument("--theta", type=int, metavar="N",
                   help="bottleneck threshold in layers (default: 1.25 x the median door clearance of the plan)")
    options.room_options(p)
    p.add_argument("--profile", metavar="PROFILE.png", help="write the height profile plot")
    p.add_argument("--table", metavar="PROFILE.csv", help="write the height profile table")
    g = p.add_argument_group("alternative routes")
    g.add_argument("--alternatives", type=int, metavar="K",
                   help="write up to K distinct routes (layer 'alternatives') instead of one")
    g.add_argument("--method", default="penalty-topology",
                   choices=("penalty", "penalty-topology", "plateau", "plateau-height"),
                   help="how candidates are generated (default: penalty-topology)")
    g.add_argument("--distinct", default="rooms+homotopy", metavar="RULE",
                   help="rooms+homotopy | homotopy | rooms | components:TAU | sequence:TAU | jaccard:J "
                        "(default: rooms+homotopy: other side of a real obstacle, or other rooms)")
    g.add_argument("--min-obstacle", type=float, metavar="AREA",
                   help="smallest obstacle (m2 on a plan in metres, else map units squared) whose "
                        "sides make routes different (default (4 x theta)^2 pixels: not pillars "
                        "or furniture)")
    g.add_argument("--penalty-band", type=float, metavar="W",
                   help="width (m / map units) of the band the penalty methods penalise around "
                        "each route (default: wall to wall across corridors)")
    g.add_argument("--max-stretch", type=float, default=1.25, metavar="S",
                   help="largest cost / optimal cost of an alternative (default 1.25; 0: no limit)")
    g.add_argument("--max-sharing", type=float, default=0.8, metavar="F",
                   help="largest shared length / own length with a kept route (default 0.8; 1: no limit)")
    g.add_argument("--min-local-opt", type=float, metavar="L",
                   help="smallest local optimality in (0, 1] (1: strict T-test; default: no filter)")
    options.reading(p)
    p.set_defaults(run=run)


def run(args, progress):
    from .. import io  # lazy: start-up: the command's work, not its parser
    from ..routing.router import profile_csv, route_job, write_profile_png  # lazy: start-up: the command's work, not its parser

    start, goal, via = options.points(args)
    if args.alternatives is not None:
        return _run_alternatives(args, progress, start, goal, via)
    if args.tau is not None and not args.segments:
        raise ArgumentError("--tau chooses how --segments are cut; give --segments too")
    rooms, room_options = options.rooms(args)
    io.check_output_path(args.output, "vector")
    if args.profile:
        io.check_output_path(args.profile, "png")
    if args.table:
        io.check_output_path(args.table, "text")
    progress(0.0, f"reading {args.plan}")
    plan = options.read_plan(args)
    want_profile = bool(args.profile or args.table)
    result = route_job(plan, start, goal, via=via, weighting=args.weighting, blend=args.blend,
                       corner_cutting=args.corner_cutting, snap_tolerance=args.snap_tolerance,
                       segments=args.segments, profile=want_profile, theta=args.theta,
                       tau=args.tau, rooms=rooms, room_options=room_options, progress=progress)
    # the outputs are written into one output set (cli.main): if the plot fails, nothing is replaced
    written = io.write_layers(args.output, result.layers)
    if args.profile:
        written.append(write_profile_png(args.profile, result.profile))
    if args.table:
        written.append(io.write_text(args.table, profile_csv(result.profile, result.route,
                                                             transform=plan.transform)))
    route = result.route
    msg = f"route {route.length:.6g} map units, {route.pixels.shape[0]} pixels, cost {route.cost:.6g}"
    if result.segments is not None:
        kinds = list(result.segments.kind)
        msg += f"; {len(kinds)} segments ({kinds.count('door')} doors)"
    if result.profile is not None:
        msg += f"; {len(result.profile.runs)} bottlenecks at theta={result.profile.theta}"
    print(msg)
    progress(1.0, "wrote " + ", ".join(str(w) for w in written))
    return result


def _run_alternatives(args, progress, start, goal, via):
    from .. import io  # lazy: start-up: the command's work, not its parser
    from ..routing.alternatives import alternatives_job, parse_distinct  # lazy: start-up: the command's work, not its parser

    if args.alternatives < 1:
        raise ArgumentError(f"--alternatives must be at least 1, got {args.alternatives}")
    for flag, given in (("--via", via), ("--segments", args.segments), ("--profile", args.profile),
                        ("--table", args.table), ("--theta", args.theta is not None)):
        if given:
            raise ArgumentError(f"{flag} is not available with --alternatives; run the single "
                                "route without --alternatives for it")
    name, value = parse_distinct(args.distinct)
    alt = dict(method=args.method, distinct=name)
    if name == "jaccard":
        alt["jaccard"] = value
    elif value is not None:
        alt["tau"] = value
    if args.tau is not None:
        if value is not None and name != "jaccard" and value != args.tau:
            raise ArgumentError(f"--tau {args.tau} contradicts --distinct {args.distinct}; give one")
        alt["tau"] = args.tau
    alt["max_stretch"] = None if args.max_stretch == 0 else args.max_stretch
    alt["max_sharing"] = None if args.max_sharing == 1 else args.max_sharing
    alt["min_local_opt"] = args.min_local_opt
    alt["min_obstacle"] = args.min_obstacle
    alt["band"] = args.penalty_band
    rooms, room_options = options.rooms(args)
    io.check_output_path(args.output, "vector")
    progress(0.0, f"reading {args.plan}")
    plan = options.read_plan(args)
    result = alternatives_job(plan, start, goal, k=args.alternatives, weighting=args.weighting,
                              blend=args.blend, corner_cutting=args.corner_cutting,
                              snap_tolerance=args.snap_tolerance, rooms=rooms,
                              room_options=room_options, progress=progress, **alt)
    written = io.write_layers(args.output, result.layers)
    alts = result.alternatives
    parts = [f"#{a.rank} {a.length:.6g} (stretch {a.stretch:.3f}, length x{a.len_ratio:.3f}, "
             f"sharing {a.sharing:.2f})" for a in alts.routes]
    print(f"{alts.count} of {args.alternatives} routes ({args.method}, distinct by {args.distinct}; "
          f"{alts.searches} searches): " + "; ".join(parts))
    progress(1.0, "wrote " + ", ".join(str(w) for w in written))
    return result
