"""The papercuts a new user meets first (issue 19, part 4), one test each."""


import geopandas as gpd
import numpy as np
import pandas as pd
import pyproj
import pytest
import rasterio
from affine import Affine
from PIL import Image

from indoortopo import batch, cli, io, synthetic
from indoortopo.batch import runner
from indoortopo.building import validate_building
from indoortopo.errors import ArgumentError, FormatError
from indoortopo.routing import Router

ORIGIN = Affine(0.05, 0, 413000.0, 0, -0.05, 5318000.0)


def png_plan(folder, name="plan", world=True):
    """The two-rooms sample as a PNG, with a world file at ORIGIN (no .prj)."""
    free = np.asarray(synthetic.two_rooms_and_door().free)
    folder.mkdir(parents=True, exist_ok=True)
    Image.fromarray(free.astype(np.uint8) * 255).save(folder / f"{name}.png")
    if world:
        a, _, c, _, e, f = tuple(ORIGIN)[:6]
        (folder / f"{name}.pgw").write_text(f"{a}\n0\n0\n{e}\n{c + a / 2}\n{f + e / 2}\n")
    return folder / f"{name}.png"


def test_batch_folder_given_as_a_relative_path(tmp_path, monkeypatch):
    png_plan(tmp_path / "batchin", "office_h")
    monkeypatch.chdir(tmp_path)
    specs = batch.load_plans("batchin")
    assert [s.plan_id for s in specs] == ["office_h"]
    assert all(io.existing_path(s.path, "plan").is_file() for s in specs)
    assert specs[0].path == str((tmp_path / "batchin" / "office_h.png").resolve())


def test_batch_summary_counts_are_whole_numbers(tmp_path):
    done = batch.PlanOutcome("a", "B", "a", "a.png", "done", rooms=41, doors=40, free_area=12.5)
    failed = batch.PlanOutcome("b", "B", "b", "b.png", "failed", error_kind="FormatError",
                               error_message="bad")
    runner._write_tables(tmp_path, [done, failed])
    lines = (tmp_path / "summary.csv").read_text().splitlines()
    assert lines[1].startswith("a,B,a,done,41,40,12.5,")
    assert lines[2].startswith("b,B,b,failed,,,")
    table = pd.read_csv(tmp_path / "summary.csv")
    assert table["rooms"].tolist()[0] == 41


def test_coordinates_in_messages_keep_their_digits():
    free = np.asarray(synthetic.two_rooms_and_door().free)
    plan = io.floorplan_from_array(free, transform=ORIGIN, crs="EPSG:25832")
    r = Router(plan)
    with pytest.raises(ArgumentError) as info:
        r.route((413000.5, 5318000.25), (412000.125, 5318001.5))
    msg = str(info.value)
    assert ("start (413000.5, 5318000.25) is outside the plan (x from 413000 to 413003.3, "
            "y from 5317998.8 to 5318000)") in msg and "e+06" not in msg


def test_crs_for_a_plan_without_one(tmp_path, capsys):
    plan = png_plan(tmp_path)
    out = tmp_path / "a.gpkg"
    assert cli.main(["rooms", str(plan), "-o", str(out), "--labels", str(tmp_path / "a.tif"),
                     "--crs", "EPSG:25832", "-q"]) == 0
    assert gpd.read_file(out, layer="rooms").crs.to_epsg() == 25832
    with rasterio.open(tmp_path / "a.tif") as ds:
        assert ds.crs.to_epsg() == 25832
    # bad --crs values, in the words of the flag; nothing written
    for crs, words in (("EPSG:4326", "is geographic"), ("nonsense", "not a coordinate reference")):
        rc = cli.main(["rooms", str(plan), "-o", str(tmp_path / "b.gpkg"), "--crs", crs, "-q"])
        assert rc == 2 and f"--crs {crs}" in capsys.readouterr().err
    tif = tmp_path / "utm33.tif"
    io.write_raster(tif, np.asarray(synthetic.two_rooms_and_door().free).astype(np.uint8) * 255,
                    transform=ORIGIN, crs="EPSG:25833")
    rc = cli.main(["rooms", str(tif), "-o", str(tmp_path / "b.gpkg"), "--crs", "EPSG:25832", "-q"])
    err = capsys.readouterr().err
    assert rc == 2 and "already has a CRS (EPSG:25833)" in err and "--crs is for plans" in err
    assert not (tmp_path / "b.gpkg").exists()
    with pytest.raises(ArgumentError, match="needs a georeferenced plan"):
        io.with_crs(io.floorplan_from_array(np.ones((3, 3), bool)), "EPSG:25832")


