"""The task that runs one plan on a Dask worker (never raises for the plan's own errors)."""

import os
import shutil
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from .. import _compile, io
from .._validate import Progress
from .records import (
    _complete,
    _fingerprints,
    _now,
    _outcome_from_record,
    _read_record,
    _write_record,
    file_checksum,
)
from .results import PlanOutcome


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
    if io.stop_requested(out):
        return PlanOutcome(status="cancelled", **base)
    if checksum is not None:
        # a task Dask runs again (its result was lost with a worker) finds its plan done
        rec = _read_record(out, spec.plan_id)
        if _complete(rec, options, checksum, events_checksum)[0]:
            return _outcome_from_record(spec, rec, "done")
    tmp = None
    notes = ()
    try:
        from ..topology import jobs  # lazy: jobs loads the rooms stage's numba kernels; only a plan's task needs them
        path = spec.path
        if spec.is_url:
            tmp = tempfile.mkdtemp(prefix="indoortopo-batch-")
            path = io.download(spec.path, tmp)
            checksum = file_checksum(path)
        plan = io.read_floorplan(path, band=spec.band, free_threshold=spec.free_threshold,
                                 invert=spec.invert, pixel_size=spec.pixel_size)
        result = jobs.rooms_job(plan, method=spec.method)
        layers = result.layers
        hot_layers = None
        if spec.events:
            from .. import stats  # lazy: stats loads pandas, geopandas and scipy; only plans with events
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
        if io.stop_requested(out):
            return PlanOutcome(status="cancelled", **base)
        plans_dir = Path(out) / "plans"
        target = plans_dir / f"{spec.plan_id}.gpkg"
        # the plan's own outputs (a broken one from an earlier run is replaced, not updated)
        written = list(io.write_layers(target, layers, update=False))
        hot_path = None
        if hot_layers is not None:
            from .. import stats  # lazy: stats loads pandas, geopandas and scipy; only plans with events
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
    from ..topology.jobs import rooms_job  # lazy: jobs loads the rooms stage's numba kernels; only workers need them
    _compile.prepare("scan", Progress(None), processes=1)  # in this worker: no processes of its own
    free = np.zeros((7, 13), bool)
    free[1:6, 1:6] = free[1:6, 7:12] = True
    free[3, 6] = True
    rooms_job(io.floorplan_from_array(free, pixel_size=0.5)).layers
    return os.getpid()
