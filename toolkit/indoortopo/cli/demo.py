"""``indoortopo demo``: the rooms job on the bundled sample floorplan."""

import argparse
from pathlib import Path

from . import options, rooms

__all__ = []


def add_arguments(p):
    options.describe(p, "Run the rooms job on the bundled sample (a synthetic office floor, "
                        "GeoTIFF in ETRS89 / UTM 32N) and write its outputs into a folder.")
    options.output(p, metavar="FOLDER", required=False, default="indoortopo-demo",
                   help="output folder (created; default ./indoortopo-demo)")
    p.set_defaults(run=run)


def run(args, progress):
    from ..synthetic import sample_path  # lazy: start-up: the command's work, not its parser
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    ns = argparse.Namespace(
        plan=str(sample_path()), output=str(out / "rooms.gpkg"), labels=str(out / "room_labels.tif"),
        height=str(out / "height.tif"), degree=None, tree=str(out / "tree.json"), method="merge",
        openings=None, furniture=None, band=None, free_threshold=None, invert=False, pixel_size=None)
    result = rooms.run(ns, progress)
    layer = result.layers["rooms"]
    print(f"sample: {result.plan!r}")
    print(f"{len(layer)} rooms ({layer.area.sum():.1f} m2 of {result.plan.free_area:.1f} m2 free), "
          f"{result.rooms.doors.count} doors, {result.tree.n_nodes} tree nodes; outputs in {out}/")
