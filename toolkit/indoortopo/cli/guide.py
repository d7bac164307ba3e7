"""``indoortopo guide``: turn-by-turn instructions for a route, with a schematic map."""

from ..errors import ArgumentError
from . import options

__all__ = []

_EPILOG = """\
coordinates:
  X Y are map coordinates in the plan's CRS (pixel units with y pointing down
  for a plan without georeferencing).  A point in a wall is moved to the
  nearest walkable pixel within --snap-tolerance (default 5 pixel sizes).

how many instructions:
  The route is described at the pyramid level whose pieces fit the budget:
  narrow doors split it first, then wide openings and turns.  With
  --max-instructions 1 the answer is a single 'go to' step.

where the person is:
  --facing DEG (compass bearing, 0 = north, 90 = east) makes the first
  instruction start from the person's view: 'Leave the room through the
  door on your left', 'Turn around and follow the corridor ...'.  Without
  it a room with several doors names the exit by distance ('the nearest
  door').

outputs:
  -o STEPS.gpkg writes layer 'steps' (step, kind, direction, length, unit,
  doors, turns, text; one line per instruction, in order) and layer 'route';
  a .shp path or a folder writes one shapefile per layer.  --text writes the
  numbered instructions, --json everything as JSON, --map the schematic map
  (.png or .svg).  Distances are in metres when the plan's units are known.

example:
  indoortopo guide floor2.tif --from 413001.5 5317998.5 --to 413043.5 5317971.5 \\
      --max-instructions 5 -o steps.gpkg --text steps.txt --map steps.png"""


def add_arguments(p):
    options.describe(
        p, "Find the route between two points and describe it in at most N plain-English "
           "instructions (leave the room, go through the door, follow the corridor, cross "
           "the hall, turn left/right, arrive), whatever its length; optionally draw a "
           "schematic map with the rooms the route crosses and the numbered steps.", _EPILOG)
    p.add_argument("plan", metavar="PLAN", help="floorplan raster")
    options.endpoints(p)
    p.add_argument("--max-instructions", type=int, default=5, metavar="N",
                   help="largest number of instructions (default 5)")
    p.add_argument("--weighting", default="height", choices=("height", "plain", "blend"),
                   help="edge weights of the route (default: height)")
    p.add_argument("--facing", type=float, metavar="DEG",
                   help="compass bearing the person faces at the start (0 = north, 90 = east; the "
                        "image's top on plans without a CRS): the first instruction starts from "
                        "there ('leave the room through the door on your left')")
    options.snap_tolerance(p)
    options.output(p, metavar="STEPS.gpkg", help="output .gpkg, .shp or folder")
    options.room_options(p)
    p.add_argument("--text", metavar="STEPS.txt", help="write the instructions as text")
    p.add_argument("--json", metavar="STEPS.json", help="write the instructions as JSON")
    p.add_argument("--map", metavar="SCHEMATIC.png", help="write the schematic map (.png or .svg)")
    options.reading(p)
    p.set_defaults(run=run)


def run(args, progress):
    from .. import io  # lazy: start-up: the command's work, not its parser
    from ..routing.guidance import map_format, guidance_dict, guidance_job, render_map  # lazy: start-up: the command's work, not its parser

    start, goal, via = options.points(args)
    if args.max_instructions < 1:
        raise ArgumentError(f"--max-instructions must be at least 1, got {args.max_instructions}")
    rooms, room_options = options.rooms(args)
    io.check_output_path(args.output, "vector")
    if args.text:
        io.check_output_path(args.text, "text")
    if args.json:
        io.check_output_path(args.json, "json")
    fmt = map_format(args.map)[1] if args.map else None
    progress(0.0, f"reading {args.plan}")
    plan = options.read_plan(args)
    result = guidance_job(plan, start, goal, via=via, max_instructions=args.max_instructions,
                          weighting=args.weighting, snap_tolerance=args.snap_tolerance,
                          rooms=rooms, room_options=room_options, facing=args.facing,
                          progress=progress)
    g = result.guidance
    # everything is computed (and the map rendered) before the first file is written
    image = render_map(result.router, result.route, g, fmt=fmt) if fmt else None
    written = io.write_layers(args.output, result.layers)
    if args.text:
        written.append(io.write_text(args.text, g.text))
    if args.json:
        written.append(io.write_json(args.json, guidance_dict(g)))
    if image is not None:
        p, _ = map_format(args.map)
        io.write_bytes_atomic(p, image, kind=fmt)
        written.append(p)
    print(g.text, end="")
    progress(1.0, "wrote " + ", ".join(str(w) for w in written))
    return result
