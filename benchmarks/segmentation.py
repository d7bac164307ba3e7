"""Room segmentation quality on the IPA room-segmentation maps and the rose2-dev scans.

For every map ``X`` in ``../shared/data/rooms/ipa`` (relative to the repo
root) the plans ``X.png`` (unfurnished) and ``X_furnitures.png`` are read
with :func:`indoortopo.io.read_floorplan` (default threshold), segmented with
:func:`indoortopo.topology.rooms.segment_rooms` for each method, and scored with
:func:`indoortopo.evaluate.evaluate` against the rooms of
``X_gt_segmentation.png`` (:func:`indoortopo.evaluate.truth_from_lines`; the
furnished plan is scored against the same, unfurnished ground truth).  As in
Bormann et al. (ICRA 2016), segments and rooms of at most 100 pixels are
ignored and the predicted labels are *not* restricted to the ground truth's
free pixels.

The rose2-dev maps (``../shared/data/rooms/rose2-dev``: real, cluttered,
partial robot scans of two buildings, 0 occupied / 205 unknown / 254 free)
are read the same way (the unknown grey is detected, so the default job
segments them as scans), scored against ``X_gt_colored.png``
(:func:`indoortopo.evaluate.truth_from_colours`) with the same evaluator and
printed per map, per building and as the mean of the 29 maps beside the ipa
tables, with 0.05 m pixels as a user who guesses would give.

Usage::

    PYTHONPATH=toolkit python benchmarks/segmentation.py [--method paper] [--json out.json]

Without the data folder the benchmark prints why and exits with status 0.
"""

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from indoortopo import io, synthetic
from indoortopo.topology import rooms
from indoortopo.evaluate import evaluate, read_truth

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT.parent / "shared" / "data" / "rooms" / "ipa"
ROSE2 = ROOT.parent / "shared" / "data" / "rooms" / "rose2-dev"
MIN_SIZE = 100
# Resolution of the IPA maps (../shared/data/README.md); the PNGs do not store it.  The
# merge method's metric options (specks, openings, furniture) use it.
PIXEL_SIZE = 0.05
# What is scored: name -> (method, segment_rooms options).  "default" is what
# `indoortopo rooms` and rooms_job do on a plan in metres (merge with openings and
# furniture); the others take it apart.
# The default passes the plan's unknown mask (a scan is segmented as one); the
# parts are scored as drawings (scan=False), as before scans were told apart.
VARIANT_METHODS = {
    "default": ("merge", {"pixel_size": PIXEL_SIZE}),
    "paper": ("paper", {"scan": False}),
    "merge-plain": ("merge", {"pixel_size": PIXEL_SIZE, "openings": False, "furniture": False, "scan": False}),
    "merge+openings": ("merge", {"pixel_size": PIXEL_SIZE, "openings": True, "furniture": False, "scan": False}),
    "merge+furniture": ("merge", {"pixel_size": PIXEL_SIZE, "openings": False, "furniture": True, "scan": False}),
    "as-drawing": ("merge", {"pixel_size": PIXEL_SIZE, "scan": False}),
}
ROSE2_TARGETS = (0.95, 0.90, 0.70, 0.75)  # recall, precision, mIoU, F1 of the issue (ROSE2: 94.0/89.0/65.4/72.6)


def _segment(plan, name):
    method, options = VARIANT_METHODS[name]
    return rooms.segment_rooms(plan.free, method=method, unknown=plan.unknown, **options)


TARGETS = {"unfurnished": (0.97, 0.97, 0.90, 0.93), "furnished": (0.94, 0.95, 0.85, 0.88)}
VARIANTS = (("unfurnished", ""), ("furnished", "_furnitures"))

# Published for comparison (Bormann et al. 2016, Voronoi method, unfurnished).
PUBLISHED = "published Voronoi (Bormann et al. 2016), unfurnished: recall 95.0, precision 94.8"


def maps_in(folder):
    """Names X with X.png, X_furnitures.png and X_gt_segmentation.png, sorted."""
    names = []
    for gt in sorted(folder.glob("*_gt_segmentation.png")):
        name = gt.name[: -len("_gt_segmentation.png")]
        if (folder / f"{name}.png").is_file():
            names.append(name)
    return names


