"""Tests of indoortopo.batch: portfolios on Dask distributed (local cluster, external scheduler)."""

import csv
import functools
import http.server
import json
import os
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import distributed  # a hard dependency of indoortopo (dask[distributed]): missing = failure
import geopandas as gpd
import numpy as np
import pandas as pd
import pytest
import rasterio
from affine import Affine

from indoortopo import batch, io, synthetic
from indoortopo.batch import records, runner, task
from indoortopo.cli import main
from indoortopo.errors import ArgumentError, CancelledError, FormatError, InputFileError
from indoortopo.topology.jobs import BYTES_PER_PIXEL, rooms_job

N_PLANS = 10
CORRUPT = 3          # plan index whose file is not a raster
OTHER_CRS = (8, 9)   # plans in EPSG:25833 (the rest in EPSG:25832)
TOOLKIT = str(Path(batch.__file__).resolve().parents[2])

# distributed 2022.12 (Debian 12) with tornado 6.2 warns inside its event loop.
pytestmark = pytest.mark.filterwarnings(
    "ignore:make_current is deprecated; start the event loop first:DeprecationWarning")


def _write_plan(path, i):
    sp = synthetic.office_floor((200, 300), seed=i)
    t = Affine(0.05, 0, 500000.0 + 100 * i, 0, -0.05, 5600000.0)
    crs = "EPSG:25833" if i in OTHER_CRS else "EPSG:25832"
    io.write_raster(path, sp.free.astype(np.uint8) * 255, transform=t, crs=crs)


@pytest.fixture(scope="module")
def portfolio(tmp_path_factory):
    d = tmp_path_factory.mktemp("portfolio")
    rows = []
    for i in range(N_PLANS):
        f = d / f"plan{i}.tif"
        if i == CORRUPT:
            f.write_bytes(b"II*\x00 this is not a GeoTIFF")
        else:
            _write_plan(f, i)
        rows.append({"path": f.name, "building": f"B{i // 4}", "floor": str(i % 4)})
    with open(d / "manifest.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=["path", "building", "floor"])
        w.writeheader()
        w.writerows(rows)
    return d


@pytest.fixture(scope="module")
def cluster():
    """A LocalCluster of 2 worker processes (1 thread, 1.5 GB each), warmed up."""
    from distributed import Client, LocalCluster
    limit = 1_500_000_000
    c = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, memory_limit=limit,
                     resources={"MEMORY": limit}, dashboard_address=":0", host="127.0.0.1")
    try:
        with Client(c, set_as_default=False) as client:
            client.run(task._warm_up)
        yield c.scheduler_address
    finally:
        c.close()


def _sequential(portfolio, i):
    """Rooms and doors of plan i run on its own, with the merge's extra fields."""
    plan = io.read_floorplan(portfolio / f"plan{i}.tif")
    layers = rooms_job(plan).layers
    out = {}
    for key in ("rooms", "doors"):
        g = layers[key].copy()
        g.insert(0, "floor", str(i % 4))
        g.insert(0, "building", f"B{i // 4}")
        g.insert(0, "plan", f"B{i // 4}_{i % 4}")
        out[key] = g
    return out


def _same_layer(got, want):
    order = ["plan", got.columns[3]]  # the plan, then the layer's own id field
    got = got.sort_values(order).reset_index(drop=True)
    want = want.sort_values(order).reset_index(drop=True)
    assert list(got.columns) == list(want.columns)
    assert len(got) == len(want)
    geom = got.geometry.name
    for c in got.columns:
        if c == geom:
            continue
        a, b = got[c].to_numpy(), want[c].to_numpy()
        if a.dtype.kind == "f" or b.dtype.kind == "f":
            np.testing.assert_allclose(a.astype(float), b.astype(float), rtol=1e-12, atol=1e-9)
        else:
            assert [str(x) for x in a] == [str(x) for x in b], c
    assert all(got.geometry.geom_equals_exact(want.geometry, tolerance=1e-6))


def _records(out):
    return batch.read_records(out)


