"""Batch processing of building portfolios on Dask distributed.

A *portfolio* is a list of floor plans (a manifest or a folder).  For each
plan the rooms job runs (and the hotspots job where an events layer is
given), each writing one GeoPackage into an output folder.  The plans run as
independent tasks on a :mod:`dask.distributed` cluster: by default a
``LocalCluster`` sized to the machine, or any running cluster given by its
scheduler address (``dask scheduler`` / ``dask worker``, dask-jobqueue,
Kubernetes) -- through exactly the same code.

Output folder layout::

    OUTDIR/plans/<plan>.gpkg                 rooms, doors, adjacency
    OUTDIR/plans/<plan>_hotspots.gpkg        hotspots (only with events),
    OUTDIR/plans/<plan>_hotspots_global.csv  ... and .json
    OUTDIR/records/<plan>.json               completion / failure record
    OUTDIR/summary.csv                       one row per plan
    OUTDIR/errors.csv                        plan, kind, message of each failure

Functions
---------
* :func:`read_manifest` -- plans from a CSV or YAML manifest;
  :func:`plans_from_folder` -- every floor plan file of a folder.
* :func:`estimate_memory` -- working memory of a plan from its raster header.
* :func:`run_batch` -- run the plans, skipping completed ones.
* :func:`merge_outputs` -- one portfolio GeoPackage with building and floor
  attributes, grouped per CRS or reprojected, plus a ``summary`` table.

Notes
-----
*Failure isolation.*  Every error inside a plan's task is caught on the
worker and recorded (plan, error kind, message); a lost worker (killed for
memory, crashed) is recorded as ``KilledWorker`` once Dask gives up on the
task.  The other plans go on.

*Resume.*  The record ``records/<plan>.json`` is written atomically after the
plan's GeoPackage; it holds the SHA-256 checksum of the input (and of the
events file), the options, and the size and SHA-256 of every output file.
A rerun skips a plan whose record says ``done``, whose checksum and options
are unchanged and whose outputs are byte for byte what was written; a plan
whose output was truncated, emptied, replaced or deleted is computed again
(and said so).  ``retry_failed=True`` runs only the plans whose record says
``failed`` (and those with damaged outputs).  A task that Dask runs a second
time (its result was lost with a worker) finds its record and returns it.

*Lost workers.*  A plan whose worker died (``KilledWorker``) is submitted once
more, alone on a fresh worker (the idle worker using the least memory, such
as one its nanny just restarted), before it is
recorded as failed; finished plans are never submitted again.

*Order.*  Plans are submitted largest first (by their memory estimate), so
the biggest plans do not start last and stretch the end of the batch.

*Memory.*  A plan's estimate is ``jobs.BYTES_PER_PIXEL`` x its pixels, read
from the raster header without reading the pixels.  A worker's own memory
(its imported libraries and compiled kernels, measured on every worker after
a warm-up: about 400 MiB on the PyPI stack, 590 MiB on Debian 12's;
:data:`WORKER_BASELINE` if it cannot be measured) is not available to plans:
a plan whose estimate exceeds what every worker can give it (the memory at
which Dask's nanny ends the worker, 95 % of its limit, minus that baseline)
is refused before anything is submitted.  When the workers declare a
``MEMORY`` resource (the local cluster does; start remote workers with
``dask worker ... --resources MEMORY=4e9``) every task asks for its estimate
plus the baseline, so a worker never runs more plans at once than fit.

*Files.*  Workers read the plans and write the outputs themselves, so every
worker must see the manifest's paths and the output folder under the same
names (a shared file system); ``http(s)://`` plans are downloaded by the
worker.
"""

import contextlib
import datetime as _dt
import hashlib
import json
import math
import os
import re
import shutil
import sys
import tempfile
import time
import urllib.request
import warnings
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path

from .errors import (
    ArgumentError,
    CancelledError,
    FormatError,
    IndoorTopoError,
    InputFileError,
    OutputPathError,
)

__all__ = [
    "PlanSpec",
    "PlanOutcome",
    "BatchResult",
    "MANIFEST_COLUMNS",
    "PLAN_SUFFIXES",
    "read_manifest",
    "plans_from_folder",
    "load_plans",
    "estimate_memory",
    "file_checksum",
    "run_batch",
    "merge_outputs",
    "read_records",
    "BatchWarning",
    "WORKER_BASELINE",
]

MANIFEST_COLUMNS = ("path", "building", "floor", "id", "pixel_size", "band", "free_threshold",
                    "invert", "method", "events", "events_layer")
"""Columns a manifest may have (only ``path`` is required)."""

PLAN_SUFFIXES = (".tif", ".tiff", ".png", ".jpg", ".jpeg", ".bmp", ".gif", ".pgm", ".yaml",
                 ".yml", ".map")
"""File suffixes that :func:`plans_from_folder` takes as floor plans."""

_READING = ("pixel_size", "band", "free_threshold", "invert")
_STOP_FILE = ".indoortopo-stop"
_RECORD_VERSION = 2

#: Resident memory of a worker process with indoortopo's libraries imported and
#: its kernels compiled (bytes), used when the workers cannot measure it: 400 MiB
#: measured on the PyPI stack, 590 MiB on Debian 12's.
WORKER_BASELINE = 600 * 2**20


# ---------------------------------------------------------------------------
# Plans
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class PlanSpec:
    """One floor plan of a portfolio and how to read and process it.

    Attributes
    ----------
    plan_id : str
        Unique name of the plan in the batch (file names of its outputs):
        letters, digits, ``_``, ``-`` and ``.``.
    path : str
        Plan file (absolute) or ``http(s)://`` URL.
    building, floor : str
        Attributes carried into the merged portfolio.
    pixel_size, band, free_threshold, invert
        Reading options, as for :func:`indoortopo.io.read_floorplan`.
    method : str
        Room method (:data:`indoortopo.rooms.METHODS`).
    events : str or None
        Point layer of events for the hotspots job.
    events_layer : str or None
        Layer of a multi-layer events file.
    """

    plan_id: str
    path: str
    building: str = ""
    floor: str = ""
    pixel_size: "float | None" = None
    band: "int | None" = None
    free_threshold: "float | None" = None
    invert: bool = False
    method: str = "merge"
    events: "str | None" = None
    events_layer: "str | None" = None

    @property
    def is_url(self):
        return _is_url(self.path)


def _is_url(path):
    return str(path).lower().startswith(("http://", "https://"))


_ID_BAD = re.compile(r"[^A-Za-z0-9_.-]+")


def _slug(text):
    s = _ID_BAD.sub("_", str(text)).strip("._")
    return s or "plan"


def _blank(v):
    # (a NaN is not blank: '.nan' in a YAML manifest is refused as a number, not ignored)
    return v is None or (isinstance(v, str) and not v.strip())


