"""A user's data is sacred (issue 18): inputs never written, outputs wholly old or wholly new.

The ``faults`` tests stop the command line at every fault point of the one
atomic-write module (``indoortopo.io.atomic``: the start and end of each write,
the journal, each rename): by SIGKILL in a subprocess, or by a full disk
(``INDOORTOPO_FAULT=enospc``, and a real small tmpfs where one can be
mounted).  After each kill the next run's repair (:func:`io.recover_outputs`,
which every command runs on its output folders) must leave every output set
wholly old or wholly new, with no temporary left.
"""

import errno
import hashlib
import json
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import warnings
from pathlib import Path

import geopandas as gpd
import numpy as np
import pytest
import shapely.geometry as sg
from affine import Affine

from indoortopo import cli, io, synthetic
from indoortopo.io import atomic as _atomic
from indoortopo.errors import ArgumentError, OutputPathError, OutputRecoveredWarning, OutputWriteError

CRS = "EPSG:25832"
TOOLKIT = str(Path(io.__file__).resolve().parents[2])


def _plan_tif(path, seed, shape=(120, 160)):
    plan = synthetic.office_floor(shape, seed=seed, pixel_size=0.1)
    io.write_raster(path, plan.free.astype(np.uint8) * 255,
                    transform=Affine(0.1, 0, 413000, 0, -0.1, 5318000), crs=CRS)
    return path


@pytest.fixture(scope="module")
def plans(tmp_path_factory):
    d = tmp_path_factory.mktemp("plans")
    return _plan_tif(d / "old.tif", 1), _plan_tif(d / "new.tif", 2, shape=(140, 180))


def run(*args):
    return cli.main([str(a) for a in args])


def digest(path):
    """sha256 of a file (of a GeoPackage: of its tables' rows, without the time stamps it
    records), or of a folder's visible files (name + content)."""
    p = Path(path)
    h = hashlib.sha256()
    if p.suffix == ".gpkg":
        con = sqlite3.connect(p)
        try:
            for (name,) in con.execute("SELECT table_name FROM gpkg_contents ORDER BY 1"):
                h.update(name.encode())
                h.update(repr(con.execute(f'SELECT * FROM "{name}" ORDER BY 1').fetchall()).encode())
        finally:
            con.close()
    elif p.is_dir():
        for f in sorted(p.iterdir()):
            if not f.name.startswith("."):
                h.update(f.name.encode())
                h.update(f.read_bytes())
    else:
        h.update(p.read_bytes())
    return h.hexdigest()


def leftovers(*folders):
    """Hidden entries (temporaries, journals) in ``folders``."""
    return sorted(str(e) for f in folders if Path(f).is_dir() for e in Path(f).iterdir()
                  if e.name.startswith("."))


def snapshot(paths):
    return {str(p): (digest(p) if os.path.exists(p) else None) for p in paths}


# --------------------------------------------------------------------------- input = output


def _make_rooms_gpkg(path):
    rooms = gpd.GeoDataFrame({"room_id": [1, 2, 3]}, crs=CRS,
                             geometry=[sg.box(0, 0, 1, 1), sg.box(1, 0, 2, 1), sg.box(2, 0, 3, 1)])
    adj = gpd.GeoDataFrame({"room_a": [1, 2], "room_b": [2, 3]}, crs=CRS,
                           geometry=[sg.LineString([(0.5, 0.5), (1.5, 0.5)]),
                                     sg.LineString([(1.5, 0.5), (2.5, 0.5)])])
    io.write_layers(path, {"rooms": rooms, "adjacency": adj})
    return path


def _make_events_gpkg(path):
    ev = gpd.GeoDataFrame({"w": [1, 2]}, geometry=[sg.Point(0.5, 0.5), sg.Point(1.5, 0.5)], crs=CRS)
    io.write_layers(path, {"events": ev})
    return path


@pytest.fixture
def files(tmp_path, plans):
    plan = Path(shutil.copy(plans[0], tmp_path / "plan.tif"))
    png = tmp_path / "plan.png"
    io.write_png(png, np.full((20, 30), 255, np.uint8))
    (tmp_path / "plan.pgw").write_text("0.05\n0\n0\n-0.05\n0\n0\n")
    rooms = _make_rooms_gpkg(tmp_path / "rooms.gpkg")
    events = _make_events_gpkg(tmp_path / "events.gpkg")
    shp = tmp_path / "shp"
    io.write_layers(shp, {"rooms": gpd.read_file(rooms, layer="rooms")})
    (tmp_path / "fp.csv").write_text("x,y,ap1\n0.5,0.5,-50\n")
    (tmp_path / "model.joblib").write_bytes(b"not a model")
    (tmp_path / "m.csv").write_text("path\nplan.tif\n")
    return {"plan": plan, "png": png, "rooms": rooms, "events": events, "shp": shp,
            "fp": tmp_path / "fp.csv", "model": tmp_path / "model.joblib", "manifest": tmp_path / "m.csv",
            "dir": tmp_path}