def run(folder, methods):
    results = []
    for name in maps_in(folder):
        truth = read_truth(folder / f"{name}_gt_segmentation.png", fmt="lines")
        for variant, suffix in VARIANTS:
            plan = folder / f"{name}{suffix}.png"
            if not plan.is_file():
                print(f"  skip {plan.name}: not found", file=sys.stderr)
                continue
            fp = io.read_floorplan(plan)
            for method in methods:
                t0 = time.perf_counter()
                seg = _segment(fp, method)
                seconds = time.perf_counter() - t0
                scores = evaluate(seg.labels, truth, min_size=MIN_SIZE)
                row = {"map": name, "variant": variant, "method": method, "seconds": seconds}
                row.update(scores.as_dict())
                results.append(row)
    return results


def rose2_maps(folder):
    """Names X with X.png and X_gt_colored.png in the rose2-dev folder, sorted by building then map number."""
    names = [gt.name[: -len("_gt_colored.png")] for gt in folder.glob("*_gt_colored.png")]
    names = [n for n in names if (folder / f"{n}.png").is_file()]
    return sorted(names, key=lambda n: (building(n), int(n.rsplit("map", 1)[1]) if n.rsplit("map", 1)[1].isdigit()
                                        else 0, n))


def building(name):
    """The building of a rose2-dev map: its name up to ``_map``."""
    return name.split("_map")[0]


def run_rose2(folder, methods):
    results = []
    for name in rose2_maps(folder):
        truth = read_truth(folder / f"{name}_gt_colored.png", fmt="colour")
        fp = io.read_floorplan(folder / f"{name}.png")
        for method in methods:
            t0 = time.perf_counter()
            seg = _segment(fp, method)
            seconds = time.perf_counter() - t0
            row = {"map": name, "variant": building(name), "method": method, "seconds": seconds}
            row.update(evaluate(seg.labels, truth, min_size=MIN_SIZE).as_dict())
            results.append(row)
    return results


def _pct(x):
    return f"{100 * x:5.1f}"


def _num(x):
    return f"{x:d}" if isinstance(x, int) else f"{x:.1f}"


HEADER = f"{'map':<20} {'variant':<12} {'method':<16} {'recall':>6} {'prec':>6} {'mIoU':>6} {'F1':>6} " \
         f"{'segs':>5} {'rooms':>5} {'over':>4} {'under':>5} {'time s':>7}"


def _line(label, variant, method, r):
    return (
        f"{label:<20} {variant:<12} {method:<16} {_pct(r['recall']):>6} {_pct(r['precision']):>6} "
        f"{_pct(r['mean_iou']):>6} {_pct(r['f1']):>6} {_num(r['n_segments']):>5} {_num(r['n_rooms']):>5} "
        f"{_num(r['over_segmented']):>4} {_num(r['under_segmented']):>5} {r['seconds']:>7.2f}"
    )