def _as_float(v, name, where):
    if _blank(v):
        return None
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise ArgumentError(f"{where}: {name} must be a number, got {_quote(v)}") from None
    if not math.isfinite(x):
        raise ArgumentError(f"{where}: {name} must be a finite number, got {_quote(v)}")
    if x <= 0 and name == "pixel_size":
        raise ArgumentError(f"{where}: {name} must be a positive number, got {_quote(v)}")
    return x


def _as_int(v, name, where):
    if _blank(v):
        return None
    try:
        f = float(v)
    except (TypeError, ValueError):
        f = float("nan")
    if not f.is_integer() or isinstance(v, bool):
        raise ArgumentError(f"{where}: {name} must be an integer, got {_quote(v)}")
    return int(f)


def _as_bool(v, name, where):
    if _blank(v):
        return None
    if isinstance(v, bool):
        return v
    s = str(v).strip().lower()
    if s in ("1", "true", "yes", "y", "t"):
        return True
    if s in ("0", "false", "no", "n", "f"):
        return False
    raise ArgumentError(f"{where}: {name} must be true/false (or 1/0, yes/no), got {_quote(v)}")


def _quote(value, limit=80):
    from .io import short_repr
    return short_repr(value, limit)


def _resolve(path, base):
    if _blank(path):
        return None
    s = str(path).strip()
    if _is_url(s):
        return s
    p = Path(s).expanduser()
    if not p.is_absolute():
        p = Path(base) / p
    return str(p.resolve())


def _spec(row, base, defaults, where):
    row = {str(k).strip().lower(): v for k, v in row.items() if k is not None}
    unknown = sorted(set(row) - set(MANIFEST_COLUMNS))
    if unknown:
        raise ArgumentError(f"{where}: unknown column(s) {', '.join(unknown)}; the columns are "
                            f"{', '.join(MANIFEST_COLUMNS)}")
    merged = dict(defaults)
    for k, v in row.items():
        if not _blank(v):
            merged[k] = v
    path = _resolve(merged.get("path"), base)
    if path is None:
        raise ArgumentError(f"{where}: the plan path is empty; every row needs a 'path'")
    building = "" if _blank(merged.get("building")) else str(merged["building"]).strip()
    floor = "" if _blank(merged.get("floor")) else str(merged["floor"]).strip()
    if not _blank(merged.get("id")):
        plan_id = _slug(merged["id"])
    else:
        stem = Path(path.split("?")[0]).stem
        parts = [p for p in (building, floor) if p]
        plan_id = _slug("_".join(parts) if parts else stem)
    invert = _as_bool(merged.get("invert"), "invert", where)
    method = "merge" if _blank(merged.get("method")) else str(merged["method"]).strip()
    from .rooms import METHODS
    if method not in METHODS:
        raise ArgumentError(f"{where}: method must be one of {', '.join(map(repr, METHODS))}, "
                            f"got {_quote(method)}")
    return PlanSpec(
        plan_id=plan_id, path=path, building=building, floor=floor,
        pixel_size=_as_float(merged.get("pixel_size"), "pixel_size", where),
        band=_as_int(merged.get("band"), "band", where),
        free_threshold=_as_float(merged.get("free_threshold"), "free_threshold", where),
        invert=bool(invert), method=method,
        events=_resolve(merged.get("events"), base),
        events_layer=None if _blank(merged.get("events_layer")) else str(merged["events_layer"]),
    )


def _unique(specs, source):
    seen = {}
    for s in specs:
        if s.plan_id in seen:
            raise ArgumentError(
                f"{source}: two plans get the id {s.plan_id!r} ({seen[s.plan_id]} and {s.path}); "
                "give each row a distinct 'id' (or distinct building/floor)")
        seen[s.plan_id] = s.path
    if not specs:
        raise ArgumentError(f"{source} lists no plan")
    return tuple(specs)


def read_manifest(path, **defaults):
    """Read the plans of a CSV or YAML manifest.

    Parameters
    ----------
    path : str or os.PathLike
        ``.csv`` with a header row, or ``.yaml``/``.yml`` holding a list of
        mappings or a mapping ``{"defaults": {...}, "plans": [...]}``.
        Columns / keys: :data:`MANIFEST_COLUMNS`; only ``path`` is needed.
        Relative paths are relative to the manifest's folder.
    **defaults
        Values for empty cells (e.g. ``pixel_size=0.05``), overridden by the
        manifest's own ``defaults`` and by each row.

    Returns
    -------
    tuple of PlanSpec

    Raises
    ------
    InputFileError
        The manifest does not exist.
    FormatError
        Not CSV/YAML, or malformed.
    ArgumentError
        Unknown column, bad value, duplicate plan id, no plan.

    Notes
    -----
    The plan id is the ``id`` column, else ``<building>_<floor>``, else the
    file stem, with characters other than letters, digits, ``_``, ``-`` and
    ``.`` replaced by ``_``.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "m.csv").write_text("path,building,floor,pixel_size\\nf1.png,HQ,1,0.05\\n")
    >>> [(s.plan_id, s.building, s.floor, s.pixel_size) for s in read_manifest(d / "m.csv")]
    [('HQ_1', 'HQ', '1', 0.05)]
    """
    p = Path(os.fspath(path)).expanduser()
    if not p.is_file():
        raise InputFileError(f"manifest {p} does not exist (or is not a file)")
    base = p.resolve().parent
    suffix = p.suffix.lower()
    rows = []
    if suffix == ".csv":
        from .io import iter_csv
        with contextlib.closing(iter_csv(p, what="CSV manifest")) as records:
            fieldnames = next(records)
            if not fieldnames or "path" not in [f.strip().lower() for f in fieldnames]:
                raise FormatError(f"manifest {p} needs a header row with a 'path' column "
                                  f"(columns: {', '.join(MANIFEST_COLUMNS)})")
            for i, row in records:
                if None in row:
                    raise FormatError(f"manifest {p}, line {i}: more cells than header columns")
                if all(_blank(v) for v in row.values()):
                    continue
                rows.append((f"manifest {p}, line {i}", row))
    elif suffix in (".yaml", ".yml"):
        from .io import read_yaml
        doc = read_yaml(p, what="YAML manifest")
        if isinstance(doc, Mapping):
            extra = sorted(set(doc) - {"defaults", "plans"})
            if extra:
                raise FormatError(f"YAML manifest {p}: unknown key(s) {_quote(extra, 200)}; "
                                  "use 'defaults' and 'plans'")
            d = doc.get("defaults") or {}
            if not isinstance(d, Mapping):
                raise FormatError(f"YAML manifest {p}: 'defaults' must be a mapping")
            defaults = {**defaults, **{str(k).lower(): v for k, v in d.items()}}
            doc = doc.get("plans")
        if not isinstance(doc, list):
            raise FormatError(f"YAML manifest {p} must be a list of plans or have a 'plans' list")
        for i, row in enumerate(doc, start=1):
            if isinstance(row, str):
                row = {"path": row}
            if not isinstance(row, Mapping):
                raise FormatError(f"YAML manifest {p}, plan {i}: expected a mapping or a path, "
                                  f"got {type(row).__name__}")
            rows.append((f"manifest {p}, plan {i}", row))
    else:
        raise FormatError(f"manifest {p} must be a .csv or .yaml/.yml file")
    bad = sorted(set(k.lower() for k in defaults) - set(MANIFEST_COLUMNS))
    if bad:
        raise ArgumentError(f"unknown default(s) {', '.join(bad)}; use {', '.join(MANIFEST_COLUMNS)}")
    return _unique([_spec(row, base, defaults, where) for where, row in rows], f"manifest {p}")