# (command line with {name} placeholders, the flags the message must name)
CLASHES = [
    ("rooms {plan} -o {dir}/r.gpkg --labels {plan}", ["--labels", "PLAN"]),
    ("rooms {plan} -o {dir}/r.gpkg --height {plan}", ["--height", "PLAN"]),
    ("rooms {plan} -o {dir}/r.gpkg --degree {plan}", ["--degree", "PLAN"]),
    ("rooms {plan} -o {dir}/r.gpkg --labels {dir}/x.tif --height {dir}/x.tif", ["--labels", "--height"]),
    ("rooms {plan} -o {dir}/r.gpkg --tree {dir}/t.json --labels {dir}/l.tif --degree {dir}/l.tif",
     ["--labels", "--degree"]),
    ("rooms {plan} -o {dir} --overwrite", ["--output", "PLAN"]),  # a folder output holding the plan
    ("pyramid {plan} -o {plan}", ["--output", "PLAN"]),
    ("pyramid {plan} -o {dir}/h.tif --degree {plan}", ["--degree", "PLAN"]),
    ("pyramid {plan} -o {dir}/h.tif --degree {dir}/h.tif", ["--output", "--degree"]),
    ("pyramid {plan} -o {dir}/h.tif --tau 1 --components {rooms}", None),  # not an input: allowed
    ("hotspots {rooms} --events {events} -o {rooms}", ["--output", "ROOMS.gpkg"]),
    ("hotspots {rooms} --events {events} -o {events}", ["--output", "--events"]),
    ("hotspots {shp}/rooms.shp --field room_id -o {shp} --overwrite", ["--output", "ROOMS.gpkg"]),
    ("hotspots {shp} --field room_id -o {shp}/rooms.shp --overwrite", None),  # writes rooms_hotspots.*
    ("hotspots {rooms} --field room_id -o {dir}/h.gpkg --table {dir}/rooms.csv --report {dir}/rooms.json",
     ["--table (.json)", "--report"]),
    ("hotspots {rooms} --field room_id -o {dir}/h.gpkg --table {dir}/t.csv --maps {dir}/t.csv",
     ["--table", "--maps"]),
    ("route {png} --from 0.1 -0.1 --to 1 -0.5 -o {dir}/r.gpkg --profile {png}", ["--profile", "PLAN"]),
    ("guide {png} --from 0.1 -0.1 --to 1 -0.5 -o {dir}/g.gpkg --map {png}", ["--map", "PLAN"]),
    ("guide {plan} --from 0.1 -0.1 --to 1 -0.5 -o {dir}/g.gpkg --text {dir}/s.txt --json {dir}/g.gpkg",
     ["--output", "--json"]),
    ("building hotspots {dir}/b.yaml --events {events} -o {events}", ["--output", "--events"]),
    ("building route {dir}/b.yaml --from 1 1 0 --to 2 2 0 -o {dir}/r.gpkg --text {dir}/r.gpkg",
     ["--output", "--text"]),
    ("batch {dir} -o {dir}", ["--output", "MANIFEST"]),
    ("batch {dir}/summary.csv -o {dir}", ["--output (summary.csv)", "MANIFEST"]),
    ("batch {manifest} -o {dir}/out --merge {rooms}", None),  # --merge is not an input: allowed
    ("positioning simulate {plan} -o {dir}/fp.gpkg --rooms-output {dir}/fp.gpkg", ["--output", "--rooms-output"]),
    ("positioning train {rooms} {fp} -o {dir}/m.joblib --validation {rooms}", ["--validation", "ROOMS.gpkg"]),
    ("positioning predict {model} {fp} -o {dir}/p.gpkg --counts {fp}", ["--counts", "FP"]),
    ("positioning predict {model} {dir}/p.gpkg -o {dir}/p.gpkg", ["--output", "FP"]),
]


