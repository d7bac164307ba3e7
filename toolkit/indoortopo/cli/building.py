"""``indoortopo building validate|rooms|route``: multi-floor buildings."""

from ..errors import ArgumentError, FormatError
from . import options

__all__ = []

_EPILOG = """\
the building file (YAML or JSON; paths relative to it):
  name: Sample office
  floors:
    - {id: F1, level: 0, elevation: 0.0, raster: floor1.tif}
    - {id: F2, level: 1, elevation: 3.5, raster: floor2.tif}
  connectors: connectors.geojson   # points/polygons: id, kind (stairs|elevator|ramp),
                                   # floors [F1, F2], optional cost, cost_unit (m|s), step_free

examples:
  indoortopo building validate building.yaml
  indoortopo building rooms building.yaml -o building.gpkg
  indoortopo building route building.yaml --from 413010 5317990 F1 --to 413010 5317990 F2 \\
      --step-free -o route.gpkg --text steps.txt --max-instructions 5
  indoortopo building hotspots building.yaml --events fixes.gpkg -o hot.gpkg --report hot.html"""

_ROUTE_EPILOG = """\
waypoints:
  --via X Y FLOOR (repeatable) visits the waypoints in order; the route is the
  shortest routes between consecutive points joined (its cost is their sum).

alternative routes:
  --alternatives K writes up to K distinct routes to layer 'routes', one feature
  per floor leg, with the route's rank in field 'route' (1 = shortest), the
  connectors ridden ('connectors'), alt_leg (the leg taken from a single-floor
  alternative, 0 for none), cost_ratio and sharing (with the shortest route).
  Routes are distinct when they ride other connectors, or when a floor leg
  shares at most --max-sharing (0.8) of its length with the same leg of a kept
  route.  --method connectors varies only the connectors; penalty-topology
  (default), penalty, plateau and plateau-height also vary the floor legs (as
  indoortopo route --alternatives does on one floor).

examples:
  indoortopo building route building.yaml --from 413010 5317990 F1 --to 413040 5317980 F1 \\
      --via 413030 5317985 F2 -o route.gpkg
  indoortopo building route building.yaml --from 413010 5317990 F1 --to 413040 5317980 F2 \\
      --alternatives 3 -o alternatives.gpkg"""