def summarise(results):
    """Mean of every score per (variant, method)."""
    keys = ("recall", "precision", "recall_pixel", "precision_pixel", "mean_iou", "f1", "n_segments",
            "n_rooms", "n_matched", "over_segmented", "under_segmented", "seconds")
    means = []
    groups = {}
    for r in results:
        groups.setdefault((r["variant"], r["method"]), []).append(r)
    for (variant, method), rows in groups.items():
        m = {"variant": variant, "method": method, "maps": len(rows)}
        for k in keys:
            m[k] = float(np.mean([r[k] for r in rows]))
        means.append(m)
    return means


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--method", action="append", choices=list(VARIANT_METHODS),
                        help="method variant to score (repeatable; default: all of them)")
    parser.add_argument("--json", metavar="OUT", help="also write per-map rows and means to this .json file")
    parser.add_argument("--data", metavar="DIR", default=str(DATA), help=f"map folder (default {DATA})")
    parser.add_argument("--rose2", metavar="DIR", default=str(ROSE2),
                        help=f"rose2-dev folder (default {ROSE2}); skipped when absent")
    parser.add_argument("--skip-ipa", action="store_true", help="score the rose2-dev maps only")
    args = parser.parse_args(argv)
    folder = Path(args.data)
    if args.json:
        io.check_output_path(args.json, "json")  # fail before the long run
    methods = args.method or list(VARIANT_METHODS)
    names = [] if args.skip_ipa or not folder.is_dir() else maps_in(folder)
    if not names:
        print(f"ipa maps skipped: no X.png + X_gt_segmentation.png maps in {folder}")
    # Warm up (numba compiles on first use) so the times are per map, not per session.
    warm = io.floorplan_from_array(synthetic.office_floor((200, 300), seed=0, furniture=0.3).free)
    scan = np.zeros(warm.shape, bool)
    scan[:, :20] = ~warm.free[:, :20]
    for method in methods:
        _segment(warm, method)  # doors and tables: every kernel
        _segment(io.Floorplan(warm.free, warm.transform, None, "warm", scan), method)  # and a scan
    results = []
    if names:
        print(f"{len(names)} maps in {folder}; methods: {', '.join(methods)}; min_size {MIN_SIZE} px")
        results = run(folder, methods)
    rose2 = Path(args.rose2)
    scans = run_rose2(rose2, methods) if rose2.is_dir() and rose2_maps(rose2) else []
    if not scans:
        print(f"rose2-dev maps skipped: no X.png + X_gt_colored.png maps in {rose2}")
    if not results and not scans:
        return 0
    if results:
        _ipa_tables(results)
    if scans:
        _rose2_tables(scans, rose2)
    if args.json:
        io.write_json(args.json, {"data": str(folder), "rose2": str(rose2), "min_size": MIN_SIZE,
                                  "maps": results, "means": summarise(results),
                                  "rose2_maps": scans, "rose2_means": summarise(scans + [
                                      dict(r, variant="all") for r in scans])})
        print(f"wrote {args.json}")
    return 0


def _rose2_tables(scans, folder):
    print()
    print(f"rose2-dev: {len(rose2_maps(folder))} cluttered robot scans in {folder} (0.05 m pixels assumed), "
          f"colour ground truth, min_size {MIN_SIZE} px")
    print(HEADER.replace("variant     ", "building    "))
    for r in scans:
        print(_line(r["map"], r["variant"], r["method"], r))
    means = summarise(scans + [dict(r, variant="all") for r in scans])
    print()
    print("rose2-dev means per building and over all maps (%; target = the issue's, ROSE2 94.0/89.0/65.4/72.6)")
    print(f"{'building':<12} {'method':<16} {'maps':>4} {'recall':>6} {'prec':>6} {'mIoU':>6} {'F1':>6} "
          f"{'time s':>7}  target")
    for m in sorted(means, key=lambda m: (m["variant"] == "all", m["variant"], m["method"])):
        got = (m["recall"], m["precision"], m["mean_iou"], m["f1"])
        ok = "met" if all(g >= t for g, t in zip(got, ROSE2_TARGETS)) else "not met"
        print(f"{m['variant']:<12} {m['method']:<16} {m['maps']:>4} " + " ".join(f"{_pct(v):>6}" for v in got)
              + f" {m['seconds']:>7.2f}  " + "/".join(f"{100 * t:.0f}" for t in ROSE2_TARGETS) + f" {ok}")


def _ipa_tables(results):
    print(HEADER)
    for r in results:
        print(_line(r["map"], r["variant"], r["method"], r))
    means = summarise(results)
    print()
    print("means over maps (scores in %, segs/rooms per map, time = segment_rooms per map)")
    print(HEADER)
    for m in means:
        print(_line(f"mean of {m['maps']}", m["variant"], m["method"], m))
    print(PUBLISHED)
    print()
    print("methods table (means over maps, %; target = the issue's; 'met' if all four are)")
    print(f"{'variant':<12} {'method':<16} {'recall':>6} {'prec':>6} {'mIoU':>6} {'F1':>6} {'time s':>7}  target")
    for m in sorted(means, key=lambda m: (m["variant"] != "unfurnished", m["method"])):
        goal = TARGETS[m["variant"]]
        got = (m["recall"], m["precision"], m["mean_iou"], m["f1"])
        ok = "met" if all(g >= t for g, t in zip(got, goal)) else "not met"
        print(f"{m['variant']:<12} {m['method']:<16} " + " ".join(f"{_pct(v):>6}" for v in got)
              + f" {m['seconds']:>7.2f}  " + "/".join(f"{100 * t:.0f}" for t in goal) + f" {ok}")


if __name__ == "__main__":
    sys.exit(main())