@pytest.mark.parametrize("line, names", CLASHES, ids=[c[0].split(" -")[0] + f"#{i}" for i, c in enumerate(CLASHES)])
def test_an_output_is_never_an_input_nor_another_output(line, names, files, capsys):
    argv = [a.format(**files) for a in line.split()]
    if argv[0] == "building":
        shutil.copy(Path(synthetic.__file__).parent / "data" / "sample_floor.tif", files["dir"] / "f.tif")
        (files["dir"] / "b.yaml").write_text("building: B\nfloors:\n  - {name: 0, plan: f.tif}\n")
    if names is None:  # allowed: the check before any work passes (the command is not run)
        parser = cli._parser()
        cli._guard(parser.parse_args(argv), parser)
        return
    watched = [p for p in Path(files["dir"]).rglob("*") if p.is_file()]
    before = snapshot(watched)
    rc = cli.main(argv + ["-q"])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert all(n in err for n in names), err
    assert "an output may never be an input" in err or "name the same file" in err
    # refused before any work: nothing written, nothing touched
    assert snapshot(watched) == before
    assert sorted(p for p in Path(files["dir"]).rglob("*") if p.is_file()) == sorted(watched)


def test_symlinked_and_relative_spellings_of_the_input_are_refused(files, capsys, monkeypatch):
    link = files["dir"] / "link.tif"
    link.symlink_to(files["plan"])
    monkeypatch.chdir(files["dir"])
    before = digest(files["plan"])
    assert run("rooms", "plan.tif", "-o", "r.gpkg", "--labels", "link.tif", "-q") == 2
    assert "--labels is the input PLAN" in capsys.readouterr().err
    assert run("pyramid", "./sub/../plan.tif", "-o", files["plan"], "-q") == 2
    assert digest(files["plan"]) == before and not (files["dir"] / "r.gpkg").exists()


def test_shapefile_sibling_of_an_input_is_refused(tmp_path, capsys):
    rooms = gpd.GeoDataFrame({"room_id": [1]}, geometry=[sg.box(0, 0, 1, 1)], crs=CRS)
    io.write_layers(tmp_path / "x.shp", {"hotspots": rooms})  # x_hotspots.shp, as -o x.shp writes
    before = digest(tmp_path / "x_hotspots.dbf")
    rc = run("hotspots", tmp_path / "x_hotspots.shp", "--field", "room_id", "--weights", "knn:1",
             "-o", tmp_path / "x.shp", "--overwrite", "-q")
    assert rc == 2 and "is the input ROOMS.gpkg" in capsys.readouterr().err
    assert digest(tmp_path / "x_hotspots.dbf") == before


def test_check_output_set_api():
    with pytest.raises(ArgumentError, match=r"OUT and LABELS name the same file"):
        io.check_output_set([("OUT", "a/x.tif", "file"), ("LABELS", "a/../a/x.tif", "file")])
    io.check_output_set([("OUT", "x.tif", "file")], [("PLAN", "y.tif")])  # no clash: no error


# --------------------------------------------------------------------------- GeoPackage layer rule


def _user_layer(path):
    survey = gpd.GeoDataFrame({"note": ["keep me"]}, geometry=[sg.Point(413001, 5317999)], crs=CRS)
    survey.to_file(path, layer="my_survey", driver="GPKG")


def _layers(path):
    con = sqlite3.connect(path)
    try:
        return dict(con.execute("SELECT table_name, data_type FROM gpkg_contents").fetchall())
    finally:
        con.close()


def test_rooms_into_an_existing_geopackage_keeps_the_users_layers(plans, tmp_path):
    out = tmp_path / "proj.gpkg"
    _user_layer(out)
    assert run("rooms", plans[0], "-o", out, "-q") == 0
    first = gpd.read_file(out, layer="rooms").area.sum()
    assert run("rooms", plans[1], "-o", out, "-q") == 0  # again: rooms replaced, survey kept
    assert set(_layers(out)) == {"my_survey", "rooms", "doors", "adjacency"}
    survey = gpd.read_file(out, layer="my_survey")
    assert survey["note"].tolist() == ["keep me"]
    fresh = tmp_path / "fresh.gpkg"
    assert run("rooms", plans[1], "-o", fresh, "-q") == 0
    area = gpd.read_file(out, layer="rooms").area.sum()
    assert area == pytest.approx(gpd.read_file(fresh, layer="rooms").area.sum())
    assert area != pytest.approx(first)


def test_hotspots_into_a_geopackage_of_other_layers_adds_its_own(tmp_path, capsys):
    rooms = _make_rooms_gpkg(tmp_path / "rooms.gpkg")
    out = tmp_path / "analysis.gpkg"
    _user_layer(out)
    assert run("hotspots", rooms, "--field", "room_id", "--permutations", 9, "-o", out, "-q") == 0
    assert set(_layers(out)) == {"my_survey", "hotspots"}