def add_arguments(p):
    options.describe(p, "Work with a building: several floor plans joined by stairs, elevators and "
                        "ramps (connectors), described in a YAML or JSON building file.", _EPILOG)
    sub = p.add_subparsers(dest="building_command", metavar="ACTION")
    p.set_defaults(run=_missing, quiet=False)

    v = sub.add_parser("validate", help="check a building file and say what is wrong",
                       description="Check the building file: missing or unreadable rasters, floors "
                                   "that cannot be aligned, connectors in a wall, on a floor they "
                                   "do not serve or serving unknown floors, floors no connector "
                                   "reaches.  A floor in another CRS than the first floor's is "
                                   "reprojected onto the first floor's grid, reported as info.  "
                                   "Exit status 2 if there is an error.")
    v.add_argument("building", metavar="BUILDING.yaml")
    v.set_defaults(run=run_validate)

    r = sub.add_parser("rooms", help="rooms, doors, adjacency (with vertical edges) and connectors",
                       description="Segment every floor into rooms and doors and write one "
                                   "GeoPackage with layers rooms, doors, adjacency (door edges "
                                   "and vertical edges through connectors, column kind) and "
                                   "connectors, each with a floor column.")
    r.add_argument("building", metavar="BUILDING.yaml")
    options.output(r, metavar="OUT.gpkg", help="output .gpkg, .shp or folder")
    r.add_argument("--method", default="merge", help="room method: merge (default) or paper")
    r.set_defaults(run=run_rooms)

    t = sub.add_parser("route", help="shortest (or alternative) routes between points on any floors",
                       description="Shortest route from (X, Y, FLOOR) to (X, Y, FLOOR) through the "
                                   "building's connectors, optionally through waypoints (--via), "
                                   "or up to K distinct routes (--alternatives K).  Writes layer "
                                   "'routes' (one line per floor leg: floor, length, cost, "
                                   "connector at each end, instruction, total_len, total_cost) and "
                                   "'connectors'.",
                       epilog=_ROUTE_EPILOG, formatter_class=options.RawFormatter)
    t.add_argument("building", metavar="BUILDING.yaml")
    options.endpoints(t, floor=True)
    t.add_argument("--weighting", default="height", choices=("height", "plain", "blend"),
                   help="edge weights (default: height)")
    t.add_argument("--blend", type=float, default=0.5, metavar="B",
                   help="share of the height term for --weighting blend (default 0.5)")
    t.add_argument("--step-free", action="store_true",
                   help="use only step-free connectors (elevators, ramps)")
    t.add_argument("--prefer-elevators", action="store_true",
                   help="add a penalty (--stairs-penalty metres) to every stairs or ramp use")
    t.add_argument("--stairs-penalty", type=float, default=100.0, metavar="METRES",
                   help="penalty for --prefer-elevators (default 100 walking-equivalent metres)")
    options.snap_tolerance(t)
    options.output(t, metavar="ROUTE.gpkg", help="output .gpkg, .shp or folder")
    t.add_argument("--text", metavar="STEPS.txt",
                   help="write turn-by-turn instructions (floor changes are steps of their own)")
    t.add_argument("--max-instructions", type=int, default=5, metavar="N",
                   help="walking steps for --text, shared by the floor legs (at least one per "
                        "leg); floor changes come on top (default 5)")
    g = t.add_argument_group("alternative routes")
    g.add_argument("--alternatives", type=int, metavar="K",
                   help="write up to K distinct routes (field 'route' = rank) instead of one")
    g.add_argument("--method", default="penalty-topology",
                   choices=("connectors", "penalty-topology", "penalty", "plateau", "plateau-height"),
                   help="connectors: vary only the connectors; otherwise also the floor legs, "
                        "with this single-floor method (default: penalty-topology)")
    g.add_argument("--distinct", default="rooms", metavar="RULE",
                   help="single-floor rule for the floor legs: rooms | components:TAU | "
                        "sequence:TAU | jaccard:J (default: rooms)")
    g.add_argument("--max-stretch", type=float, default=1.25, metavar="S",
                   help="largest length / optimal length of a varied floor leg (default 1.25; 0: no limit)")
    g.add_argument("--max-sharing", type=float, default=0.8, metavar="F",
                   help="routes on the same connectors are distinct when a floor leg shares at most "
                        "this share of its length with a kept route (default 0.8)")
    g.add_argument("--max-cost-ratio", type=float, metavar="R",
                   help="drop routes costing more than R times the shortest (default: no limit)")
    t.set_defaults(run=run_route)

    h = sub.add_parser("hotspots", help="room hot spots over all floors (vertical adjacency included)",
                       description="Rooms of every floor, then Gi* hot spots, LISA clusters and "
                                   "global autocorrelation over the whole building: rooms joined by "
                                   "stairs, elevators or ramps are neighbours too (unless "
                                   "--no-vertical).  Events need a field with their floor id.  "
                                   "Prints a per-floor and building-wide summary.")
    h.add_argument("building", metavar="BUILDING.yaml")
    src = h.add_mutually_exclusive_group(required=True)
    src.add_argument("--events", metavar="EVENTS.gpkg", help="point layer of events (with a floor field)")
    src.add_argument("--field", metavar="FIELD", help="numeric field of the rooms layer instead of events")
    h.add_argument("--floor-field", default="floor", metavar="FIELD",
                   help="events field with the floor id (default: floor)")
    h.add_argument("--no-vertical", action="store_true", help="neighbours only through doors on one floor")
    h.add_argument("--weights", default="doors", metavar="doors|walls|knn:K",
                   help="spatial weights (default: doors)")
    options.min_neighbours(h)
    options.significance(h)
    h.add_argument("--method", default="merge", help="room method: merge (default) or paper")
    options.output(h, metavar="OUT.gpkg", help="output .gpkg, .shp or folder")
    h.add_argument("--report", metavar="REPORT.html",
                   help="also write the HTML report: a section per floor (Gi* map, hot and cold "
                        "rooms) and one for the whole building (totals, Moran's I, weights)")
    h.set_defaults(run=run_hotspots)


