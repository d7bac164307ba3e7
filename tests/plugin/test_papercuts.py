"""QGIS side of issue 19's papercuts: optional secondary outputs, a CRS for plans without one."""

import numpy as np
import pytest
import rasterio
from affine import Affine
from PIL import Image
from qgis.core import QgsProcessingException, QgsProcessingParameterDefinition

import processing
from indoortopo import synthetic


def test_rooms_runs_without_the_secondary_outputs(plugin, office_tif, expected):
    from qgis.core import QgsApplication

    alg = QgsApplication.processingRegistry().algorithmById("indoortopo:rooms")
    for key in ("DOORS", "ADJACENCY"):
        p = alg.parameterDefinition(key)
        assert p.flags() & QgsProcessingParameterDefinition.FlagOptional, key
        assert p.createByDefault(), key  # still made by default in the dialog
    assert not alg.parameterDefinition("ROOMS").flags() & QgsProcessingParameterDefinition.FlagOptional
    res = processing.run("indoortopo:rooms", {"INPUT": str(office_tif),
                                               "ROOMS": "TEMPORARY_OUTPUT"})
    assert res["ROOMS"].featureCount() == expected["rooms"].rooms.count
    assert not res.get("DOORS") and not res.get("ADJACENCY")
    assert res["DOOR_COUNT"] == expected["rooms"].rooms.doors.count


def test_crs_parameter_for_a_png_with_a_world_file(plugin, tmp_path):
    free = np.asarray(synthetic.two_rooms_and_door().free)
    png = tmp_path / "plan.png"
    Image.fromarray(free.astype(np.uint8) * 255).save(png)
    t = Affine(0.05, 0, 413000.0, 0, -0.05, 5318000.0)
    png.with_suffix(".pgw").write_text(f"0.05\n0\n0\n-0.05\n{t.c + 0.025}\n{t.f - 0.025}\n")
    labels = tmp_path / "labels.tif"
    res = processing.run("indoortopo:rooms", {
        "INPUT": str(png), "CRS": "EPSG:25832", "ROOMS": "TEMPORARY_OUTPUT",
        "LABELS": str(labels)})
    assert res["ROOMS"].crs().authid() == "EPSG:25832"
    with rasterio.open(labels) as ds:
        assert ds.crs.to_epsg() == 25832
    bad = {"INPUT": str(png), "CRS": "EPSG:4326", "ROOMS": "TEMPORARY_OUTPUT"}
    with pytest.raises(QgsProcessingException, match="CRS .*is geographic"):
        processing.run("indoortopo:rooms", bad)