def test_tables_in_an_existing_geopackage_replaced_others_kept(tmp_path):
    import pandas as pd

    out = tmp_path / "p.gpkg"
    layer = gpd.GeoDataFrame({"a": [1]}, geometry=[sg.Point(0, 0)], crs=CRS)
    io.write_layers(out, {"plans": layer}, tables={"summary": pd.DataFrame({"n": [1, 2]}),
                                                    "notes": pd.DataFrame({"t": ["mine"]})})
    io.write_layers(out, {"plans": layer}, tables={"summary": pd.DataFrame({"n": [7]})})
    assert _layers(out) == {"plans": "features", "summary": "attributes", "notes": "attributes"}
    con = sqlite3.connect(out)
    assert con.execute("SELECT n FROM summary").fetchall() == [(7,)]
    assert con.execute("SELECT t FROM notes").fetchall() == [("mine",)]
    con.close()


def test_a_gpkg_path_that_is_not_a_geopackage_is_refused_before_work(plans, tmp_path, capsys):
    out = tmp_path / "notes.gpkg"
    out.write_text("my notes, not a GeoPackage\n")
    assert run("rooms", plans[0], "-o", out, "--labels", tmp_path / "l.tif", "-q") == 2
    assert "is not a GeoPackage" in capsys.readouterr().err
    assert out.read_text() == "my notes, not a GeoPackage\n" and not (tmp_path / "l.tif").exists()


def test_a_geopackage_open_with_unsaved_changes_is_refused(plans, tmp_path, capsys):
    out = tmp_path / "busy.gpkg"
    _user_layer(out)
    (tmp_path / "busy.gpkg-wal").write_bytes(b"x" * 100)
    assert run("rooms", plans[0], "-o", out, "-q") == 2
    assert "unsaved changes" in capsys.readouterr().err
    assert set(_layers(out)) == {"my_survey"}


# --------------------------------------------------------------------------- shapefiles and --overwrite


def test_shapefile_folder_replaced_only_with_overwrite_other_files_kept(plans, tmp_path, capsys):
    out = tmp_path / "shapes"
    assert run("rooms", plans[0], "-o", out, "-q") == 0
    (out / "notes.txt").write_text("mine")
    (out / "rooms.qix").write_bytes(b"stale index of the old rooms")
    old = digest(out / "rooms.dbf")
    assert run("rooms", plans[1], "-o", out, "-q") == 2
    assert "--overwrite" in capsys.readouterr().err and digest(out / "rooms.dbf") == old
    assert run("rooms", plans[1], "-o", out, "--overwrite", "-q") == 0
    assert digest(out / "rooms.dbf") != old
    assert (out / "notes.txt").read_text() == "mine"
    assert not (out / "rooms.qix").exists()  # a sidecar of the replaced set goes with it
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["notes.txt"] + [f"{n}.{s}" for n in ("rooms", "doors", "adjacency")
                         for s in ("shp", "shx", "dbf", "prj", "cpg")])
    assert leftovers(tmp_path, out) == []


def test_shp_path_set_replaced_only_with_overwrite(plans, tmp_path, capsys):
    assert run("rooms", plans[0], "-o", tmp_path / "x.shp", "-q") == 0
    old = digest(tmp_path / "x_rooms.dbf")
    assert run("rooms", plans[1], "-o", tmp_path / "x.shp", "-q") == 2
    assert "x_rooms.shp" in capsys.readouterr().err and digest(tmp_path / "x_rooms.dbf") == old
    assert run("rooms", plans[1], "-o", tmp_path / "x.shp", "--overwrite", "-q") == 0
    assert digest(tmp_path / "x_rooms.dbf") != old and leftovers(tmp_path) == []


def test_folder_swap_is_one_exchange(tmp_path):
    """The folder is exchanged with its replacement (one rename): same inode before and after
    for the user's files, a new inode for the folder itself."""
    out = tmp_path / "f"
    layer = gpd.GeoDataFrame({"a": [1]}, geometry=[sg.Point(0, 0)], crs=CRS)
    io.write_layers(out, {"rooms": layer})
    (out / "mine.txt").write_text("x")
    ino_user, ino_dir = (out / "mine.txt").stat().st_ino, out.stat().st_ino
    io.write_layers(out, {"rooms": layer.assign(a=[2])})
    assert (out / "mine.txt").stat().st_ino == ino_user and out.stat().st_ino != ino_dir
    assert gpd.read_file(out / "rooms.shp")["a"].tolist() == [2]


# --------------------------------------------------------------------------- stale temporaries