def plans_from_folder(folder, **defaults):
    """Every floor plan file (:data:`PLAN_SUFFIXES`) directly in ``folder``, sorted by name.

    ``building`` defaults to the folder's name and ``floor`` to the file
    stem; the plan id is the file stem.  A ROS ``.yaml`` takes its image
    with it: images named by a YAML of the folder are not listed separately.

    Returns
    -------
    tuple of PlanSpec
    """
    p = Path(os.fspath(folder)).expanduser()
    if not p.is_dir():
        raise InputFileError(f"plan folder {p} does not exist (or is not a folder)")
    p = p.resolve()  # the plan paths below are made relative to it again by _spec
    files = sorted(f for f in p.iterdir() if f.is_file() and f.suffix.lower() in PLAN_SUFFIXES)
    named = set()
    for f in files:
        if f.suffix.lower() in (".yaml", ".yml"):
            try:
                from .io import read_yaml
                image = (read_yaml(f, what="ROS map YAML") or {}).get("image")
                if isinstance(image, str) and image:
                    named.add((p / image).resolve())
            except Exception:  # a broken YAML fails in its own task
                pass
    rows = [{"path": str(f), "id": f.stem, "floor": f.stem} for f in files if f.resolve() not in named]
    defaults = {"building": p.resolve().name, **defaults}
    return _unique([_spec(r, p, defaults, f"plan {r['path']}") for r in rows], f"plan folder {p}")


def load_plans(plans, **defaults):
    """Plans from a manifest path, a folder, or a sequence of :class:`PlanSpec`."""
    if isinstance(plans, (str, os.PathLike)):
        p = Path(os.fspath(plans)).expanduser()
        if p.is_dir():
            return plans_from_folder(p, **defaults)
        return read_manifest(p, **defaults)
    try:
        specs = list(plans)
    except TypeError:
        raise ArgumentError(f"plans must be a manifest path, a folder or PlanSpecs, got {plans!r}") from None
    if not all(isinstance(s, PlanSpec) for s in specs):
        raise ArgumentError("plans must be PlanSpec objects (or a manifest path / folder)")
    return _unique(specs, "plans")


# ---------------------------------------------------------------------------
# Memory estimate and checksums
# ---------------------------------------------------------------------------


def _header_shape(path):
    """(rows, cols) of a plan from its header, without reading the pixels (:func:`indoortopo.io.plan_shape`)."""
    from .io import plan_shape
    return plan_shape(path)


def estimate_memory(plan):
    """Estimated working memory of the rooms job on a plan, in bytes (None if unknown).

    ``jobs.BYTES_PER_PIXEL`` times the pixels of the raster, read from its
    header (rasterio opens it without reading the pixels; ROS YAML: the
    image it names; Moving AI: the ``height``/``width`` lines).  None for a
    URL or a file whose header cannot be read (its task then reports why).

    Parameters
    ----------
    plan : PlanSpec or str or os.PathLike

    Examples
    --------
    >>> estimate_memory("no-such-plan.tif") is None
    True
    """
    from .jobs import BYTES_PER_PIXEL
    path = plan.path if isinstance(plan, PlanSpec) else os.fspath(plan)
    if _is_url(path):
        return None
    try:
        rows, cols = _header_shape(path)
    except Exception:
        return None
    return int(rows) * int(cols) * BYTES_PER_PIXEL


def file_checksum(path):
    """SHA-256 hex digest of a file (read in 1 MiB chunks); see :func:`indoortopo.io.file_checksum`."""
    from .io import file_checksum as checksum
    return checksum(path)


def _input_checksum(path):
    """Checksum of a plan; a ROS YAML includes its image."""
    p = Path(path)
    digest = file_checksum(p)
    if p.suffix.lower() in (".yaml", ".yml"):
        try:
            from .io import read_yaml
            image = p.parent / str(read_yaml(p, what="ROS map YAML")["image"])
            digest = hashlib.sha256((digest + file_checksum(image)).encode()).hexdigest()
        except Exception:
            pass
    return digest


def _format_bytes(n):
    from .io import format_bytes as fmt
    return fmt(n)


# ---------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class PlanOutcome:
    """What happened to one plan in a batch run.

    ``status`` is ``"done"`` (computed now), ``"skipped"`` (complete from an
    earlier run), ``"failed"`` (recorded with ``error_kind`` and
    ``error_message``), ``"refused"`` (estimate above every worker's memory)
    ``"cancelled"`` (the batch was stopped first) or ``"pending"`` (not run:
    ``retry_failed`` runs only failures).  ``seconds`` is the
    task's run time on its worker (``cpu_seconds`` its CPU time: less than
    ``seconds`` when other processes compete for the cores); ``peak_memory``
    the worker process's peak
    resident memory in bytes after the task.  ``warnings`` are what the
    hotspots job said about the input (events without a CRS assumed in the
    rooms' coordinates, events outside every room, reprojection).
    """

    plan_id: str
    building: str
    floor: str
    path: str
    status: str
    output: "str | None" = None
    hotspots: "str | None" = None
    rooms: "int | None" = None
    doors: "int | None" = None
    free_area: "float | None" = None
    crs: "str | None" = None
    seconds: "float | None" = None
    cpu_seconds: "float | None" = None
    estimate: "int | None" = None
    worker: "str | None" = None
    peak_memory: "int | None" = None
    error_kind: "str | None" = None
    error_message: "str | None" = None
    finished: "str | None" = None
    warnings: tuple = ()


