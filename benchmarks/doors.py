"""Doors of the generated offices against their true openings (issue 19 section 2).

On ``synthetic.office_floor((600, 800), seed=s)`` for the seeds given (doors
are 0.70-1.10 m gaps in 0.20 m walls, 0.05 m pixels), segmented as
``indoortopo rooms`` does (the rooms job with its defaults), counts the true
doors whose computed door line

- runs more than 5 degrees off the gap's direction or differs from its width
  by more than 1.5 pixels ("bad line"),
- has a shared border of its two rooms farther than 1.5 pixels (Hausdorff)
  from it ("bad border"),

and the doors no computed door matches.  See tests/toolkit/door_metrics.py
for the matching and the distances.

Usage: python benchmarks/doors.py [--seeds 0-7] [--shape 600 800] [--furniture F] [--noise F] [--no-scale]
"""

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "toolkit"))
sys.path.insert(0, str(ROOT / "tests" / "toolkit"))

from door_metrics import door_errors  # noqa: E402
from indoortopo import io, synthetic  # noqa: E402
from indoortopo.topology.jobs import rooms_job  # noqa: E402


def _seeds(text):
    a, _, b = text.partition("-")
    return list(range(int(a), int(b or a) + 1))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0-7", help="seed range, e.g. 0-7")
    ap.add_argument("--shape", type=int, nargs=2, default=(600, 800), metavar=("ROWS", "COLS"))
    ap.add_argument("--furniture", type=float, default=0.0, help="office_floor's furniture")
    ap.add_argument("--noise", type=float, default=0.0, help="office_floor's noise")
    ap.add_argument("--no-scale", action="store_true", help="segment without the pixel size "
                    "(no openings, furniture or specks), as for a plan without a metric CRS")
    ap.add_argument("--verbose", action="store_true", help="print every bad door")
    args = ap.parse_args(argv)
    tot = {"doors": 0, "unmatched": 0, "bad line": 0, "bad border": 0}
    worst = {"angle": 0.0, "length": 0.0, "border": 0.0}
    for seed in _seeds(args.seeds):
        plan = synthetic.office_floor(tuple(args.shape), seed=seed, furniture=args.furniture, noise=args.noise)
        size = None if args.no_scale else plan.pixel_size
        rooms = rooms_job(io.floorplan_from_array(plan.free, pixel_size=size)).rooms
        e = door_errors(rooms, plan)
        matched = e["match"] >= 0
        bad_line = matched & ((e["angle"] > 5.0) | (e["length"] > 1.5))
        bad_border = matched & (e["border"] > 1.5)
        tot["doors"] += len(plan.doors)
        tot["unmatched"] += int((~matched).sum())
        tot["bad line"] += int(bad_line.sum())
        tot["bad border"] += int(bad_border.sum())
        for k in worst:
            if matched.any():
                worst[k] = max(worst[k], float(e[k][matched].max()))
        if args.verbose:
            for i in np.flatnonzero(bad_line | bad_border | ~matched):
                print(f"seed {seed} door {i} {plan.doors[i].tolist()}: angle {e['angle'][i]:.1f} deg, "
                      f"length {e['length'][i]:.2f} px, border {e['border'][i]:.2f} px")
    n = tot["doors"]
    print(f"{n} true doors on seeds {args.seeds} of office_floor({tuple(args.shape)}, "
          f"furniture={args.furniture}, noise={args.noise}){', no scale' if args.no_scale else ''}")
    for k in ("unmatched", "bad line", "bad border"):
        print(f"  {k:>10}: {tot[k]:4d} of {n}")
    print(f"  worst matched: angle {worst['angle']:.1f} deg, length {worst['length']:.2f} px, "
          f"border {worst['border']:.2f} px")


if __name__ == "__main__":
    main()