def _summary_table(gpkg):
    con = sqlite3.connect(str(gpkg))
    try:
        rows = con.execute("SELECT plan, status, rooms, doors, free_area, seconds, error_kind "
                           "FROM summary ORDER BY plan").fetchall()
        kind = con.execute("SELECT data_type FROM gpkg_contents WHERE table_name='summary'").fetchone()
    finally:
        con.close()
    return rows, kind[0]


# ---------------------------------------------------------------------------
# Manifests and estimates (no cluster)
# ---------------------------------------------------------------------------


def test_read_manifest_csv_defaults_and_relative_paths(tmp_path):
    (tmp_path / "m.csv").write_text(
        "path,building,floor,pixel_size,invert,id\n"
        "a.png,HQ,1,,yes,\n"
        "sub/b.png,HQ,2,0.1,0,custom id\n"
        ",,,,,\n")
    specs = batch.read_manifest(tmp_path / "m.csv", pixel_size=0.05)
    assert [s.plan_id for s in specs] == ["HQ_1", "custom_id"]
    assert [s.pixel_size for s in specs] == [0.05, 0.1]
    assert [s.invert for s in specs] == [True, False]
    assert specs[1].path == str((tmp_path / "sub" / "b.png").resolve())


def test_read_manifest_yaml(tmp_path):
    (tmp_path / "m.yaml").write_text(
        "defaults: {building: Annex, pixel_size: 0.05}\n"
        "plans:\n  - {path: f0.tif, floor: 0, events: ev.gpkg}\n  - f1.tif\n")
    specs = batch.read_manifest(tmp_path / "m.yaml")
    assert [(s.plan_id, s.building, s.floor) for s in specs] == [("Annex_0", "Annex", "0"),
                                                                  ("Annex", "Annex", "")]
    assert specs[0].events == str((tmp_path / "ev.gpkg").resolve()) and specs[1].events is None


@pytest.mark.parametrize("text, match", [
    ("path,colour\na.tif,red\n", "unknown column"),
    ("path,building,floor\na.tif,HQ,1\nb.tif,HQ,1\n", "two plans get the id 'HQ_1'"),
    ("path,pixel_size\na.tif,big\n", "pixel_size must be a number"),
    ("path,method\na.tif,magic\n", "method must be one of"),
    ("building\nHQ\n", "needs a header row with a 'path' column"),
    ("path\n", "lists no plan"),
])
def test_read_manifest_errors(tmp_path, text, match):
    (tmp_path / "m.csv").write_text(text)
    with pytest.raises((ArgumentError, FormatError), match=match):
        batch.read_manifest(tmp_path / "m.csv")


def test_read_manifest_missing_and_wrong_suffix(tmp_path):
    with pytest.raises(InputFileError, match="does not exist"):
        batch.read_manifest(tmp_path / "nope.csv")
    (tmp_path / "m.txt").write_text("path\na.tif\n")
    with pytest.raises(FormatError, match="must be a .csv or .yaml"):
        batch.read_manifest(tmp_path / "m.txt")


def test_plans_from_folder_and_estimate(tmp_path):
    _write_plan(tmp_path / "f0.tif", 0)
    (tmp_path / "notes.txt").write_text("not a plan")
    specs = batch.plans_from_folder(tmp_path)
    assert [(s.plan_id, s.building, s.floor) for s in specs] == [("f0", tmp_path.resolve().name, "f0")]
    assert batch.estimate_memory(specs[0]) == 200 * 300 * BYTES_PER_PIXEL
    assert batch.estimate_memory(tmp_path / "notes.txt") is None


def test_workers_with_scheduler_is_refused(portfolio, tmp_path):
    with pytest.raises(ArgumentError, match="size a local cluster"):
        batch.run_batch(portfolio / "manifest.csv", tmp_path / "out", scheduler="tcp://127.0.0.1:1",
                        workers=2)


# ---------------------------------------------------------------------------
# A local cluster with 2 worker processes
# ---------------------------------------------------------------------------


