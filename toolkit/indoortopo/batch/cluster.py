"""The Dask cluster: a local one or a running scheduler, worker capacity, baselines and restarts."""

import os
import time
import warnings

from .. import io
from ..errors import ArgumentError, IndoorTopoError, InputFileError
from .task import _warm_up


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
    limit = memory_limit if memory_limit is not None else io.total_memory() // n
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