def _missing(args, progress):
    raise ArgumentError("give an action: indoortopo building validate|rooms|route BUILDING.yaml "
                        "(see indoortopo building --help)")


def run_validate(args, progress):
    from ..building import validate_building  # lazy: start-up: the command's work, not its parser
    problems = validate_building(args.building)
    for pr in problems:
        print(str(pr))
    errors = [p for p in problems if p.severity == "error"]
    warnings = [p for p in problems if p.severity == "warning"]
    if errors:
        raise FormatError(f"{args.building}: {len(errors)} error(s), "
                          f"{len(warnings)} warning(s); see above")
    print(f"{args.building}: ok ({len(warnings)} warning(s))")
    return problems


def run_rooms(args, progress):
    from .. import io  # lazy: start-up: the command's work, not its parser
    from ..building import building_rooms, load_building  # lazy: start-up: the command's work, not its parser
    from ..topology.rooms import METHODS  # lazy: start-up: the command's work, not its parser
    from .._validate import choice  # lazy: start-up: the command's work, not its parser
    choice(args.method, tuple(METHODS), "--method")
    io.check_output_path(args.output, "vector")
    progress(0.0, f"reading {args.building}")
    b = load_building(args.building)
    result = building_rooms(b, method=args.method, progress=progress)
    written = io.write_layers(args.output, result.layers)
    progress(1.0, "wrote " + ", ".join(str(w) for w in written))
    return result


def run_route(args, progress):
    from .. import io  # lazy: start-up: the command's work, not its parser
    from ..building import BuildingRouter, connector_layer, load_building, route_legs_layer  # lazy: start-up: the command's work, not its parser
    start, goal, via = options.points(args, floor=True)
    if args.alternatives is not None:
        return _run_alternatives(args, progress, start, goal, via)
    io.check_output_path(args.output, "vector")
    if args.text:
        io.check_output_path(args.text, "text")
    if args.max_instructions < 1:
        raise ArgumentError(f"--max-instructions must be >= 1, got {args.max_instructions}; "
                            "5 suits most people")
    progress(0.0, f"reading {args.building}")
    b = load_building(args.building)
    progress(0.2, "routing")
    router = BuildingRouter(b, weighting=args.weighting, blend=args.blend, step_free=args.step_free,
                            prefer_elevators=args.prefer_elevators, stairs_penalty=args.stairs_penalty,
                            snap_tolerance=args.snap_tolerance)
    route = router.route(start, goal, via=via)
    written = io.write_layers(args.output, {"routes": route_legs_layer(route, b),
                                            "connectors": connector_layer(b)})
    if args.text:
        from ..building import guide_building  # lazy: start-up: the command's work, not its parser
        g = guide_building(route, max_instructions=args.max_instructions, router=router)
        written.append(io.write_text(args.text, g.text))
        print(g.text, end="")
    else:
        for line in route.instructions:
            print(line)
    print(f"route {route.length:.6g} map units on {len(route.legs)} floor leg(s), "
          f"{len(route.transfers)} floor change(s); cost {route.cost:.6g} "
          f"(walking {route.walk_cost:.6g} + connectors {route.connector_cost:.6g})")
    progress(1.0, "wrote " + ", ".join(str(w) for w in written))
    return route