def test_batch_isolates_failure_and_merge_equals_one_by_one(portfolio, cluster, tmp_path):
    out = tmp_path / "out"
    merged = tmp_path / "portfolio.gpkg"
    seen = []
    r = batch.run_batch(portfolio / "manifest.csv", out, scheduler=cluster, merge=merged,
                        progress=lambda f, m: seen.append((f, m)))
    assert r.count("done") == N_PLANS - 1 and r.workers == 2
    (bad,) = r.failed
    assert (bad.plan_id, bad.error_kind) == ("B0_3", "FormatError")
    assert "plan3.tif" in bad.error_message
    assert sorted(p.name for p in (out / "plans").glob("*.gpkg")) == sorted(
        f"B{i // 4}_{i % 4}.gpkg" for i in range(N_PLANS) if i != CORRUPT)
    errors = pd.read_csv(out / "errors.csv")
    assert errors[["plan", "kind"]].values.tolist() == [["B0_3", "FormatError"]]
    recs = _records(out)
    assert len(recs) == N_PLANS and recs["B0_3"]["status"] == "failed"
    assert recs["B0_0"]["input_sha256"] == batch.file_checksum(portfolio / "plan0.tif")
    # progress: once per plan after the start message, ending at 1.0
    assert len(seen) == N_PLANS + 1 and seen[-1][0] == 1.0
    # the merge, per CRS, equals the plans run one by one
    seq = {i: _sequential(portfolio, i) for i in range(N_PLANS) if i != CORRUPT}
    for code, idx in (("25832", [i for i in seq if i not in OTHER_CRS]), ("25833", list(OTHER_CRS))):
        for key in ("rooms", "doors"):
            got = gpd.read_file(merged, layer=f"{key}_epsg{code}")
            want = pd.concat([seq[i][key] for i in idx], ignore_index=True)
            _same_layer(got, want)
    rows, kind = _summary_table(merged)
    assert kind == "attributes" and len(rows) == N_PLANS
    by_plan = {row[0]: row for row in rows}
    assert by_plan["B0_3"][1] == "failed" and by_plan["B0_3"][6] == "FormatError"
    plan0 = io.read_floorplan(portfolio / "plan0.tif")
    assert by_plan["B0_0"][1:3] == ("done", len(seq[0]["rooms"]))
    assert by_plan["B0_0"][4] == pytest.approx(plan0.free_area)
    # reprojected into one CRS: the 25833 plans moved, the 25832 ones did not
    one = tmp_path / "one.gpkg"
    batch.merge_outputs(out, one, target_crs="EPSG:25832")
    rooms = gpd.read_file(one, layer="rooms")
    assert rooms.crs.to_epsg() == 25832 and len(rooms) == sum(len(s["rooms"]) for s in seq.values())
    moved = rooms[rooms["plan"] == "B2_0"].reset_index(drop=True)
    want = seq[8]["rooms"].to_crs("EPSG:25832").reset_index(drop=True)
    assert all(moved.geometry.geom_equals_exact(want.geometry, tolerance=1e-6))


