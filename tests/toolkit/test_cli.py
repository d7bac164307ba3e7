import json
import subprocess
import sys
from pathlib import Path

import geopandas as gpd
import numpy as np
import pytest
import rasterio
from affine import Affine

from indoortopo import cli, io, synthetic
from indoortopo.topology import vector

CRS = "EPSG:25832"


@pytest.fixture(scope="module")
def plan_tif(tmp_path_factory):
    plan = synthetic.office_floor((300, 400), seed=5, pixel_size=0.05)
    path = tmp_path_factory.mktemp("plan") / "floor.tif"
    io.write_raster(path, plan.free.astype(np.uint8) * 255,
                    transform=Affine(0.05, 0, 413000, 0, -0.05, 5318000), crs=CRS)
    return path


def run(*args):
    return cli.main([str(a) for a in args])


def test_rooms_writes_geopackage_rasters_and_tree(plan_tif, tmp_path):
    out = tmp_path / "rooms.gpkg"
    rc = run("rooms", plan_tif, "-o", out, "--labels", tmp_path / "labels.tif",
             "--height", tmp_path / "h.tif", "--degree", tmp_path / "d.tif",
             "--tree", tmp_path / "tree.json", "-q")
    assert rc == 0
    rooms = gpd.read_file(out, layer="rooms")
    doors = gpd.read_file(out, layer="doors")
    adj = gpd.read_file(out, layer="adjacency")
    plan = io.read_floorplan(plan_tif)
    assert rooms.crs.to_epsg() == 25832
    assert rooms.geometry.area.sum() == pytest.approx(plan.free_area)
    assert len(doors) == len(adj) > 0
    with rasterio.open(tmp_path / "labels.tif") as ds:
        labels = ds.read(1)
        assert ds.dtypes[0] == "uint32" and ds.crs.to_epsg() == 25832
    assert labels.max() == len(rooms) and ((labels > 0) == plan.free).all()
    with rasterio.open(tmp_path / "h.tif") as ds:
        assert ds.read(1).max() > 5
    tree = json.loads((tmp_path / "tree.json").read_text())
    assert sum(n["kernel"] for n in tree["nodes"]) == len(rooms)


def test_rooms_to_shapefiles_and_graphml(plan_tif, tmp_path):
    rc = run("rooms", plan_tif, "-o", tmp_path / "shp", "--tree", tmp_path / "t.graphml", "-q")
    assert rc == 0
    assert sorted(p.name for p in (tmp_path / "shp").glob("*.shp")) == [
        "adjacency.shp", "doors.shp", "rooms.shp"]
    rooms = gpd.read_file(tmp_path / "shp" / "rooms.shp")
    assert {"room_id", "area", "perimeter", "max_height", "kernel_lvl", "door_count"} <= set(rooms.columns)
    assert (tmp_path / "t.graphml").read_text().startswith("<?xml")


def test_pyramid_command(plan_tif, tmp_path):
    rc = run("pyramid", plan_tif, "-o", tmp_path / "h.tif", "--degree", tmp_path / "d.tif",
             "--tau", 10, "--components", tmp_path / "c.gpkg", "-q")
    assert rc == 0
    comps = gpd.read_file(tmp_path / "c.gpkg", layer="components")
    assert len(comps) > 1 and (comps.tau == 10).all()
    with rasterio.open(tmp_path / "d.tif") as ds:
        assert ds.read(1).max() == 8


@pytest.mark.parametrize("args, message", [
    (["rooms", "missing.tif", "-o", "{tmp}/x.gpkg"], "missing.tif"),
    (["rooms", "{plan}", "-o", "{tmp}/nofolder/x.gpkg"], "does not exist"),
    (["rooms", "{plan}", "-o", "{tmp}/x.xyz"], "cannot tell the vector format"),
    (["rooms", "{plan}", "-o", "{tmp}/x.gpkg", "--labels", "{tmp}/l.png"], "must end in"),
    (["rooms", "{plan}", "-o", "{tmp}/x.gpkg", "--method", "magic"], "--method must be one of"),
    (["pyramid", "{plan}", "-o", "{tmp}/h.tif", "--tau", "2"], "--tau and --components go together"),
])
def test_bad_input_gives_a_clear_error_and_no_output(args, message, plan_tif, tmp_path, capsys):
    args = [a.format(tmp=tmp_path, plan=plan_tif) for a in args]
    assert cli.main(args + ["-q"]) == 2
    err = capsys.readouterr().err
    assert message in err and "error" in err
    assert list(tmp_path.iterdir()) == []


def test_blank_plans_are_refused(tmp_path, capsys):
    for name, value in (("black.tif", 0), ("white.tif", 255)):
        io.write_raster(tmp_path / name, np.full((20, 20), value, np.uint8),
                        transform=Affine(1, 0, 0, 0, -1, 20), crs=CRS)
        assert run("rooms", tmp_path / name, "-o", tmp_path / "o.gpkg", "-q") == 2
    err = capsys.readouterr().err
    assert "no free" in err and "invert" in err
    assert not (tmp_path / "o.gpkg").exists()


