"""Running a portfolio: :func:`run_batch` (resume, submission largest first, retries, the tables)."""

import os
import time
from pathlib import Path

from .. import _compile, io
from .._validate import Progress
from ..errors import ArgumentError, CancelledError, InputFileError, OutputPathError
from .cluster import (
    _connect,
    _fresh_worker,
    _has_bokeh,
    _killed_worker,
    _terminate_fraction,
    _worker_baselines,
    _worker_capacity,
)
from .memory import _parse_bytes, estimate_memory, WORKER_BASELINE
from .merge import merge_outputs
from .plans import load_plans
from .records import (
    _complete,
    _input_checksum,
    _now,
    _options,
    _outcome_from_record,
    _read_record,
    _write_record,
    file_checksum,
)
from .results import _summary_row, BatchResult, PlanOutcome, SUMMARY_COLUMNS
from .task import _process_plan


def _write_tables(out, outcomes):
    import pandas as pd
    rows = [_summary_row(o) for o in outcomes]
    table = pd.DataFrame(rows, columns=list(SUMMARY_COLUMNS))
    for counted in ("rooms", "doors"):  # whole numbers, empty for plans without a result
        table[counted] = table[counted].astype("Int64")
    io.write_text(Path(out) / "summary.csv", table.to_csv(index=False))
    errs = [{"plan": o.plan_id, "kind": o.error_kind, "message": o.error_message}
            for o in outcomes if o.status in ("failed", "refused")]
    io.write_text(Path(out) / "errors.csv",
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
        io.check_output_path(merge, "vector")
    out = _check_output_folder(output)
    io.clear_stop_marker(out)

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
            io.clear_stop_marker(out)
    ordered = tuple(outcomes[s.plan_id] for s in specs)
    _write_tables(out, ordered)
    if cancelled is not None:
        raise cancelled
    merged = None
    if merge is not None:
        merged = merge_outputs(out, merge, target_crs=target_crs)
    return BatchResult(output=out, outcomes=ordered, seconds=time.perf_counter() - t_start,
                       workers=n_workers, dashboard=link, merged=merged)


def _run_on(client, out, todo, outcomes, hot_opts, numba_threads, progress, notes, n_before, n_total,
            remote, dashboard):
    from distributed import as_completed
    from ..topology.jobs import BYTES_PER_PIXEL  # lazy: jobs loads the rooms stage's numba kernels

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
                error_message=(f"plan {s.path} needs about {io.format_bytes(est)} (estimate: "
                               f"{est // BYTES_PER_PIXEL} pixels x {BYTES_PER_PIXEL} bytes), "
                               f"more than a worker can give it: {io.format_bytes(max(0, room))} of the "
                               f"largest worker memory limit {io.format_bytes(max_limit)} (the worker is "
                               f"ended at {100 * frac:.0f} % of it, and its own libraries take "
                               f"{io.format_bytes(baseline)}); crop or downsample it, or add workers "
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
            io.write_stop_marker(out)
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