SUMMARY_COLUMNS = ("plan", "building", "floor", "status", "rooms", "doors", "free_area", "seconds",
                   "error_kind", "error_message", "output")


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Result of :func:`run_batch`.

    Attributes
    ----------
    output : pathlib.Path
        The output folder.
    outcomes : tuple of PlanOutcome
        One per plan, in manifest order.
    seconds : float
        Wall time of the run.
    workers : int
        Workers of the cluster (0 if nothing had to be computed).
    dashboard : str
        Dask dashboard link ("" if none).
    merged : pathlib.Path or None
        The portfolio GeoPackage, if merged.
    """

    output: Path
    outcomes: tuple
    seconds: float
    workers: int
    dashboard: str = ""
    merged: "Path | None" = None

    def count(self, status):
        """Number of plans with this status."""
        return sum(o.status == status for o in self.outcomes)

    @property
    def failed(self):
        """Outcomes of plans that failed or were refused."""
        return tuple(o for o in self.outcomes if o.status in ("failed", "refused"))

    @property
    def ok(self):
        """True if every plan is complete (done or skipped)."""
        return all(o.status in ("done", "skipped") for o in self.outcomes)

    def summary(self):
        """The summary table as a pandas DataFrame (columns :data:`SUMMARY_COLUMNS`)."""
        import pandas as pd
        return pd.DataFrame([_summary_row(o) for o in self.outcomes], columns=list(SUMMARY_COLUMNS))

    def __repr__(self):
        counts = ", ".join(f"{s} {self.count(s)}" for s in ("done", "skipped", "failed", "refused",
                                                             "cancelled") if self.count(s))
        return f"BatchResult({len(self.outcomes)} plans: {counts}; {self.seconds:.1f} s, output={str(self.output)!r})"


def _summary_row(o):
    return {"plan": o.plan_id, "building": o.building, "floor": o.floor, "status": o.status,
            "rooms": o.rooms, "doors": o.doors, "free_area": o.free_area, "seconds": o.seconds,
            "error_kind": o.error_kind, "error_message": o.error_message, "output": o.output}


# ---------------------------------------------------------------------------
# Records
# ---------------------------------------------------------------------------


def _options(spec, hotspot_options):
    """The options that decide a plan's outputs (compared on resume)."""
    from . import __version__
    opts = {k: getattr(spec, k) for k in _READING}
    opts.update(method=spec.method, events=spec.events, events_layer=spec.events_layer,
                indoortopo=__version__)
    if spec.events:
        opts["hotspots"] = dict(sorted(hotspot_options.items()))
    return json.loads(json.dumps(opts))


def _record_path(out, plan_id):
    return Path(out) / "records" / f"{plan_id}.json"


def _read_record(out, plan_id):
    from .io import read_json
    try:
        return read_json(_record_path(out, plan_id), what="batch record")
    except (OSError, ValueError):  # missing or unreadable: the plan runs again
        return None


def read_records(output):
    """All per-plan records of an output folder, as ``{plan_id: dict}``."""
    from .io import read_json
    folder = Path(os.fspath(output)) / "records"
    out = {}
    if folder.is_dir():
        for p in sorted(folder.glob("*.json")):
            try:
                out[p.stem] = read_json(p, what="batch record")
            except (OSError, ValueError):
                continue
    return out


def _now():
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="microseconds")


def _outcome_from_record(spec, rec, status):
    return PlanOutcome(
        plan_id=spec.plan_id, building=spec.building, floor=spec.floor, path=spec.path,
        status=status, output=rec.get("output"), hotspots=rec.get("hotspots"),
        rooms=rec.get("rooms"), doors=rec.get("doors"), free_area=rec.get("free_area"),
        crs=rec.get("crs"), seconds=rec.get("seconds"), cpu_seconds=rec.get("cpu_seconds"),
        estimate=rec.get("estimate"),
        worker=rec.get("worker"), peak_memory=rec.get("peak_memory"),
        error_kind=rec.get("error_kind"), error_message=rec.get("error_message"),
        finished=rec.get("finished"), warnings=tuple(str(w) for w in rec.get("warnings") or ()))


def _record(spec, outcome, checksum, events_checksum, options, outputs=None):
    rec = {"version": _RECORD_VERSION, "plan": spec.plan_id, "path": spec.path,
           "building": spec.building, "floor": spec.floor, "input_sha256": checksum,
           "events_sha256": events_checksum, "options": options}
    rec.update({k: v for k, v in asdict(outcome).items()
                if k not in ("plan_id", "building", "floor", "path")})
    if outputs is not None:
        rec["outputs"] = outputs
    return rec


def _write_record(out, spec, outcome, checksum, events_checksum, options, outputs=None):
    from .io import write_json
    write_json(_record_path(out, spec.plan_id),
               _record(spec, outcome, checksum, events_checksum, options, outputs))


def _fingerprints(files):
    """``{path: {"size": bytes, "sha256": hex}}`` of written outputs (kept in the record)."""
    from .io import file_checksum as checksum
    return {str(f): {"size": Path(f).stat().st_size, "sha256": checksum(f)} for f in files}


def _output_problem(rec):
    """Why the outputs of a ``done`` record cannot be trusted, or None when they are as written.

    Every output must exist with the size and SHA-256 recorded at completion
    (a truncated, emptied, replaced or deleted GeoPackage is caught).
    """
    outputs = rec.get("outputs")
    if not isinstance(outputs, Mapping) or not outputs or rec.get("output") not in outputs:
        return "its record holds no checksum of the output (written by an older indoortopo)"
    from .io import file_checksum as checksum
    for path, want in outputs.items():
        f = Path(path)
        if not f.is_file():
            return f"its output {f} is missing"
        if not isinstance(want, Mapping):
            return f"its record of {f.name} is malformed"
        size = f.stat().st_size
        if size != want.get("size"):
            return f"its output {f} has {size} bytes, {want.get('size')} when it was written"
        if checksum(f) != want.get("sha256"):
            return f"its output {f} changed since it was written (SHA-256 differs)"
    return None


def _complete(rec, options, checksum, events_checksum):
    """(complete, why not): a ``done`` record of the same input and options whose outputs are intact."""
    if not (rec is not None and rec.get("status") == "done" and rec.get("options") == options
            and (checksum is None or rec.get("input_sha256") == checksum)
            and rec.get("events_sha256") == events_checksum and rec.get("output")):
        return False, None
    why = _output_problem(rec)
    return why is None, why


# ---------------------------------------------------------------------------
# The task (runs on a worker)
# ---------------------------------------------------------------------------


def _peak_rss():
    try:
        import resource
        kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return int(kib) * (1 if sys.platform == "darwin" else 1024)
    except (ImportError, OSError, ValueError):
        return None


def _worker_name():
    try:
        from distributed import get_worker
        return str(get_worker().address)
    except (ImportError, ValueError):
        return f"pid {os.getpid()}"


def _download(url, folder):
    name = Path(url.split("?")[0]).name or "plan"
    target = Path(folder) / name
    try:
        with urllib.request.urlopen(url, timeout=60) as resp, open(target, "wb") as fh:
            shutil.copyfileobj(resp, fh)
    except OSError as exc:
        raise InputFileError(f"cannot download the plan {url}: {exc}") from None
    return target


def _stopped(out):
    return (Path(out) / _STOP_FILE).exists()


def _numba_threads(n):
    """Limit numba's parallel kernels to ``n`` threads in this (worker) thread."""
    try:
        import numba
        numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))
    except (ImportError, ValueError, AttributeError):
        pass