def test_failure_while_writing_leaves_no_partial_file(plan_tif, tmp_path, monkeypatch, capsys):
    """A failure inside the writers themselves, each output in turn: a full disk injected by
    the atomic-write module's hook at the start and at the end of each output's write (and
    of the journal).  Status 2 naming the file, and nothing left behind: not even the
    outputs written before the failing one (they are one unit)."""
    from indoortopo.io import atomic as _atomic

    outs = [tmp_path / n for n in ("o.gpkg", "l.tif", "h.tif", "t.json")]
    argv = ["rooms", plan_tif, "-o", outs[0], "--labels", outs[1], "--height", outs[2],
            "--tree", outs[3], "-q"]
    monkeypatch.setenv(_atomic.FAULT_KIND_ENV, "enospc")
    for k in range(1, 10):  # 4 outputs x (start, end of the write) + the journal
        monkeypatch.setenv(_atomic.FAULT_AT_ENV, str(k))
        monkeypatch.setattr(_atomic, "_fault_count", 0)
        assert run(*argv) == 2
        err = capsys.readouterr().err
        target = outs[(k - 1) // 2].name if k < 9 else ".indoortopo-journal-"
        assert f"cannot write {tmp_path}/{target}" in err and "the disk is full" in err, (k, err)
        assert list(tmp_path.iterdir()) == [], k


@pytest.mark.filterwarnings("ignore::rasterio.errors.NotGeoreferencedWarning")
def test_pixel_size_for_plans_without_georeferencing(tmp_path):
    free = np.zeros((40, 60), np.uint8)
    free[2:38, 2:58] = 255
    with rasterio.open(tmp_path / "plain.png", "w", driver="PNG", width=60, height=40, count=1,
                       dtype="uint8") as ds:
        ds.write(free, 1)
    assert run("rooms", tmp_path / "plain.png", "-o", tmp_path / "o.gpkg", "--pixel-size", 0.1, "-q") == 0
    rooms = gpd.read_file(tmp_path / "o.gpkg", layer="rooms")
    assert rooms.area.sum() == pytest.approx(36 * 56 * 0.01)


def test_demo_and_module_entry_point(tmp_path):
    assert run("demo", "-o", tmp_path / "demo", "-q") == 0
    rooms = gpd.read_file(tmp_path / "demo" / "rooms.gpkg", layer="rooms")
    assert len(rooms) > 20 and rooms.crs.to_epsg() == 25832
    proc = subprocess.run([sys.executable, "-m", "indoortopo", "rooms", "--help"],
                          capture_output=True, text=True, check=True)
    assert "--pixel-size" in proc.stdout and "GeoPackage" in proc.stdout


def test_bundled_sample_is_what_the_generator_makes():
    plan = io.read_floorplan(synthetic.sample_path())
    expected = synthetic.sample_plan()
    np.testing.assert_array_equal(plan.free, expected.free)
    assert plan.crs is not None and "25832" in plan.crs or "UTM zone 32N" in plan.crs
    assert tuple(plan.transform)[:6] == tuple(synthetic.sample_transform())[:6]


def test_evaluate_scores_a_run_against_its_own_ground_truth(tmp_path, capsys):
    plan = synthetic.two_rooms_and_door(room=(20, 30), wall=2, door=4)
    t = Affine(1, 0, 0, 0, -1, plan.free.shape[0])
    io.write_raster(tmp_path / "plan.tif", plan.free.astype(np.uint8) * 255, transform=t, crs=CRS)
    io.write_raster(tmp_path / "gt.tif", plan.labels.astype(np.int32), transform=t, crs=CRS)
    assert run("rooms", tmp_path / "plan.tif", "-o", tmp_path / "r.gpkg", "--labels",
               tmp_path / "pred.tif", "-q") == 0
    assert run("evaluate", tmp_path / "pred.tif", tmp_path / "gt.tif", "--gt-format", "labels",
               "-o", tmp_path / "s.json", "-q") == 0
    scores = json.loads((tmp_path / "s.json").read_text())
    assert scores["n_rooms"] == 2 and scores["n_segments"] == 2
    assert scores["f1"] == 1.0 and scores["mean_iou"] > 0.95
    assert "mean_iou" in capsys.readouterr().out
    # a missing input: exit 2, a message naming it in the CLI's words, no output file
    assert run("evaluate", tmp_path / "nope.tif", tmp_path / "gt.tif", "-o", tmp_path / "s2.json",
               "-q") == 2
    err = capsys.readouterr().err
    assert f"predicted label raster PRED {tmp_path / 'nope.tif'} does not exist" in err
    assert "--labels PRED.tif" in err and "ground-truth" not in err
    assert run("evaluate", tmp_path / "pred.tif", tmp_path / "nogt.tif", "-o", tmp_path / "s2.json",
               "-q") == 2
    assert f"ground-truth file {tmp_path / 'nogt.tif'} does not exist" in capsys.readouterr().err
    assert not (tmp_path / "s2.json").exists()
