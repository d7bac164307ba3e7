"""Benchmark of indoortopo.batch: a portfolio of synthetic plans on 1 and 2 Dask workers.

Prints, from one run (targets from the batch issue):

1. Throughput (plans per second) of ``run_batch`` on N synthetic office floors
   (default 40 plans of 1200 x 1600 pixels, 0.05 m: 60 x 80 m floors) with a LocalCluster of 1 and
   of 2 worker processes (1 thread each), warmed up first (numba kernels
   loaded), through ``scheduler=ADDRESS`` -- the same code path as a remote
   cluster.  Target: at least 1.7x with 2 workers on a 2-core machine.
2. Worker utilisation ``sum of task times / (wall x workers)`` and the mean
   task wall and CPU time (a task slower than its CPU time waited for a core
   taken by another process).  Scheduler overhead per plan: ``(wall x workers - sum of task times) / plans``
   (everything that is not the plan's own work: client-side checksums and
   header reads, submission, scheduling, result transfer, idle tails), and the
   round trip of a no-op task for comparison.
3. Peak resident memory per worker process (``ru_maxrss`` after its last
   plan) against the estimate ``jobs.BYTES_PER_PIXEL x pixels`` of one plan.
4. Cluster start-up time (not in the throughput: a real portfolio pays it once).

The machine's load average is printed: other processes on the 2 cores lower
the 2-worker figure; the rounds alternate 1 and 2 workers and the best wall
time of each counts.

Usage: python benchmarks/batch.py [--plans 40] [--shape 1200 1600] [--repeat 2] [--json out.json]
"""

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "toolkit"))
os.environ["PYTHONPATH"] = os.pathsep.join(
    [str(ROOT / "toolkit")] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])

from affine import Affine  # noqa: E402

from indoortopo import batch, io, synthetic  # noqa: E402
from indoortopo.batch import task as batch_task  # noqa: E402
from indoortopo.topology.jobs import BYTES_PER_PIXEL  # noqa: E402


def make_plans(folder, n, shape):
    rows = ["path,building,floor"]
    for i in range(n):
        sp = synthetic.office_floor(tuple(shape), seed=i)
        t = Affine(0.05, 0, 500000.0 + 100 * i, 0, -0.05, 5600000.0)
        io.write_raster(folder / f"plan{i:03d}.tif", sp.free.astype(np.uint8) * 255,
                        transform=t, crs="EPSG:25832")
        rows.append(f"plan{i:03d}.tif,B{i // 10},{i % 10}")
    (folder / "manifest.csv").write_text("\n".join(rows) + "\n")
    return folder / "manifest.csv"


def _noop():
    return None


def run(manifest, work, n_workers):
    from distributed import Client, LocalCluster
    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                           dashboard_address=":0", host="127.0.0.1")
    client = Client(cluster, set_as_default=False)
    try:
        client.run(batch_task._warm_up)
        startup = time.perf_counter() - t0
        t = time.perf_counter()
        client.gather([client.submit(_noop, pure=False) for _ in range(100)])
        noop = (time.perf_counter() - t) / 100
        out = work / f"out{n_workers}"
        shutil.rmtree(out, ignore_errors=True)
        t = time.perf_counter()
        r = batch.run_batch(manifest, out, scheduler=cluster.scheduler_address)
        wall = time.perf_counter() - t
    finally:
        client.close()
        cluster.close()
    if not r.ok:
        raise SystemExit(f"benchmark batch failed: {r.failed}")
    task = sum(o.seconds for o in r.outcomes)
    cpu = sum(o.cpu_seconds for o in r.outcomes)
    peaks = {}
    for o in r.outcomes:
        peaks[o.worker] = max(peaks.get(o.worker, 0), o.peak_memory or 0)
    return {
        "workers": n_workers, "plans": len(r.outcomes), "wall_s": wall,
        "throughput_plans_per_s": len(r.outcomes) / wall, "task_s_sum": task,
        "task_s_mean": task / len(r.outcomes), "task_cpu_s_mean": cpu / len(r.outcomes),
        "utilisation": task / (wall * n_workers),
        "overhead_per_plan_s": (wall * n_workers - task) / len(r.outcomes),
        "noop_roundtrip_s": noop, "startup_s": startup,
        "peak_rss_mib_per_worker": sorted(round(v / 2**20, 1) for v in peaks.values()),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plans", type=int, default=40)
    ap.add_argument("--shape", type=int, nargs=2, default=(1200, 1600), metavar=("ROWS", "COLS"))
    ap.add_argument("--repeat", type=int, default=2,
                    help="rounds of (1 worker, 2 workers), alternating; the best wall time of "
                         "each counts (other processes on the machine add noise)")
    ap.add_argument("--json", metavar="OUT.json", help="also write the figures as JSON")
    args = ap.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="indoortopo-batch-bench-"))
    try:
        manifest = make_plans(work, args.plans, args.shape)
        estimate = args.shape[0] * args.shape[1] * BYTES_PER_PIXEL
        print(f"{args.plans} synthetic plans of {args.shape[0]} x {args.shape[1]} px; estimate "
              f"{estimate / 2**20:.1f} MiB per plan; {os.cpu_count()} CPUs; load average "
              f"{os.getloadavg()[0]:.2f} before")
        rounds = [run(manifest, work, n) for _ in range(args.repeat) for n in (1, 2)]
        results = [min((r for r in rounds if r["workers"] == n), key=lambda r: r["wall_s"])
                   for n in (1, 2)]
        for res in rounds:
            print(f"  round: {res['workers']} worker(s) {res['wall_s']:6.1f} s")
        for res in results:
            print(f"{res['workers']} worker(s): {res['wall_s']:6.1f} s, "
                  f"{res['throughput_plans_per_s']:.2f} plans/s, task mean {res['task_s_mean']:.3f} s "
                  f"(CPU {res['task_cpu_s_mean']:.3f} s), workers busy {100 * res['utilisation']:.0f} %, "
                  f"overhead {1000 * res['overhead_per_plan_s']:.0f} ms/plan (no-op round trip "
                  f"{1000 * res['noop_roundtrip_s']:.1f} ms), peak RSS per worker "
                  f"{res['peak_rss_mib_per_worker']} MiB, start-up {res['startup_s']:.1f} s")
        ratio = results[1]["throughput_plans_per_s"] / results[0]["throughput_plans_per_s"]
        print(f"throughput ratio 2 vs 1 workers: {ratio:.2f}x (target >= 1.7x); load average "
              f"{os.getloadavg()[0]:.2f} after")
        if args.json:
            Path(args.json).write_text(json.dumps({"best": results, "rounds": rounds, "ratio": ratio,
                                                   "shape": list(args.shape),
                                                   "estimate_bytes": estimate}, indent=2))
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