def _dead_pid():
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_stale_temporaries_are_removed_live_ones_kept(plans, tmp_path):
    dead = _dead_pid()
    stale = tmp_path / f".r.gpkg.itmp-{dead}-0badc0de"
    stale.mkdir()
    (stale / "r.gpkg").write_bytes(b"partial")
    reused = tmp_path / f".l.tif.itmp-{os.getpid()}-00c0ffee"  # our pid, but made before we started
    reused.mkdir()
    os.utime(reused, (1e9, 1e9))
    live = tmp_path / f".other.tif.itmp-{os.getpid()}-0000beef"  # a live writer's: kept
    live.mkdir()
    legacy = tmp_path / ".r.gpkg.ab12cd_9.tmp"  # indoortopo <= this release, no pid
    legacy.mkdir()
    (legacy / "r.gpkg").write_bytes(b"partial")
    os.utime(legacy, (1e9, 1e9))
    user = tmp_path / ".my.settings.tmp"  # not ours: kept
    user.mkdir()
    os.utime(user, (1e9, 1e9))
    assert run("rooms", plans[0], "-o", tmp_path / "r.gpkg", "-q") == 0
    assert leftovers(tmp_path) == sorted([str(live), str(user)])


def test_interrupted_commit_is_finished_and_reported(tmp_path, capsys):
    """A journal of a dead process: its renames are redone (all temporaries were complete)."""
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    io.write_json(a, {"v": "old"})
    io.write_json(b, {"v": "old"})
    dead = _dead_pid()
    ops = []
    for p in (a, b):
        t = tmp_path / f".{p.name}.itmp-{dead}-1234abcd"
        t.mkdir()
        (t / p.name).write_text('{"v": "new"}\n')
        ops.append({"kind": "file", "final": str(p), "tmp": str(t / p.name), "scratch": str(t),
                    "drop": [], "new_ino": None})
    os.replace(ops[0]["tmp"], a)  # the kill came after the first rename
    j = tmp_path / f".indoortopo-journal-{dead}-1234abcd.json"
    j.write_text(json.dumps({"pid": dead, "ops": ops, "journals": [str(j)]}))
    rc = run("pyramid", tmp_path / "missing.tif", "-o", tmp_path / "h.tif", "-q")
    err = capsys.readouterr().err
    assert rc == 2 and "was stopped while replacing its outputs" in err and str(b) in err
    assert json.loads(a.read_text()) == json.loads(b.read_text()) == {"v": "new"}
    assert leftovers(tmp_path) == []


def test_writer_outside_the_cli_repairs_and_warns(tmp_path):
    a = tmp_path / "a.json"
    dead = _dead_pid()
    t = tmp_path / f".a.json.itmp-{dead}-cafe0001"
    t.mkdir()
    (t / "a.json").write_text('{"v": "new"}\n')
    j = tmp_path / f".indoortopo-journal-{dead}-cafe0001.json"
    j.write_text(json.dumps({"pid": dead, "journals": [str(j)], "ops": [
        {"kind": "file", "final": str(a), "tmp": str(t / "a.json"), "scratch": str(t), "drop": [],
         "new_ino": None}]}))
    with pytest.warns(OutputRecoveredWarning, match="finished replacing them"):
        io.write_json(tmp_path / "b.json", {})
    assert json.loads(a.read_text()) == {"v": "new"} and leftovers(tmp_path) == []


# --------------------------------------------------------------------------- disk full, names


def _points(server, argv, tmp):
    """The fault points of a run of the CLI (labels in order), from the hook's log."""
    log = Path(tmp) / "faults.log"
    log.unlink(missing_ok=True)
    proc = _cli(server, argv, {_atomic.FAULT_LOG_ENV: str(log)})
    assert proc.returncode == 0, proc.stderr
    return [line.split(" ", 1)[1] for line in log.read_text().splitlines()]


class _Proc:
    def __init__(self, returncode, stderr):
        self.returncode, self.stderr = returncode, stderr


#: A fork server: imports indoortopo once (starts no thread pool), then forks one child per
#: command line read from stdin, so a SIGKILLed run costs a fork, not an interpreter start.
_SERVER = r"""
import json, os, sys
from indoortopo import cli
cli.main(sys.argv[1:])  # warm up: load every numba kernel once (workqueue threads survive fork)
for line in sys.stdin:
    job = json.loads(line)
    pid = os.fork()
    if pid == 0:
        code = 99
        try:
            fd = os.open(job["err"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
            os.dup2(fd, 2)
            os.dup2(os.open(os.devnull, os.O_WRONLY), 1)
            os.environ.update(job["env"])
            code = cli.main(job["argv"])
        except BaseException:
            import traceback
            traceback.print_exc()
        finally:
            sys.stderr.flush()
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    rc = -os.WTERMSIG(status) if os.WIFSIGNALED(status) else os.WEXITSTATUS(status)
    print(json.dumps({"rc": rc}), flush=True)
"""