def test_resume_after_stop_computes_only_missing(portfolio, cluster, tmp_path):
    out = tmp_path / "out"
    k = 3
    done = []

    def stop_after_k(fraction, message):
        if message.endswith(": done"):
            done.append(message)
        return len(done) < k

    with pytest.raises(CancelledError, match="cancelled"):
        batch.run_batch(portfolio / "manifest.csv", out, scheduler=cluster, progress=stop_after_k)
    first = {p: r for p, r in _records(out).items() if r["status"] == "done"}
    assert k <= len(first) < N_PLANS - 1
    stamps = {p: (_record_file(out, p).stat().st_mtime_ns, r["finished"]) for p, r in first.items()}
    assert not (out / ".indoortopo-stop").exists()
    time.sleep(0.05)
    start = time.time_ns()
    r = batch.run_batch(portfolio / "manifest.csv", out, scheduler=cluster)
    status = {o.plan_id: o.status for o in r.outcomes}
    assert {p for p, s in status.items() if s == "skipped"} == set(first)
    assert r.count("done") == N_PLANS - 1 - len(first) and status["B0_3"] == "failed"
    after = _records(out)
    for p, (mtime, finished) in stamps.items():  # completed plans were not touched
        assert _record_file(out, p).stat().st_mtime_ns == mtime and after[p]["finished"] == finished
    for p, s in status.items():
        if s == "done":
            assert _record_file(out, p).stat().st_mtime_ns >= start
    # fix the corrupt plan: --retry-failed runs only it
    fixed = portfolio / "fixed"
    fixed.mkdir()
    with open(portfolio / "manifest.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    for row in rows:
        row["path"] = str(portfolio / row["path"])
    _write_plan(fixed / "plan3.tif", CORRUPT)
    rows[CORRUPT]["path"] = str(fixed / "plan3.tif")
    with open(fixed / "manifest.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=["path", "building", "floor"])
        w.writeheader()
        w.writerows(rows)
    r = batch.run_batch(fixed / "manifest.csv", out, scheduler=cluster, retry_failed=True)
    assert [o.plan_id for o in r.outcomes if o.status == "done"] == ["B0_3"]
    assert r.count("skipped") == N_PLANS - 1 and r.ok


def _record_file(out, plan_id):
    return out / "records" / f"{plan_id}.json"


def test_changed_input_or_options_reruns_plan(portfolio, cluster, tmp_path):
    _write_plan(tmp_path / "a.tif", 0)
    _write_plan(tmp_path / "b.tif", 1)
    (tmp_path / "m.csv").write_text("path,id\na.tif,a\nb.tif,b\n")
    out = tmp_path / "out"
    assert batch.run_batch(tmp_path / "m.csv", out, scheduler=cluster).count("done") == 2
    _write_plan(tmp_path / "b.tif", 2)  # new content, same name
    r = batch.run_batch(tmp_path / "m.csv", out, scheduler=cluster)
    assert [o.status for o in r.outcomes] == ["skipped", "done"]
    r = batch.run_batch(tmp_path / "m.csv", out, scheduler=cluster, method="paper")
    assert [o.status for o in r.outcomes] == ["done", "done"]
    assert json.loads(_record_file(out, "a").read_text())["options"]["method"] == "paper"


def test_hotspots_job_and_memory_refusal(cluster, tmp_path):
    _write_plan(tmp_path / "f0.tif", 0)
    plan = io.read_floorplan(tmp_path / "f0.tif")
    rooms = rooms_job(plan).layers["rooms"]
    rng = np.random.default_rng(0)
    pts = []
    for j, poly in enumerate(rooms.geometry):  # more events in the first room
        for _ in range(30 if j == 0 else 3):
            pts.append(poly.representative_point())
    events = gpd.GeoDataFrame({"w": rng.random(len(pts))}, geometry=pts, crs=rooms.crs)
    events.to_file(tmp_path / "events.gpkg", layer="events", driver="GPKG")
    # a header-only GeoTIFF of 8000 x 8000 pixels: 2.56 GB estimated > 1.5 GB per worker
    with rasterio.open(tmp_path / "huge.tif", "w", driver="GTiff", width=8000, height=8000, count=1,
                       dtype="uint8", tiled=True, sparse_ok=True, crs="EPSG:25832",
                       transform=Affine(0.05, 0, 500000.0, 0, -0.05, 5600000.0)):
        pass  # no pixel written: the file is only a header
    (tmp_path / "m.csv").write_text("path,id,events\nf0.tif,f0,events.gpkg\nhuge.tif,huge,\n")
    r = batch.run_batch(tmp_path / "m.csv", tmp_path / "out", scheduler=cluster,
                        hotspot_options={"permutations": 99})
    f0, huge = r.outcomes
    assert f0.status == "done" and Path(f0.hotspots).name == "f0_hotspots.gpkg"
    hot = gpd.read_file(f0.hotspots, layer="hotspots")
    assert len(hot) == len(rooms) and hot["n_events"].sum() == len(pts)
    assert (tmp_path / "out" / "plans" / "f0_hotspots_global.csv").is_file()
    assert huge.status == "refused" and huge.error_kind == "MemoryLimitError"
    assert huge.estimate == 8000 * 8000 * BYTES_PER_PIXEL
    assert "2.4 GiB" in huge.error_message and "1.4 GiB" in huge.error_message


def test_cli_batch_with_scheduler(portfolio, cluster, tmp_path, capsys):
    rows = "".join(f"{portfolio / f'plan{i}.tif'},B{i // 4},{i % 4}\n" for i in (0, CORRUPT, 8))
    (tmp_path / "m.csv").write_text("path,building,floor\n" + rows)
    out = tmp_path / "out"
    code = main(["batch", str(tmp_path / "m.csv"), "-o", str(out), "--scheduler", cluster,
                 "--merge", str(tmp_path / "p.gpkg")])
    assert code == 2  # one plan failed
    captured = capsys.readouterr()
    assert "3 plans: 2 done, 1 failed" in captured.out and "B0_3: FormatError" in captured.out
    assert "[##############################] 100%" in captured.err
    assert "1 of 3 plans failed" in captured.err and "--retry-failed" in captured.err
    assert list(gpd.read_file(tmp_path / "p.gpkg", layer="rooms_epsg25833")["plan"].unique()) == ["B2_0"]
    # a rerun computes nothing and still reports the failure
    code = main(["batch", str(tmp_path / "m.csv"), "-o", str(out), "--scheduler", cluster, "-q"])
    assert code == 2 and "3 plans: 2 skipped, 1 failed" in capsys.readouterr().out


# ---------------------------------------------------------------------------
# The default local cluster and a separately started scheduler + workers
# ---------------------------------------------------------------------------


def _small_manifest(portfolio, tmp_path, n=3):
    rows = "".join(f"{portfolio / f'plan{i}.tif'},B,{i}\n" for i in range(n) if i != CORRUPT)
    (tmp_path / "m.csv").write_text("path,building,floor\n" + rows)
    return tmp_path / "m.csv"


@pytest.mark.slow
def test_cli_batch_own_local_cluster(portfolio, tmp_path, capsys):
    m = _small_manifest(portfolio, tmp_path)
    code = main(["batch", str(m), "-o", str(tmp_path / "out"), "--workers", "1",
                 "--memory-limit", "1GB", "--no-dashboard"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "3 plans: 3 done; " in captured.out and "on 1 workers" in captured.out
    assert sorted(_records(tmp_path / "out")) == ["B_0", "B_1", "B_2"]


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([TOOLKIT] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    return env


def _stop(proc):
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5)


@pytest.mark.slow
def test_external_scheduler_and_workers(portfolio, tmp_path):
    sched_file = tmp_path / "scheduler.json"
    logs = [open(tmp_path / n, "wb") for n in ("scheduler.log", "worker.log")]
    procs = []
    try:
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
             "--port", "0", "--no-dashboard", "--scheduler-file", str(sched_file)],
            stdout=logs[0], stderr=subprocess.STDOUT, env=_env()))
        deadline = time.monotonic() + 30
        while not sched_file.is_file() and time.monotonic() < deadline:
            assert procs[0].poll() is None, (tmp_path / "scheduler.log").read_text()
            time.sleep(0.1)
        time.sleep(0.2)  # the file is written in one go, but be safe
        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers", "2",
             "--nthreads", "1", "--memory-limit", "1GB", "--resources", "MEMORY=1e9",
             "--host", "127.0.0.1", "--no-dashboard"],
            stdout=logs[1], stderr=subprocess.STDOUT, env=_env()))
        from distributed import Client
        with Client(address, set_as_default=False, timeout="20s") as client:
            client.wait_for_workers(2, timeout=40)
        out = tmp_path / "out"
        r = batch.run_batch(portfolio / "manifest.csv", out, scheduler=address)
        assert r.workers == 2 and r.count("done") == N_PLANS - 1
        assert [o.plan_id for o in r.failed] == ["B0_3"]
        workers = {o.worker for o in r.outcomes if o.status == "done"}
        assert all(w.startswith("tcp://127.0.0.1:") for w in workers)
        r2 = batch.run_batch(portfolio / "manifest.csv", out, scheduler=address)
        assert r2.count("skipped") == N_PLANS - 1
    finally:
        for p in reversed(procs):
            _stop(p)
        for f in logs:
            f.close()
    assert all(p.returncode is not None for p in procs)