def _run_alternatives(args, progress, start, goal, via):
    from .. import io  # lazy: start-up: the command's work, not its parser
    from .._validate import Progress  # lazy: start-up: the command's work, not its parser
    from ..routing.alternatives import parse_distinct  # lazy: start-up: the command's work, not its parser
    from ..building import BuildingRouter, building_alternatives_layer, connector_layer, load_building  # lazy: start-up: the command's work, not its parser
    if args.alternatives < 1:
        raise ArgumentError(f"--alternatives must be at least 1, got {args.alternatives}; "
                            "3 suits most people")
    for flag, given in (("--via", via), ("--text", args.text)):
        if given:
            raise ArgumentError(f"{flag} is not available with --alternatives; run the single "
                                "route without --alternatives for it")
    parse_distinct(args.distinct)
    if args.max_stretch != 0 and not args.max_stretch >= 1:
        raise ArgumentError(f"--max-stretch must be >= 1 (or 0: no limit), got {args.max_stretch}")
    if not 0 <= args.max_sharing <= 1:
        raise ArgumentError(f"--max-sharing must be in [0, 1], got {args.max_sharing}; 0.8 is the default")
    if args.max_cost_ratio is not None and not args.max_cost_ratio >= 1:
        raise ArgumentError(f"--max-cost-ratio must be >= 1 (no route costs less than the shortest), "
                            f"got {args.max_cost_ratio}")
    io.check_output_path(args.output, "vector")
    progress(0.0, f"reading {args.building}")
    b = load_building(args.building)
    progress(0.1, "routing")
    router = BuildingRouter(b, weighting=args.weighting, blend=args.blend, step_free=args.step_free,
                            prefer_elevators=args.prefer_elevators, stairs_penalty=args.stairs_penalty,
                            snap_tolerance=args.snap_tolerance)
    alts = router.alternatives(start, goal, k=args.alternatives, method=args.method,
                               distinct=args.distinct,
                               max_stretch=None if args.max_stretch == 0 else args.max_stretch,
                               max_sharing=args.max_sharing, max_cost_ratio=args.max_cost_ratio,
                               progress=Progress(progress).sub(0.1, 0.9))
    written = io.write_layers(args.output, {"routes": building_alternatives_layer(alts, b),
                                            "connectors": connector_layer(b)})
    for a in alts.routes:
        how = "the " + " then ".join(a.connectors) if a.connectors else "no floor change"
        other = f", floor leg {a.leg + 1} varied" if a.leg >= 0 else ""
        print(f"#{a.rank} via {how}{other}: {a.route.length:.6g} map units, cost {a.cost:.6g} "
              f"(x{a.cost_ratio:.3f}), sharing {a.sharing:.2f}")
    print(f"{alts.count} of {args.alternatives} routes ({args.method})")
    progress(1.0, "wrote " + ", ".join(str(w) for w in written))
    return alts


def run_hotspots(args, progress):
    from .. import io, stats  # lazy: start-up: the command's work, not its parser
    from ..stats import report  # lazy: start-up: the command's work, not its parser
    from .._validate import Progress  # lazy: start-up: the command's work, not its parser
    from ..building import building_rooms, load_building  # lazy: start-up: the command's work, not its parser
    from ..stats import building_hotspots, floor_summary  # lazy: start-up: the command's work, not its parser
    io.check_output_path(args.output, "vector")
    if args.report:
        report.check_report_path(args.report)
    progress(0.0, f"reading {args.building}")
    b = load_building(args.building)
    events = stats.read_events(args.events) if args.events else None
    rooms = building_rooms(b, method=args.method, progress=Progress(progress).sub(0.0, 0.6))
    progress(0.6, "statistics")
    provenance = {"building_file": str(args.building)}
    if args.events:
        provenance["events_file"] = str(args.events)
    result = building_hotspots(rooms, events, field=args.field, floor_field=args.floor_field,
                               vertical=not args.no_vertical, weights=args.weights,
                               min_neighbours=args.min_neighbours, permutations=args.permutations, seed=args.seed, fdr=args.fdr,
                               alpha=args.alpha, p_values=args.p_values, provenance=provenance)
    written = stats.write_hotspots(result, args.output)
    if args.report:
        progress(0.9, "writing the HTML report")
        written.append(report.write_building_report(result, args.report, brooms=rooms))
    print(floor_summary(result).to_string(index=False))
    progress(1.0, "wrote " + ", ".join(str(w) for w in written))
    return result