@pytest.fixture(scope="module")
def server(tmp_path_factory, plans):
    env = {**os.environ, "PYTHONPATH": TOOLKIT, "NUMBA_THREADING_LAYER": "workqueue"}
    for k in (_atomic.FAULT_AT_ENV, _atomic.FAULT_KIND_ENV, _atomic.FAULT_LOG_ENV):
        env.pop(k, None)
    warm = tmp_path_factory.mktemp("server")
    proc = subprocess.Popen([sys.executable, "-c", _SERVER, "rooms", str(plans[0]), "-o",
                             str(warm / "warm.gpkg"), "--labels", str(warm / "warm.tif"), "-q"],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
    proc.err = warm / "stderr.txt"
    yield proc
    proc.stdin.close()
    proc.wait(timeout=60)
    proc.stdout.close()


def _cli(server, argv, env_extra):
    """Run the CLI in a child of the fork server; its exit status (-9: SIGKILL) and stderr."""
    job = {"argv": [*map(str, argv), "-q"], "env": {k: str(v) for k, v in env_extra.items()},
           "err": str(server.err)}
    server.stdin.write(json.dumps(job) + "\n")
    server.stdin.flush()
    rc = json.loads(server.stdout.readline())["rc"]
    return _Proc(rc, server.err.read_text(errors="replace"))


def _rooms_argv(plan, out):
    return ["rooms", plan, "-o", out / "r.gpkg", "--labels", out / "l.tif", "--height",
            out / "h.tif", "--tree", out / "t.json"]


def _rooms_outputs(out):
    return [out / "r.gpkg", out / "l.tif", out / "h.tif", out / "t.json"]


def test_failure_in_each_writer_in_turn_keeps_the_old_set(plans, tmp_path, monkeypatch, capsys):
    """Disk full (ENOSPC) at every write: status 2, the file and the cause named, no traceback,
    every old output unchanged and nothing left behind (no old set: see test_cli's
    test_failure_while_writing_leaves_no_partial_file)."""
    out = tmp_path / "out"
    out.mkdir()
    argv = _rooms_argv(plans[1], out)
    monkeypatch.setenv(_atomic.FAULT_LOG_ENV, str(tmp_path / "log"))
    monkeypatch.setattr(_atomic, "_fault_count", 0)
    assert run(*argv, "-q") == 0
    writes = [i + 1 for i, line in enumerate((tmp_path / "log").read_text().splitlines())
              if line.split()[1] in ("write", "written", "journal") and "journal removed" not in line]
    assert len(writes) == 9  # 4 outputs x (start, end) + the journal
    monkeypatch.delenv(_atomic.FAULT_LOG_ENV)
    for fresh in (False,):
        assert run(*_rooms_argv(plans[0], out), "-q") == 0
        before = snapshot(_rooms_outputs(out))
        for k in writes:
            monkeypatch.setenv(_atomic.FAULT_AT_ENV, str(k))
            monkeypatch.setenv(_atomic.FAULT_KIND_ENV, "enospc")
            monkeypatch.setattr(_atomic, "_fault_count", 0)
            capsys.readouterr()
            assert run(*argv, "-q") == 2
            err = capsys.readouterr().err
            assert "the disk is full" in err and "cannot write" in err and "unchanged" in err, err
            assert snapshot(_rooms_outputs(out)) == before, k
            assert leftovers(out) == [] and sorted(out.iterdir()) == sorted(
                p for p in _rooms_outputs(out) if not fresh)
    monkeypatch.delenv(_atomic.FAULT_AT_ENV)


def test_write_error_names_file_and_cause():
    err = _atomic.write_error(Path("/x/r.gpkg"), OSError(errno.ENOSPC, "No space left on device"))
    assert isinstance(err, OutputWriteError) and isinstance(err, OSError)
    assert "cannot write /x/r.gpkg: the disk is full (" in str(err)
    err = _atomic.write_error(Path("/x/t.tif"), RuntimeError("TIFFAppendToStrip: Write error"))
    assert "cannot write /x/t.tif: TIFFAppendToStrip: Write error; check the disk" in str(err)


@pytest.mark.parametrize("option", ["-o", "--labels"])
def test_non_utf8_output_name_is_refused_with_status_2(plans, tmp_path, capsys, option):
    bad = os.fsdecode(os.fsencode(str(tmp_path)) + b"/caf\xe9")
    argv = ["rooms", plans[0], "-o", tmp_path / "r.gpkg", "-q"]
    if option == "-o":
        argv[3] = bad + ".gpkg"
    else:
        argv += ["--labels", bad + ".tif"]
    assert run(*argv) == 2
    err = capsys.readouterr().err
    assert "caf\\xe9" in err and "not valid UTF-8" in err
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- kill at every point


def _restore(src, dst):
    if dst.exists():
        shutil.rmtree(dst)
    shutil.copytree(src, dst, symlinks=True)


def _sweep(server, argv_new, out, sets, tmp_path):
    """Kill ``argv_new`` at each of its fault points; after each, the repair must leave
    each output set wholly old or wholly new.  ``out`` holds the old outputs (kept as a
    pristine copy); ``sets`` lists the output groups (paths) to compare."""
    pristine = tmp_path / "pristine"
    _restore(out, pristine)
    old = [snapshot(s) for s in sets]
    labels = _points(server, argv_new, tmp_path)
    new = [snapshot(s) for s in sets]
    assert all(o != n for o, n in zip(old, new))
    outcomes = []
    for k in range(1, len(labels) + 1):
        _restore(pristine, out)
        proc = _cli(server, argv_new, {_atomic.FAULT_AT_ENV: str(k)})
        assert proc.returncode == -signal.SIGKILL, (k, labels[k - 1], proc.stderr)
        if not labels[k - 1].startswith(("rename", "journal removed")):
            # before the journal is complete, nothing has been touched
            assert [snapshot(s) for s in sets] == old, labels[k - 1]
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            io.recover_outputs([p for s in sets for p in s])  # what the next run does first
        state = [snapshot(s) for s in sets]
        assert state in (old, new), (k, labels[k - 1])
        assert leftovers(out, *[p for s in sets for p in s]) == [], labels[k - 1]
        outcomes.append("new" if state == new else "old")
    # the next run proper also succeeds and leaves nothing behind
    assert _cli(server, argv_new, {}).returncode == 0
    assert [snapshot(s) for s in sets] == new and leftovers(out) == []
    return labels, outcomes


@pytest.mark.faults
@pytest.mark.slow
def test_kill_at_every_point_geopackage_rasters_and_tree(plans, tmp_path, server):
    out = tmp_path / "out"
    out.mkdir()
    assert run(*_rooms_argv(plans[0], out), "-q") == 0
    _user_layer(out / "r.gpkg")  # another layer in the GeoPackage: copied and kept
    labels, outcomes = _sweep(server, _rooms_argv(plans[1], out), out, [_rooms_outputs(out)], tmp_path)
    assert len(labels) == 14 and outcomes.count("new") == 5  # 4 renames + journal removal
    assert set(_layers(out / "r.gpkg")) == {"rooms", "doors", "adjacency", "my_survey"}


@pytest.mark.faults
@pytest.mark.slow
def test_kill_at_every_point_shapefile_folder_and_labels(plans, tmp_path, server):
    out = tmp_path / "out"
    out.mkdir()
    argv = ["rooms", plans[0], "-o", out / "shapes", "--labels", out / "l.tif"]
    assert run(*argv, "-q") == 0
    (out / "shapes" / "mine.txt").write_text("kept")
    argv_new = ["rooms", plans[1], "-o", out / "shapes", "--labels", out / "l.tif", "--overwrite"]
    labels, outcomes = _sweep(server, argv_new, out, [[out / "shapes", out / "l.tif"]], tmp_path)
    assert "new" in outcomes and "old" in outcomes
    assert (out / "shapes" / "mine.txt").read_text() == "kept"


@pytest.mark.faults
@pytest.mark.slow
def test_kill_at_every_point_shp_path_beside_other_files(plans, tmp_path, server):
    out = tmp_path / "out"
    out.mkdir()
    (out / "mine.shp").write_bytes(b"a user's file beside the set")
    argv = ["rooms", plans[0], "-o", out / "x.shp"]
    assert run(*argv, "-q") == 0
    names = [out / f"x_{n}.{s}" for n in ("rooms", "doors", "adjacency") for s in ("shp", "shx", "dbf")]
    labels, outcomes = _sweep(server, ["rooms", plans[1], "-o", out / "x.shp", "--overwrite"], out,
                              [names], tmp_path)
    assert "new" in outcomes and "old" in outcomes
    assert (out / "mine.shp").read_bytes() == b"a user's file beside the set"


def _unshare_ok():
    if shutil.which("unshare") is None or shutil.which("mount") is None:
        return False
    probe = subprocess.run(["unshare", "-rm", "sh", "-c",
                            "d=$(mktemp -d) && mount -t tmpfs -o size=64k tmpfs $d && umount $d"],
                           capture_output=True)
    return probe.returncode == 0


@pytest.mark.faults
@pytest.mark.slow
@pytest.mark.skipif(not _unshare_ok(), reason="cannot mount a small tmpfs (needs unshare -rm and mount)")
def test_real_full_disk_on_gpkg_shp_tif_json(plans, tmp_path):
    """A real full file system (a small tmpfs in a private mount namespace)."""
    disk = tmp_path / "disk"
    disk.mkdir()
    small, big = plans[0], _plan_tif(tmp_path / "big.tif", 3, shape=(400, 500))
    d = str(disk)
    # one interpreter in a private mount namespace runs every command (in turn, in-process)
    script = f"""
import contextlib, io, json, os, shutil, subprocess, sys
from indoortopo import cli
subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3m", "tmpfs", {d!r}], check=True)
def run(*argv):
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        rc = cli.main([*argv, "-q"])
    return rc, err.getvalue()
small, big, d, t = {str(small)!r}, {str(big)!r}, {d!r}, {str(tmp_path)!r}
for argv in (["rooms", small, "-o", d + "/r.gpkg", "--tree", d + "/t.json"],
             ["rooms", small, "-o", d + "/shp"], ["pyramid", small, "-o", d + "/h.tif"]):
    assert run(*argv)[0] == 0
shutil.copytree(d, t + "/before")
with open(d + "/fill", "wb", buffering=0) as fh:
    try:
        while True:
            fh.write(bytes(4096))
    except OSError:
        pass
os.truncate(d + "/fill", os.path.getsize(d + "/fill") - 8192)
results = {{
    "gpkg": run("rooms", big, "-o", d + "/r.gpkg"),
    "shp": run("rooms", big, "-o", d + "/shp", "--overwrite"),
    "tif": run("pyramid", big, "-o", d + "/h.tif"),
    "json": run("rooms", big, "-o", t + "/elsewhere.gpkg", "--tree", d + "/t.json"),
}}
os.unlink(d + "/fill")
shutil.copytree(d, t + "/after")
json.dump(results, open(t + "/results.json", "w"))
"""
    env = {**os.environ, "PYTHONPATH": TOOLKIT}
    proc = subprocess.run(["unshare", "-m", sys.executable, "-c", script], capture_output=True,
                          text=True, timeout=900, env=env)
    assert proc.returncode == 0, proc.stderr
    results = json.loads((tmp_path / "results.json").read_text())
    for kind, name in (("gpkg", "r.gpkg"), ("shp", "shp"), ("tif", "h.tif"), ("json", "t.json")):
        rc, err = results[kind]
        assert rc == 2, (kind, err)
        assert "Traceback" not in err and "the disk is full" in err and name in err, (kind, err)
    before, after = tmp_path / "before", tmp_path / "after"
    assert sorted(p.name for p in after.iterdir()) == sorted(p.name for p in before.iterdir())
    for p in before.iterdir():
        assert digest(p) == digest(after / p.name), p.name
    assert not (tmp_path / "elsewhere.gpkg").exists()  # one unit: no new rooms beside an old tree


def test_update_false_replaces_a_broken_geopackage_of_the_callers_own(tmp_path):
    out = tmp_path / "plan.gpkg"
    out.write_bytes(b"SQLite format 3\0" + bytes(84))  # a truncated file
    layer = gpd.GeoDataFrame({"a": [1]}, geometry=[sg.Point(0, 0)], crs=CRS)
    with pytest.raises(OutputPathError, match="is not a GeoPackage"):
        io.write_layers(out, {"rooms": layer})
    assert out.stat().st_size == 100
    io.write_layers(out, {"rooms": layer}, update=False)  # a batch rewriting its own output
    assert _layers(out) == {"rooms": "features"}
    empty = tmp_path / "empty.gpkg"
    empty.touch()  # an empty file holds nothing to keep
    io.write_layers(empty, {"rooms": layer})
    assert _layers(empty) == {"rooms": "features"}


def test_non_utf8_input_name_is_refused_with_status_2(plans, tmp_path, capsys):
    bad = Path(os.fsdecode(os.fsencode(str(tmp_path)) + b"/pl\xe4n.tif"))
    shutil.copy(plans[0], bad)
    assert run("rooms", bad, "-o", tmp_path / "r.gpkg", "-q") == 2
    err = capsys.readouterr().err
    assert "PLAN: the file name" in err and "pl\\xe4n.tif" in err and "not valid UTF-8" in err
    assert not (tmp_path / "r.gpkg").exists()


def test_symlinked_shapefile_folder_keeps_the_link(tmp_path):
    real = tmp_path / "real"
    layer = gpd.GeoDataFrame({"a": [1]}, geometry=[sg.Point(0, 0)], crs=CRS)
    io.write_layers(real, {"rooms": layer})
    (tmp_path / "link").symlink_to(real)
    io.write_layers(tmp_path / "link", {"rooms": layer.assign(a=[5])})
    assert (tmp_path / "link").is_symlink()
    assert gpd.read_file(real / "rooms.shp")["a"].tolist() == [5]