def test_label_raster_has_the_local_frame_of_the_layers(tmp_path):
    plan = png_plan(tmp_path, world=False)
    out = tmp_path / "a.gpkg"
    assert cli.main(["rooms", str(plan), "-o", str(out), "--labels", str(tmp_path / "a.tif"),
                     "--pixel-size", "0.05", "-q"]) == 0
    layers_crs = gpd.read_file(out, layer="rooms").crs
    with rasterio.open(tmp_path / "a.tif") as ds:
        assert ds.crs is not None
        raster_crs = pyproj.CRS.from_wkt(ds.crs.to_wkt())
    assert raster_crs.name == layers_crs.name == "Local floorplan frame (metres)"
    assert raster_crs.axis_info[0].unit_name == layers_crs.axis_info[0].unit_name == "metre"


def _help(argv, capsys):
    with pytest.raises(SystemExit):
        cli.main(argv + ["--help"])
    return " ".join(capsys.readouterr().out.split())


def test_help_texts(capsys):
    route = _help(["route"], capsys)
    assert "--from X Y " in route and "--to X Y " in route and "[X Y ...]" not in route
    rooms = _help(["rooms"], capsys)
    assert "64250 on 16-bit" in rooms and "0/1" in rooms and "GIF" in rooms
    assert "x.shp, which writes x_rooms.shp, x_doors.shp and x_adjacency.shp" in rooms
    assert "--crs EPSG:XXXX" in rooms
    assert "X Y FLOOR" in _help(["building", "route"], capsys)


def test_shapefile_output_names_are_said(tmp_path, capsys):
    plan = png_plan(tmp_path)
    assert cli.main(["rooms", str(plan), "-o", str(tmp_path / "x.shp")]) == 0
    err = capsys.readouterr().err
    assert "this writes x_rooms.shp, x_doors.shp, x_adjacency.shp" in err
    assert (tmp_path / "x_rooms.shp").is_file() and not (tmp_path / "x.shp").exists()


def test_validate_with_a_missing_floor_raster_lists_only_that(tmp_path):
    from test_building import write_building

    floors = [{"id": "F0", "raster": "f0.tif"}, {"id": "F1", "raster": "gone.tif"}]
    problems = validate_building(write_building(tmp_path, floors=floors))
    errors = [str(p) for p in problems if p.severity == "error"]
    assert len(errors) == 1 and "floor F1" in errors[0] and "gone.tif" in errors[0], errors
    assert not any("connector" in str(p) for p in problems)


def test_truncated_tiff_is_called_truncated(tmp_path):
    tif = tmp_path / "t.tif"
    rng = np.random.default_rng(0)
    io.write_raster(tif, (rng.random((300, 400)) > 0.5).astype(np.uint8) * 255,
                    transform=ORIGIN, crs="EPSG:25832")
    data = tif.read_bytes()
    cut = tmp_path / "cut.tif"
    cut.write_bytes(data[:len(data) // 2])
    with pytest.raises(FormatError, match=r"cut.tif: the file is truncated or corrupt \(GDAL: .+\)"):
        io.read_floorplan(cut)
    assert io.read_floorplan(tif).shape == (300, 400)
