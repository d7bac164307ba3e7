"""The *Alternative routes* algorithm inside real QGIS, compared with the toolkit called directly."""

import numpy as np
import pytest
from qgis.core import QgsApplication, QgsProcessingException, QgsVectorLayer

from conftest import CRS, ORIGIN

import processing

from indoortopo import io as tio
from indoortopo import synthetic
from indoortopo.routing.alternatives import alternatives_job

PIXEL = 0.1
FIELDS = {"rank", "length", "cost", "stretch", "len_ratio", "h_sig", "sharing", "max_share", "local_opt",
          "method", "distinct", "tau", "iteration", "components", "rooms"}


def _map(row, col):
    return (ORIGIN[0] + (col + 0.5) * PIXEL, ORIGIN[1] - (row + 0.5) * PIXEL)


@pytest.fixture(scope="module")
def loop_tif(data_dir):
    """Two rooms joined by two corridors (narrow doors): exactly two distinct routes."""
    from affine import Affine

    free = synthetic.corridor_loop(n_corridors=2, door=2).free
    path = data_dir / "corridor_loop.tif"
    tio.write_raster(path, free.astype(np.uint8) * 255,
                     transform=Affine(PIXEL, 0, ORIGIN[0], 0, -PIXEL, ORIGIN[1]), crs=CRS)
    return path


def _point(p):
    return f"{p[0]!r},{p[1]!r} [{CRS}]"


def test_alternatives_registered(plugin):
    alg = QgsApplication.processingRegistry().algorithmById("indoortopo:alternatives")
    assert alg is not None and alg.displayName() == "Alternative routes"
    names = [p.name() for p in alg.parameterDefinitions()]
    assert names[:5] == ["INPUT", "BAND", "FREE_THRESHOLD", "INVERT", "PIXEL_SIZE"]
    assert {"START", "GOAL", "K", "METHOD", "DISTINCT", "TAU", "MAX_STRETCH", "MAX_SHARING",
            "MIN_LOCAL_OPT"} <= set(names)
    assert {p.name(): p.type() for p in alg.destinationParameterDefinitions()} == {"OUTPUT": "sink"}


@pytest.mark.parametrize("method_index, method", [(0, "penalty-topology"), (2, "plateau-height")])
def test_alternatives_match_toolkit(plugin, loop_tif, tmp_path, method_index, method):
    a, b = _map(17, 12), _map(17, 75)
    out = tmp_path / "alt.gpkg"
    res = processing.run("indoortopo:alternatives", {
        "INPUT": str(loop_tif), "START": _point(a), "GOAL": _point(b), "K": 3,
        "METHOD": method_index, "OUTPUT": str(out)})
    direct = alternatives_job(tio.read_floorplan(loop_tif), a, b, k=3, method=method)
    layer = QgsVectorLayer(res["OUTPUT"], "alternatives", "ogr")
    assert layer.isValid() and layer.crs().authid() == CRS
    assert res["COUNT"] == direct.alternatives.count == 2
    assert {f.name() for f in layer.fields()} >= FIELDS
    feats = sorted(layer.getFeatures(), key=lambda f: f["rank"])
    assert [f["rank"] for f in feats] == [1, 2]
    for f, alt in zip(feats, direct.alternatives.routes):
        assert f["method"] == method
        assert f["length"] == pytest.approx(alt.length, rel=1e-12)
        assert f.geometry().length() == pytest.approx(alt.length, rel=1e-9)
        assert f["rooms"] == ",".join(map(str, alt.rooms))


def test_one_corridor_and_filters(plugin, data_dir, tmp_path):
    from affine import Affine

    free = synthetic.corridor_loop(n_corridors=1, door=2).free
    path = data_dir / "corridor_one.tif"
    tio.write_raster(path, free.astype(np.uint8) * 255,
                     transform=Affine(PIXEL, 0, ORIGIN[0], 0, -PIXEL, ORIGIN[1]), crs=CRS)
    res = processing.run("indoortopo:alternatives", {
        "INPUT": str(path), "START": _point(_map(17, 12)), "GOAL": _point(_map(17, 75)),
        "K": 3, "METHOD": 1, "DISTINCT": 1, "MAX_STRETCH": 0, "OUTPUT": "TEMPORARY_OUTPUT"})
    assert res["COUNT"] == 1 and res["OUTPUT"].featureCount() == 1


def test_point_outside_is_a_clear_error(plugin, loop_tif, tmp_path):
    out = tmp_path / "alt.gpkg"
    with pytest.raises(QgsProcessingException, match=r"goal .* is outside the plan"):
        processing.run("indoortopo:alternatives", {
            "INPUT": str(loop_tif), "START": _point(_map(17, 12)),
            "GOAL": _point((ORIGIN[0] - 100, ORIGIN[1])), "OUTPUT": str(out)})
    assert not out.exists()