def _process_plan(spec, out, checksum, events_checksum, options, hotspot_options, estimate,
                  numba_threads=1):
    """Run one plan on a worker; never raises for a plan's own errors."""
    t0, c0 = time.perf_counter(), time.process_time()
    _numba_threads(numba_threads)
    base = dict(plan_id=spec.plan_id, building=spec.building, floor=spec.floor, path=spec.path,
                estimate=estimate)
    if _stopped(out):
        return PlanOutcome(status="cancelled", **base)
    if checksum is not None:
        # a task Dask runs again (its result was lost with a worker) finds its plan done
        rec = _read_record(out, spec.plan_id)
        if _complete(rec, options, checksum, events_checksum)[0]:
            return _outcome_from_record(spec, rec, "done")
    tmp = None
    notes = ()
    try:
        from . import io, jobs
        path = spec.path
        if spec.is_url:
            tmp = tempfile.mkdtemp(prefix="indoortopo-batch-")
            path = _download(spec.path, tmp)
            checksum = file_checksum(path)
        plan = io.read_floorplan(path, band=spec.band, free_threshold=spec.free_threshold,
                                 invert=spec.invert, pixel_size=spec.pixel_size)
        result = jobs.rooms_job(plan, method=spec.method)
        layers = result.layers
        hot_layers = None
        if spec.events:
            from . import stats
            events = stats.read_events(spec.events, layer=spec.events_layer)
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", stats.StatsWarning)
                hot = stats.hotspots(dict(layers), events, provenance={
                    "rooms_file": spec.path, "events_file": spec.events}, **hotspot_options)
            said = [w for w in caught if issubclass(w.category, stats.StatsWarning)]
            notes = tuple(dict.fromkeys(str(w.message) for w in said))  # kept in the record
            for w in caught:
                if w not in said:
                    warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
            hot_layers = hot
        if _stopped(out):
            return PlanOutcome(status="cancelled", **base)
        plans_dir = Path(out) / "plans"
        target = plans_dir / f"{spec.plan_id}.gpkg"
        # the plan's own outputs (a broken one from an earlier run is replaced, not updated)
        written = list(io.write_layers(target, layers, update=False))
        hot_path = None
        if hot_layers is not None:
            from . import stats
            hot_path = plans_dir / f"{spec.plan_id}_hotspots.gpkg"
            written.extend(stats.write_hotspots(hot_layers, hot_path, update=False))
        outcome = PlanOutcome(
            status="done", output=str(target), hotspots=None if hot_path is None else str(hot_path),
            rooms=int(result.rooms.count), doors=int(result.rooms.doors.count),
            free_area=float(plan.free_area), crs=layers["rooms"].crs.to_wkt() if layers["rooms"].crs else None,
            seconds=round(time.perf_counter() - t0, 6),
            cpu_seconds=round(time.process_time() - c0, 6), worker=_worker_name(),
            peak_memory=_peak_rss(), finished=_now(), warnings=notes, **base)
        _write_record(out, spec, outcome, checksum, events_checksum, options,
                      _fingerprints([target, *(f for f in written if Path(f) != target)]))
        return outcome
    except Exception as exc:  # failure isolation: every plan error becomes a record
        return PlanOutcome(status="failed", error_kind=type(exc).__name__,
                           error_message=str(exc) or repr(exc),
                           seconds=round(time.perf_counter() - t0, 6), worker=_worker_name(),
                           peak_memory=_peak_rss(), finished=_now(), **base)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def _warm_up(numba_threads=1):
    """Compile the numba kernels of a worker on a tiny plan (before timing)."""
    _numba_threads(numba_threads)
    import numpy as np
    from . import _compile
    from ._validate import Progress
    from .io import floorplan_from_array
    from .jobs import rooms_job
    _compile.prepare("scan", Progress(None), processes=1)  # in this worker: no processes of its own
    free = np.zeros((7, 13), bool)
    free[1:6, 1:6] = free[1:6, 7:12] = True
    free[3, 6] = True
    rooms_job(floorplan_from_array(free, pixel_size=0.5)).layers
    return os.getpid()


# ---------------------------------------------------------------------------
# The cluster
# ---------------------------------------------------------------------------


def _parse_bytes(value, name="memory_limit"):
    if value is None:
        return None
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if value <= 0:
            raise ArgumentError(f"{name} must be positive, got {value!r}")
        return int(value)
    from dask.utils import parse_bytes
    try:
        n = parse_bytes(str(value))
    except (ValueError, KeyError, TypeError):
        raise ArgumentError(f"{name} must be a size such as '4GB' or '512MiB', got {value!r}") from None
    if n <= 0:
        raise ArgumentError(f"{name} must be positive, got {value!r}")
    return int(n)


def _total_memory():
    try:
        import psutil
        total = psutil.virtual_memory().total
    except ImportError:
        total = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    try:
        limit = Path("/sys/fs/cgroup/memory.max").read_text().strip()
        if limit != "max":
            total = min(total, int(limit))
    except (OSError, ValueError):
        pass
    return int(total)


def _has_bokeh():
    try:
        import bokeh  # noqa: F401  (the dashboard needs it)
    except ImportError:
        return False
    return True


def _local_cluster(workers, memory_limit, threads_per_worker, dashboard):
    from distributed import LocalCluster
    n = workers if workers is not None else max(1, os.cpu_count() or 1)
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ArgumentError(f"workers must be an integer >= 1, got {workers!r}")
    limit = memory_limit if memory_limit is not None else _total_memory() // n
    kwargs = dict(n_workers=n, threads_per_worker=threads_per_worker, processes=True,
                  memory_limit=limit, resources={"MEMORY": limit})
    # ":0": a free port (newer distributed serves its HTTP endpoints even without
    # a dashboard, and a fixed port could be taken); the link is reported only
    # with dashboard=True and bokeh installed.
    kwargs["dashboard_address"] = ":0"
    return LocalCluster(host="127.0.0.1", **kwargs)


def _connect(scheduler, workers, memory_limit, threads_per_worker, dashboard):
    """(client, cluster or None); the cluster is ours to close."""
    with warnings.catch_warnings():
        # distributed 2022.12 (Debian 12) + tornado 6.2: harmless deprecation in its loop
        warnings.filterwarnings("ignore", message="make_current is deprecated",
                                category=DeprecationWarning)
        return _connect_quietly(scheduler, workers, memory_limit, threads_per_worker, dashboard)


