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

Modules
-------
:mod:`~.plans` (plan specs, manifests, folders), :mod:`~.memory` (estimates),
:mod:`~.records` (per-plan records, checksums, resume), :mod:`~.task` (one plan
on a worker), :mod:`~.cluster` (the Dask cluster), :mod:`~.runner`
(:func:`run_batch`), :mod:`~.merge` (:func:`merge_outputs`),
:mod:`~.results` (what a run returns).  Manifest rows, plan downloads and the
stop marker are file formats of :mod:`indoortopo.io` (``io.batch_files``).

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

from .memory import WORKER_BASELINE, estimate_memory
from .merge import merge_outputs
from .plans import MANIFEST_COLUMNS, PLAN_SUFFIXES, PlanSpec, load_plans, plans_from_folder, read_manifest
from .records import file_checksum, read_records
from .results import BatchResult, BatchWarning, PlanOutcome
from .runner import run_batch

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