def test_url_plan_is_downloaded_by_the_worker(portfolio, cluster, tmp_path):
    handler = functools.partial(_QuietHandler, directory=str(portfolio))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        url = f"http://127.0.0.1:{server.server_address[1]}/plan0.tif"
        (tmp_path / "m.yaml").write_text(f"plans:\n  - {{path: '{url}', id: web}}\n")
        r = batch.run_batch(tmp_path / "m.yaml", tmp_path / "out", scheduler=cluster)
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=5)
    (o,) = r.outcomes
    assert o.status == "done" and o.estimate is None  # no header to read up front
    rec = batch.read_records(tmp_path / "out")["web"]
    assert rec["input_sha256"] == batch.file_checksum(portfolio / "plan0.tif")
    want = rooms_job(io.read_floorplan(portfolio / "plan0.tif")).rooms.count
    assert o.rooms == want


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


# ---------------------------------------------------------------------------
# Resume verifies outputs; merge survives a bad plan; lost workers (issue 18)
# ---------------------------------------------------------------------------


def test_resume_recomputes_a_truncated_or_emptied_output(portfolio, cluster, tmp_path, capsys):
    m = _small_manifest(portfolio, tmp_path)
    out = tmp_path / "out"
    assert batch.run_batch(m, out, scheduler=cluster).count("done") == 3
    recs = _records(out)
    gpkg = {p: out / "plans" / f"{p}.gpkg" for p in ("B_0", "B_1", "B_2")}
    for p, f in gpkg.items():  # the record holds size and checksum of what was written
        assert recs[p]["outputs"][str(f)] == {"size": f.stat().st_size, "sha256": batch.file_checksum(f)}
    size0 = gpkg["B_0"].stat().st_size
    with open(gpkg["B_0"], "r+b") as fh:
        fh.truncate(size0 // 2)
    gpkg["B_1"].write_bytes(b"")
    stamp = _record_file(out, "B_2").stat().st_mtime_ns
    merged = tmp_path / "portfolio.gpkg"
    code = main(["batch", str(m), "-o", str(out), "--scheduler", cluster, "--merge", str(merged)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "3 plans: 2 done, 1 skipped" in captured.out
    assert f"B_0: its output {gpkg['B_0']} has {size0 // 2} bytes, {size0} when it was written; " \
           "computing it again" in captured.err
    assert "B_1: its output" in captured.err and "has 0 bytes" in captured.err
    assert _record_file(out, "B_2").stat().st_mtime_ns == stamp  # the intact plan was not touched
    assert gpkg["B_0"].stat().st_size == size0
    rooms = gpd.read_file(merged, layer="rooms")
    assert sorted(rooms["plan"].unique()) == ["B_0", "B_1", "B_2"]


def test_merge_leaves_out_a_broken_plan_and_merges_the_rest(portfolio, cluster, tmp_path):
    m = _small_manifest(portfolio, tmp_path)
    out = tmp_path / "out"
    batch.run_batch(m, out, scheduler=cluster)
    bad = out / "plans" / "B_1.gpkg"
    with open(bad, "r+b") as fh:
        fh.truncate(bad.stat().st_size // 3)
    merged = tmp_path / "portfolio.gpkg"
    with pytest.warns(batch.BatchWarning, match=r"1 plan\(s\) left out .*B_1: its output .*B_1.gpkg has \d+ bytes"):
        batch.merge_outputs(out, merged)
    rooms = gpd.read_file(merged, layer="rooms")
    assert sorted(rooms["plan"].unique()) == ["B_0", "B_2"]
    want = sum(len(_sequential(portfolio, i)["rooms"]) for i in (0, 2))
    assert len(rooms) == want
    con = sqlite3.connect(str(merged))
    try:
        row = con.execute("SELECT status, error_kind, error_message FROM summary WHERE plan='B_1'").fetchone()
    finally:
        con.close()
    assert row[:2] == ("failed", "BrokenOutput") and "rerun the batch" in row[2]
    # an output that is replaced by one GDAL cannot read at all is left out the same way
    bad.write_bytes(b"not a GeoPackage")
    rec = json.loads(_record_file(out, "B_1").read_text())
    rec["outputs"][str(bad)] = {"size": bad.stat().st_size, "sha256": batch.file_checksum(bad)}
    _record_file(out, "B_1").write_text(json.dumps(rec))
    with pytest.warns(batch.BatchWarning, match="B_1: cannot read plan output"):
        batch.merge_outputs(out, merged)


def test_a_task_run_twice_finds_its_plan_done(portfolio, tmp_path):
    (spec,) = batch.load_plans([batch.PlanSpec("p0", str(portfolio / "plan0.tif"))])
    out = tmp_path / "out"
    runner._check_output_folder(out)
    checksum = records._input_checksum(spec.path)
    opts = records._options(spec, runner._hotspot_options(None))
    first = task._process_plan(spec, str(out), checksum, None, opts, {}, None)
    assert first.status == "done"
    stamps = [f.stat().st_mtime_ns for f in (_record_file(out, "p0"), Path(first.output))]
    time.sleep(0.01)
    again = task._process_plan(spec, str(out), checksum, None, opts, {}, None)
    assert again.status == "done" and again.finished == first.finished and again.rooms == first.rooms
    assert [f.stat().st_mtime_ns for f in (_record_file(out, "p0"), Path(first.output))] == stamps
    Path(first.output).write_bytes(b"")  # a damaged output is written again
    third = task._process_plan(spec, str(out), checksum, None, opts, {}, None)
    assert third.finished != first.finished and Path(first.output).stat().st_size > 0


def test_worker_baseline_counts_in_the_memory_admission(cluster, tmp_path):
    # a header-only GeoTIFF whose estimate is below the 1.5 GB limit but above what a worker with
    # ~0.4-0.6 GB of its own libraries can give a plan before the nanny ends it at 95 %
    side = int((1.5e9 * 0.95 - 250e6) / BYTES_PER_PIXEL) ** 0.5
    side = int(side)
    with rasterio.open(tmp_path / "big.tif", "w", driver="GTiff", width=side, height=side, count=1,
                       dtype="uint8", tiled=True, sparse_ok=True, crs="EPSG:25832",
                       transform=Affine(0.05, 0, 500000.0, 0, -0.05, 5600000.0)):
        pass
    (tmp_path / "m.csv").write_text("path,id\nbig.tif,big\n")
    (o,) = batch.run_batch(tmp_path / "m.csv", tmp_path / "out", scheduler=cluster).outcomes
    assert o.estimate < 1.5e9 and o.status == "refused" and o.error_kind == "MemoryLimitError"
    assert "its own libraries take" in o.error_message and "1.4 GiB" in o.error_message
    assert "ended at 95 %" in o.error_message


def _worker_pids(client):
    return client.run(os.getpid)


@pytest.mark.slow
def test_lost_worker_retries_only_its_plan_on_a_fresh_worker(portfolio, tmp_path):
    """SIGKILL the worker of a running plan: that plan is retried, finished plans are not rerun."""
    import signal

    import dask
    from distributed import Client, LocalCluster
    rows = "".join(f"{portfolio / f'plan{i}.tif'},B,{i}\n" for i in range(N_PLANS) if i != CORRUPT)
    m = tmp_path / "m.csv"
    m.write_text("path,building,floor\n" + rows)
    out = tmp_path / "out"
    limit = 1_500_000_000
    # no retries of Dask's own: the first loss of a worker is a KilledWorker for its plan
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, memory_limit=limit,
                               resources={"MEMORY": limit}, dashboard_address=":0", host="127.0.0.1")
    try:
        with Client(cluster.scheduler_address, set_as_default=False) as client:
            killed, before, seen = [], {}, []

            def kill_one(fraction, message):
                seen.append(message)
                if killed or not message.endswith(": done"):
                    return True
                busy = {a: ks for a, ks in client.processing().items()
                        if any(k.startswith("indoortopo-plan-") for k in ks)}
                if not busy:
                    return True
                addr = sorted(busy)[0]
                for p, r in _records(out).items():
                    if r["status"] == "done":
                        before[p] = _record_file(out, p).stat().st_mtime_ns
                os.kill(_worker_pids(client)[addr], signal.SIGKILL)
                killed.append(addr)
                return True

            r = batch.run_batch(m, out, scheduler=cluster.scheduler_address, progress=kill_one)
    finally:
        cluster.close()
    assert killed, "no plan was running when a plan finished"
    assert r.count("done") == N_PLANS - 1 and r.ok, [(o.plan_id, o.error_message) for o in r.failed]
    assert any("its worker died; retrying it on a fresh worker" in msg for msg in seen), seen
    assert before  # plans finished before the kill ...
    for p, mtime in before.items():  # ... were not computed again
        assert _record_file(out, p).stat().st_mtime_ns == mtime, p


def test_events_without_crs_are_reported_by_the_batch(cluster, tmp_path, capsys):
    import warnings
    _write_plan(tmp_path / "f0.tif", 0)
    rooms = rooms_job(io.read_floorplan(tmp_path / "f0.tif")).layers["rooms"]
    pts = [poly.representative_point() for j, poly in enumerate(rooms.geometry) for _ in range(j % 4 + 1)]
    events = gpd.GeoDataFrame({"w": np.arange(len(pts), dtype=float)}, geometry=pts, crs=None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # GDAL: no projection information
        # a shapefile without .prj (a GeoPackage gets an undefined geographic CRS with fiona)
        events.to_file(tmp_path / "events.shp")
    assert not (tmp_path / "events.prj").exists()
    (tmp_path / "m.csv").write_text("path,id,events\nf0.tif,f0,events.shp\n")
    code = main(["batch", str(tmp_path / "m.csv"), "-o", str(tmp_path / "out"), "--scheduler", cluster,
                 "--permutations", "99", "-q"])
    captured = capsys.readouterr()
    err = captured.err
    assert code == 0, captured.out
    assert ("indoortopo batch: warning: f0: the events have no CRS; the events are assumed to be in "
            "the same coordinates as the rooms") in err
    assert any("have no CRS" in w for w in _records(tmp_path / "out")["f0"]["warnings"])


def test_manifest_alias_bomb_and_non_finite_numbers_are_refused(tmp_path, capsys):
    bomb = "a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n" + "".join(
        f"{b}: &{b} [{', '.join([f'*{a}'] * 9)}]\n" for a, b in zip("abcdefgh", "bcdefghi"))
    m = tmp_path / "m.yaml"
    # the anchors inside a known column (old code formatted the whole value into the plan id)
    inline = ", ".join(line.split(": ", 1)[1] for line in bomb.splitlines())
    m.write_text(f"plans:\n  - {{path: plan.tif, id: [{inline}]}}\n")
    with pytest.raises(FormatError, match=r"YAML manifest .*m.yaml expands to more than \d+ values"):
        batch.read_manifest(m)
    assert main(["batch", str(m), "-o", str(tmp_path / "out"), "-q"]) == 2
    err = capsys.readouterr().err
    assert "billion laughs" in err and len(err) < 400 and not (tmp_path / "out").exists()
    for value, match in ((".inf", "pixel_size must be a finite number, got inf"),
                         (".nan", "pixel_size must be a finite number, got nan")):
        m.write_text(f"plans:\n  - {{path: plan.tif, pixel_size: {value}}}\n")
        with pytest.raises(ArgumentError, match=rf"manifest .*m.yaml, plan 1: {match}"):
            batch.read_manifest(m)
    (tmp_path / "m.csv").write_text("path,free_threshold\nplan.tif,inf\n")
    with pytest.raises(ArgumentError, match=r"m.csv, line 2: free_threshold must be a finite number"):
        batch.read_manifest(tmp_path / "m.csv")
    m.write_text("plans:\n  - {path: plan.tif, band: [" + ", ".join(["1"] * 5000) + "]}\n")
    with pytest.raises(ArgumentError, match=r"band must be an integer, got \[1, 1, 1, 1, 1, 1, \.\.\.\]$"):
        batch.read_manifest(m)