def _connect_quietly(scheduler, workers, memory_limit, threads_per_worker, dashboard):
    from distributed import Client
    if scheduler is not None:
        if workers is not None or memory_limit is not None:
            raise ArgumentError("workers= and memory_limit= size a local cluster; with scheduler= "
                                "the running cluster decides (start its workers with "
                                "'dask worker ADDRESS --nworkers N --memory-limit 4GB')")
        try:
            client = Client(scheduler, timeout="20s", set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise InputFileError(f"cannot connect to the Dask scheduler {scheduler}: {exc}; start "
                                 "it with 'dask scheduler' or check the address") from None
        return client, None
    cluster = _local_cluster(workers, memory_limit, threads_per_worker, dashboard)
    try:
        client = Client(cluster, set_as_default=False)
    except BaseException:
        cluster.close()
        raise
    return client, cluster


def _worker_capacity(client, timeout=30.0):
    """[(address, memory_limit or None, MEMORY resource or None)] of the workers."""
    deadline = time.monotonic() + timeout
    while True:
        info = client.scheduler_info()
        if info.get("workers") or time.monotonic() > deadline:
            break
        time.sleep(0.1)
    out = []
    for addr, w in (info.get("workers") or {}).items():
        limit = w.get("memory_limit") or None
        res = (w.get("resources") or {}).get("MEMORY")
        out.append((addr, limit, res))
    if not out:
        raise IndoorTopoError(
            f"the Dask cluster has no worker after {timeout:.0f} s; start workers with "
            "'dask worker SCHEDULER_ADDRESS'")
    return out


# ---------------------------------------------------------------------------
# Run
# ---------------------------------------------------------------------------


def _write_tables(out, outcomes):
    import pandas as pd
    from .io import write_text
    rows = [_summary_row(o) for o in outcomes]
    table = pd.DataFrame(rows, columns=list(SUMMARY_COLUMNS))
    for counted in ("rooms", "doors"):  # whole numbers, empty for plans without a result
        table[counted] = table[counted].astype("Int64")
    write_text(Path(out) / "summary.csv", table.to_csv(index=False))
    errs = [{"plan": o.plan_id, "kind": o.error_kind, "message": o.error_message}
            for o in outcomes if o.status in ("failed", "refused")]
    write_text(Path(out) / "errors.csv",
               pd.DataFrame(errs, columns=["plan", "kind", "message"]).to_csv(index=False))


def _check_output_folder(output):
    out = Path(os.fspath(output)).expanduser()
    if out.exists() and not out.is_dir():
        raise OutputPathError(f"batch output {out} is a file; give a folder")
    if not out.exists():
        if not out.parent.is_dir():
            raise OutputPathError(f"cannot create the batch output folder {out}: its parent "
                                  f"{out.parent} does not exist")
        out.mkdir()
    for sub in ("plans", "records"):
        (out / sub).mkdir(exist_ok=True)
    if not os.access(out, os.W_OK | os.X_OK):
        raise OutputPathError(f"the batch output folder {out} is not writable")
    return out.resolve()


def _hotspot_options(options):
    opts = {"permutations": 999, "seed": 0, "weights": "doors"}
    if options:
        bad = sorted(set(options) - {"permutations", "seed", "weights", "fdr", "alpha", "per_area",
                                     "weight", "transform", "p_values"})
        if bad:
            raise ArgumentError(f"hotspot_options: unknown option(s) {', '.join(bad)}")
        opts.update(options)
    return opts


def run_batch(plans, output, *, scheduler=None, workers=None, memory_limit=None,
              threads_per_worker=1, retry_failed=False, merge=None, target_crs=None,
              hotspot_options=None, numba_threads=1, dashboard=True, progress=None, **defaults):
    """Run the rooms (and hotspots) job on every plan of a portfolio on Dask.

    Parameters
    ----------
    plans : str, os.PathLike or sequence of PlanSpec
        A CSV/YAML manifest (:func:`read_manifest`), a folder of plans
        (:func:`plans_from_folder`) or the plans themselves.
    output : str or os.PathLike
        Output folder (created if missing; its parent must exist).
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``).  Default:
        start a ``LocalCluster`` of worker processes for this run.
    workers : int, optional
        Worker processes of the local cluster (default: CPU count).
    memory_limit : int or str, optional
        Memory limit per local worker (``"4GB"``; default: the machine's
        memory divided by ``workers``).
    threads_per_worker : int
        Threads per local worker (default 1: the kernels are single-threaded
        per plan, processes avoid the GIL for the vectorising).
    retry_failed : bool
        Run only the plans whose record says ``failed``.
    merge : str or os.PathLike, optional
        Also write the portfolio GeoPackage (:func:`merge_outputs`).
    target_crs : str, optional
        Reproject the merged layers to this CRS (``"EPSG:25832"``).
    hotspot_options : dict, optional
        Options of :func:`indoortopo.stats.hotspots` for plans with events
        (default ``permutations=999, seed=0, weights="doors"``).
    numba_threads : int
        Threads of the numba kernels inside one plan's task (default 1: the
        batch is parallel over plans, one plan per worker thread; raise it
        for a few huge plans on big workers).
    dashboard : bool
        Report the Dask dashboard link (a local cluster serves one when
        bokeh is installed).
    progress : callable, optional
        ``progress(fraction, message)`` after each plan; return ``False`` to
        stop the batch: no new plan starts, the running ones finish and
        nothing more is written, then :class:`CancelledError` is raised.
    **defaults
        Manifest defaults for empty cells (``pixel_size=0.05``, ...).

    Returns
    -------
    BatchResult

    Raises
    ------
    ArgumentError, FormatError, InputFileError, OutputPathError
        Bad manifest, options or output folder (nothing is run).
    CancelledError
        The progress callback returned False (records of finished plans stay).

    Examples
    --------
    >>> r = run_batch("portfolio.csv", "out", workers=2, merge="portfolio.gpkg")  # doctest: +SKIP
    >>> r.count("done"), [(o.plan_id, o.error_kind) for o in r.failed]  # doctest: +SKIP
    (9, [('HQ_3', 'FormatError')])
    """
    t_start = time.perf_counter()
    specs = load_plans(plans, **defaults)
    hot_opts = _hotspot_options(hotspot_options)
    for name, value in (("threads_per_worker", threads_per_worker), ("numba_threads", numba_threads)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ArgumentError(f"{name} must be an integer >= 1, got {value!r}")
    memory_limit = _parse_bytes(memory_limit)
    if merge is not None:
        from .io import check_output_path
        check_output_path(merge, "vector")
    out = _check_output_folder(output)
    stop = out / _STOP_FILE
    if stop.exists():
        stop.unlink()

    # Decide up front what to run (client side: checksums, headers, records).
    outcomes = {}
    todo = []
    notes = []
    for s in specs:
        opts = _options(s, hot_opts)
        rec = _read_record(out, s.plan_id)
        base = dict(plan_id=s.plan_id, building=s.building, floor=s.floor, path=s.path)
        try:
            if s.is_url:
                checksum = None
            else:
                if not Path(s.path).is_file():
                    raise InputFileError(f"floorplan file {s.path} does not exist")
                checksum = _input_checksum(s.path)
            ev_sum = None
            if s.events:
                if not Path(s.events).exists():
                    raise InputFileError(f"events file {s.events} does not exist")
                ev_sum = file_checksum(s.events) if Path(s.events).is_file() else None
        except OSError as exc:
            o = PlanOutcome(status="failed", error_kind=type(exc).__name__, error_message=str(exc),
                            finished=_now(), **base)
            outcomes[s.plan_id] = o
            _write_record(out, s, o, None, None, opts)
            continue
        complete, damaged = _complete(rec, opts, checksum, ev_sum)
        failed_before = rec is not None and rec.get("status") in ("failed", "refused")
        if complete:
            outcomes[s.plan_id] = _outcome_from_record(s, rec, "skipped")
            continue
        if damaged:  # done before, but its output is not what was written: compute it again
            notes.append(f"{s.plan_id}: {damaged}; computing it again")
        elif retry_failed and not failed_before:
            outcomes[s.plan_id] = PlanOutcome(status="pending", **base)
            continue
        todo.append((s, checksum, ev_sum, opts, estimate_memory(s)))

    n_workers, link = 0, ""
    cancelled = None
    if todo:
        if scheduler is None:  # local workers share this machine's cache: compile it once, here
            from . import _compile
            from ._validate import Progress
            _compile.prepare("scan", Progress(progress))  # a batch may hold scans
        client, cluster = _connect(scheduler, workers, memory_limit, threads_per_worker, dashboard)
        try:
            n_workers, link, cancelled = _run_on(client, out, todo, outcomes, hot_opts, numba_threads,
                                                 progress, notes,
                                                 len(specs) - len(todo), len(specs),
                                                 remote=cluster is None, dashboard=dashboard)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
            if stop.exists():
                stop.unlink()
    ordered = tuple(outcomes[s.plan_id] for s in specs)
    _write_tables(out, ordered)
    if cancelled is not None:
        raise cancelled
    merged = None
    if merge is not None:
        merged = merge_outputs(out, merge, target_crs=target_crs)
    return BatchResult(output=out, outcomes=ordered, seconds=time.perf_counter() - t_start,
                       workers=n_workers, dashboard=link, merged=merged)


def _worker_baselines(client, numba_threads):
    """{worker address: resident bytes} of each worker after warming up (its own libraries).

    Falls back to :data:`WORKER_BASELINE` for every worker when the workers
    cannot tell (no psutil, a run error).
    """
    try:
        return {a: int(v) for a, v in client.run(_warm_up_rss, numba_threads).items() if v}
    except Exception:  # noqa: BLE001 - the estimate below is the documented fallback
        return {}


def _warm_up_rss(numba_threads=1):
    """Warm a worker up (imports, kernels) and return its resident memory in bytes."""
    _warm_up(numba_threads)
    try:
        import psutil
        return psutil.Process().memory_info().rss
    except ImportError:
        return None


def _terminate_fraction():
    """Fraction of its memory limit at which a Dask nanny ends a worker (default 0.95)."""
    try:
        import dask
        frac = dask.config.get("distributed.worker.memory.terminate", 0.95)
    except (ImportError, KeyError):
        frac = 0.95
    return float(frac) if frac and 0 < float(frac) <= 1 else 1.0


def _killed_worker(exc):
    return type(exc).__name__ == "KilledWorker"


def _fresh_worker(client):
    """Address of the idle worker using the least memory (one its nanny just restarted), or None.

    (Workers are not restarted on purpose: that races with a nanny restarting
    the worker it lost, and Debian 12's distributed can end up with none.)
    """
    try:
        processing = client.processing()
        workers = client.scheduler_info()["workers"]
        pool = [a for a in workers if not processing.get(a)] or list(workers)
        return min(pool, key=lambda a: (workers[a].get("metrics") or {}).get("memory") or 0) if pool else None
    except Exception:  # noqa: BLE001 - the scheduler places the retry itself
        return None


def _run_on(client, out, todo, outcomes, hot_opts, numba_threads, progress, notes, n_before, n_total,
            remote, dashboard):
    from distributed import as_completed
    from ._validate import Progress
    from .jobs import BYTES_PER_PIXEL

    capacity = _worker_capacity(client)
    measured = _worker_baselines(client, numba_threads)
    baseline = max(measured.values()) if measured else WORKER_BASELINE
    frac = _terminate_fraction()
    limits = [lim for _, lim, _ in capacity if lim]
    max_limit = max(limits) if len(limits) == len(capacity) else None
    # what a worker can give one plan: the memory at which its nanny ends it, less its own libraries
    room = None
    if max_limit is not None:
        room = max(int(lim * frac) - measured.get(addr, baseline) for addr, lim, _ in capacity)
    resources = [res for _, _, res in capacity]
    use_resources = all(resources)
    link = ""
    if (client.scheduler_info().get("services") or {}).get("dashboard") and (remote or (dashboard and _has_bokeh())):
        try:
            link = client.dashboard_link or ""
        except (KeyError, AttributeError):
            link = ""
    prog = Progress(progress)
    done = n_before
    prog(done / n_total, f"{len(capacity)} workers" + (f", dashboard {link}" if link else ""))
    for note in notes:
        prog(done / n_total, note)
    futures = {}

    def submit(item, *, workers=None):
        s, checksum, ev_sum, opts, est = item
        kwargs = {}
        if use_resources and est is not None:
            # each task also counts a worker's own memory, so plans that share a worker fit
            kwargs["resources"] = {"MEMORY": max(resources) if workers else min(est + baseline, max(resources))}
        if workers:
            kwargs.update(workers=workers, allow_other_workers=True)
        fut = client.submit(_process_plan, s, str(out), checksum, ev_sum, opts, hot_opts, est,
                            numba_threads,
                            key=f"indoortopo-plan-{s.plan_id}-{os.urandom(4).hex()}", pure=False,
                            **kwargs)
        futures[fut] = item
        return fut

    # largest plans first: the batch cannot end before its largest plan does
    # (plans of unknown size -- URLs, unreadable headers -- go last)
    order = sorted(todo, key=lambda t: -(t[4] or 0))
    for item in order:
        s, checksum, ev_sum, opts, est = item
        base = dict(plan_id=s.plan_id, building=s.building, floor=s.floor, path=s.path, estimate=est)
        if est is not None and room is not None and est > room:
            o = PlanOutcome(
                status="refused", error_kind="MemoryLimitError",
                error_message=(f"plan {s.path} needs about {_format_bytes(est)} (estimate: "
                               f"{est // BYTES_PER_PIXEL} pixels x {BYTES_PER_PIXEL} bytes), "
                               f"more than a worker can give it: {_format_bytes(max(0, room))} of the "
                               f"largest worker memory limit {_format_bytes(max_limit)} (the worker is "
                               f"ended at {100 * frac:.0f} % of it, and its own libraries take "
                               f"{_format_bytes(baseline)}); crop or downsample it, or add workers "
                               "with more memory (--memory-limit)"),
                finished=_now(), **base)
            outcomes[s.plan_id] = o
            _write_record(out, s, o, checksum, ev_sum, opts)
            done += 1
            continue
        submit(item)
    cancelled = None
    retried = set()
    seq = as_completed(list(futures), loop=client.loop)
    for fut in seq:
        # forget the future at once: a finished plan's result must not be recomputed when the
        # worker holding it dies later
        item = futures.pop(fut)
        s, checksum, ev_sum, opts, est = item
        try:
            o = fut.result()
        except Exception as exc:  # worker lost (KilledWorker), unpicklable result, ...
            if _killed_worker(exc) and s.plan_id not in retried and cancelled is None:
                # the plan may have died only with its worker: once more, alone on a fresh worker
                retried.add(s.plan_id)
                fresh = _fresh_worker(client)
                seq.add(submit(item, workers=[fresh] if fresh else None))
                prog(done / n_total, f"{s.plan_id}: its worker died; retrying it on a fresh worker")
                continue
            o = PlanOutcome(plan_id=s.plan_id, building=s.building, floor=s.floor, path=s.path,
                            status="failed", estimate=est, error_kind=type(exc).__name__,
                            error_message=_worker_error(exc, s.plan_id in retried), finished=_now())
        del fut
        if o.status == "cancelled" and cancelled is None:
            cancelled = CancelledError("the batch was stopped")
        outcomes[s.plan_id] = o
        if o.status == "failed":
            _write_record(out, s, o, checksum, ev_sum, opts)
        done += 1
        if cancelled is not None:
            continue
        msg = f"{o.plan_id}: {o.status}" + (f" ({o.error_kind})" if o.error_kind else "")
        try:
            prog(done / n_total, msg)
        except CancelledError as exc:
            # stop: no new plan starts, the running ones finish without writing
            cancelled = exc
            (out / _STOP_FILE).write_text("stopped\n", encoding="ascii")
    for s, *_ in todo:
        outcomes.setdefault(s.plan_id, PlanOutcome(plan_id=s.plan_id, building=s.building,
                                                   floor=s.floor, path=s.path, status="cancelled"))
    return len(capacity), link, cancelled


def _worker_error(exc, retried):
    msg = str(exc) or repr(exc)
    if _killed_worker(exc):
        msg += ("; " if msg else "") + ("it died again on a fresh worker: it probably needs more memory "
                                        "than a worker has (--memory-limit), or crashes the worker"
                                        if retried else "its worker died")
    return msg


# ---------------------------------------------------------------------------
# Merge
# ---------------------------------------------------------------------------


def _crs_key(crs):
    if crs is None:
        return "nocrs"
    try:
        epsg = crs.to_epsg()
    except Exception:
        epsg = None
    if epsg:
        return f"epsg{epsg}"
    name = getattr(crs, "name", "") or "crs"
    return _slug(name.lower()).replace(".", "_")[:40]  # a layer name: no dots


def merge_outputs(output, path, *, target_crs=None):
    """Merge the per-plan GeoPackages of a batch into one portfolio GeoPackage.

    Parameters
    ----------
    output : str or os.PathLike
        The batch output folder (its ``records/`` say which plans are done).
    path : str or os.PathLike
        The portfolio ``.gpkg`` (replaced atomically).
    target_crs : str, optional
        Reproject every plan to this CRS (anything pyproj accepts).  Plans
        without a real CRS (local frames) cannot be reprojected and keep a
        group of their own.

    Returns
    -------
    pathlib.Path

    Notes
    -----
    Layers ``rooms`` and ``doors`` hold every done plan with the fields
    ``plan``, ``building``, ``floor`` first, then the fields of ``indoortopo
    rooms``.  With plans in several CRSs (and no ``target_crs``) there is one
    pair per CRS: ``rooms_epsg25832``, ``doors_epsg25832``, ...  The
    attribute table ``summary`` has one row per plan of the records
    (:data:`SUMMARY_COLUMNS`, ``error_kind``/``error_message`` of failures).

    A done plan whose output is missing, unreadable or not what the batch
    wrote (its size or SHA-256 differs from the record) is left out, with
    ``status`` ``failed`` and ``error_kind`` ``BrokenOutput`` in the summary,
    and a :class:`BatchWarning` names it; the other plans are merged.
    """
    import geopandas as gpd
    import pandas as pd
    from . import io

    out = Path(os.fspath(output)).expanduser()
    p = io.check_output_path(path, "vector")
    if io.vector_driver(p) != "GPKG":
        raise OutputPathError(f"the portfolio {p} must be a .gpkg file (it has a summary table)")
    records = read_records(out)
    if not records:
        raise InputFileError(f"{out} has no batch records (records/*.json); run the batch first")
    target = None
    if target_crs is not None:
        from pyproj import CRS
        try:
            target = CRS.from_user_input(target_crs)
        except Exception as exc:
            raise ArgumentError(f"target_crs {target_crs!r} is not a CRS: {exc}") from None
    groups = {}
    summary = []
    broken = []
    for plan_id in sorted(records):
        rec = records[plan_id]
        row = {"plan": plan_id, "building": rec.get("building", ""),
               "floor": rec.get("floor", ""), "status": rec.get("status"),
               "rooms": rec.get("rooms"), "doors": rec.get("doors"),
               "free_area": rec.get("free_area"), "seconds": rec.get("seconds"),
               "error_kind": rec.get("error_kind"), "error_message": rec.get("error_message"),
               "output": rec.get("output")}
        summary.append(row)
        if rec.get("status") != "done" or not rec.get("output"):
            continue
        # (a record of an older indoortopo has no checksums: its output is read as it is)
        why = _output_problem(rec) if "outputs" in rec else None
        frames = {}
        if why is None:
            try:
                for key in ("rooms", "doors"):
                    frames[key] = io.read_vector(rec["output"], layer=key, what="plan output")
            except (FormatError, InputFileError) as exc:
                why = str(exc)
        if why is not None:  # one bad plan is left out and reported; the rest is merged
            row.update(status="failed", error_kind="BrokenOutput",
                       error_message=f"left out of the merge: {why}; rerun the batch to compute it again")
            broken.append(f"{plan_id}: {why}")
            continue
        for key, gdf in frames.items():
            crs = gdf.crs
            if target is not None and crs is not None and (crs.is_projected or crs.is_geographic):
                gdf = gdf.to_crs(target)
            gdf.insert(0, "floor", str(rec.get("floor", "")))
            gdf.insert(0, "building", str(rec.get("building", "")))
            gdf.insert(0, "plan", plan_id)
            groups.setdefault(_crs_key(gdf.crs), {}).setdefault(key, []).append(gdf)
    layers = {}
    single = len(groups) == 1
    for gkey, by_layer in groups.items():
        for key, frames in by_layer.items():
            crs = frames[0].crs
            merged = gpd.GeoDataFrame(pd.concat(frames, ignore_index=True), geometry=frames[0].geometry.name,
                                      crs=crs)
            layers[key if single else f"{key}_{gkey}"] = merged
    if not layers:
        # no plan done: an empty rooms layer, so the GeoPackage has its metadata tables
        layers["rooms"] = gpd.GeoDataFrame({"plan": []}, geometry=[], crs=None)
    table = pd.DataFrame(summary, columns=list(SUMMARY_COLUMNS))
    io.write_layers(p, layers, tables={"summary": table},
                    descriptions={"summary": "indoortopo batch summary: one row per plan"})
    if broken:
        warnings.warn(f"{len(broken)} plan(s) left out of the merged portfolio {p.name} (their outputs "
                      f"are not what the batch wrote; rerun the batch to compute them again): "
                      + "; ".join(broken), BatchWarning, stacklevel=2)
    return p


class BatchWarning(UserWarning):
    """Something about a batch the analyst should know (a plan left out of the merge)."""
