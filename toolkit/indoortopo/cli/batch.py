"""``indoortopo batch``: rooms (and hotspots) for a building portfolio on Dask distributed."""

import sys
import time
import warnings

from ..errors import ArgumentError, IndoorTopoError
from . import options

__all__ = ["ProgressBar"]

_EPILOG = """\
manifest:
  a CSV with a header row, or a YAML list (or {defaults: ..., plans: [...]}),
  with the columns
    path            plan file (relative to the manifest) or http(s) URL [required]
    building,floor  attributes of the merged portfolio
    id              output name (default BUILDING_FLOOR, else the file stem)
    pixel_size, band, free_threshold, invert   reading options
    method          room method (merge or paper)
    events, events_layer   point layer for the hotspots job of this floor
  or a folder: every plan file in it (building = folder name, floor = stem).
  The reading options below fill the cells a manifest leaves empty.

outputs (OUTDIR):
  plans/PLAN.gpkg            rooms, doors, adjacency of each plan
  plans/PLAN_hotspots.gpkg   hot spots of plans with events (+ _global.csv/.json)
  records/PLAN.json          completion record (input checksum, options) or failure
  summary.csv, errors.csv    one row per plan; plan, kind, message per failure
  --merge P.gpkg             all rooms and doors with plan, building, floor fields
                             (one layer pair per CRS unless --target-crs) and a
                             'summary' table

rerunning the same command skips the plans that are complete, so an interrupted
batch resumes where it stopped; --retry-failed runs only the failures.  A plan
whose output no longer has the size and SHA-256 recorded when it was written
(truncated, emptied, replaced) is computed again; --merge leaves out (and
names) a plan whose output cannot be read and merges the rest.  A plan whose
worker died is retried once alone on a fresh worker; a plan needing more than
a worker's memory limit less the worker's own ~0.4-0.6 GB is refused.

cluster:
  default: a local cluster of worker processes sized to this machine;
  --scheduler tcp://HOST:8786 uses a running cluster (dask scheduler / dask
  worker, dask-jobqueue, Kubernetes); every worker must see the plan files and
  OUTDIR under the same paths.  Start remote workers with
  '--resources MEMORY=<bytes>' so plans are placed by their memory estimate.

example:
  indoortopo batch portfolio.csv -o out --workers 4 --memory-limit 4GB \\
      --merge portfolio.gpkg --target-crs EPSG:25832"""


class ProgressBar:
    """A text progress bar over plans, drawn on a terminal (plain lines otherwise)."""

    def __init__(self, stream=None, width=30):
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.t0 = time.perf_counter()
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.failed = 0
        self._open = False

    def __call__(self, fraction, message):
        if ": failed" in message or ": refused" in message:
            self.failed += 1
        fill = int(round(self.width * fraction))
        bar = "#" * fill + "-" * (self.width - fill)
        extra = f", {self.failed} failed" if self.failed else ""
        line = (f"[{bar}] {100 * fraction:3.0f}% {time.perf_counter() - self.t0:7.1f} s"
                f"{extra}  {message}")
        if self.tty:
            self.stream.write("\r" + line[:200].ljust(120))
            self._open = True
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def close(self):
        if self._open:
            self.stream.write("\n")
            self.stream.flush()
            self._open = False


def add_arguments(p):
    options.describe(
        p, "Run the rooms job (and the hotspots job where a floor has an events layer) "
           "on every plan of a manifest or folder, in parallel on Dask distributed "
           "(a local cluster or a running one), writing one GeoPackage per plan; "
           "failures are recorded and the rest go on, reruns skip completed plans.", _EPILOG)
    p.add_argument("manifest", metavar="MANIFEST", help="manifest .csv / .yaml, or a folder of plans")
    options.output(p, metavar="OUTDIR", help="output folder")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="address of a running Dask scheduler (default: start a local cluster)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="worker processes of the local cluster (default: CPU count)")
    p.add_argument("--memory-limit", metavar="SIZE",
                   help="memory limit per local worker, e.g. 4GB (default: memory / workers)")
    p.add_argument("--retry-failed", action="store_true", help="run only the plans that failed before")
    p.add_argument("--merge", metavar="PORTFOLIO.gpkg", help="also merge all plans into one GeoPackage")
    p.add_argument("--target-crs", metavar="CRS",
                   help="reproject the merged layers to this CRS (e.g. EPSG:25832)")
    p.add_argument("--method", metavar="NAME", help="room method for plans that name none (default merge)")
    p.add_argument("--permutations", type=int, default=999, metavar="N",
                   help="permutations of the hotspots job (default 999)")
    options.seed(p, help="random seed of the hotspots job")
    p.add_argument("--no-dashboard", action="store_true", help="do not serve the Dask dashboard")
    options.reading(p, crs=False)
    p.set_defaults(run=run)


def run(args, progress):
    from .. import batch  # lazy: start-up: the command's work, not its parser

    if getattr(args, "unknown", "auto") != "auto":
        raise ArgumentError("--unknown does not apply to batch: each plan's unknown grey is detected "
                            "(auto); remove --unknown")
    defaults = {}
    for key in ("pixel_size", "band", "free_threshold", "method"):
        value = getattr(args, key, None)
        if value is not None:
            defaults[key] = value
    if args.invert:
        defaults["invert"] = True
    bar = None if args.quiet else ProgressBar()
    shown = {"link": False}

    def report(fraction, message):
        if bar is None:
            return
        if "dashboard http" in message and not shown["link"]:
            shown["link"] = True
            link = message.split("dashboard ", 1)[1]
            print(f"indoortopo batch: Dask dashboard at {link}", file=sys.stderr, flush=True)
        bar(fraction, message)

    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", batch.BatchWarning)
            result = batch.run_batch(
                args.manifest, args.output, scheduler=args.scheduler, workers=args.workers,
                memory_limit=args.memory_limit, retry_failed=args.retry_failed, merge=args.merge,
                target_crs=args.target_crs, dashboard=not args.no_dashboard,
                hotspot_options={"permutations": args.permutations, "seed": args.seed},
                progress=report, **defaults)
    finally:
        if bar is not None:
            bar.close()
    for w in caught:
        if issubclass(w.category, batch.BatchWarning):
            print(f"indoortopo batch: warning: {w.message}", file=sys.stderr)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    counts = ", ".join(f"{result.count(s)} {s}" for s in ("done", "skipped", "failed", "refused",
                                                          "pending") if result.count(s))
    print(f"{len(result.outcomes)} plans: {counts}; {result.seconds:.1f} s on {result.workers} "
          f"workers; outputs in {result.output}")
    for o in result.failed:
        print(f"  {o.plan_id}: {o.error_kind}: {o.error_message}")
    for o in result.outcomes:
        for note in o.warnings if o.status == "done" else ():
            print(f"indoortopo batch: warning: {o.plan_id}: {note}", file=sys.stderr)
    if result.merged is not None:
        print(f"portfolio: {result.merged}")
    if result.failed:
        raise BatchFailedError(
            f"{len(result.failed)} of {len(result.outcomes)} plans failed (see "
            f"{result.output / 'errors.csv'}); fix them and rerun with --retry-failed")
    return result


class BatchFailedError(IndoorTopoError, RuntimeError):
    """Some plans of a batch failed (the others are complete)."""
