"""The *Route guidance* algorithm inside real QGIS, compared with the toolkit called directly."""

import pytest
from qgis.core import QgsApplication, QgsProcessingException

from conftest import CRS, ORIGIN, PIXEL

import processing

from indoortopo import io as tio
from indoortopo.routing.guidance import guidance_job

STEP_FIELDS = {"step", "kind", "direction", "angle", "length", "unit", "dist_from", "dist_to",
               "doors", "turns", "level", "text"}


def _map(row, col):
    return (ORIGIN[0] + (col + 0.5) * PIXEL, ORIGIN[1] - (row + 0.5) * PIXEL)


@pytest.fixture(scope="module")
def ends(office):
    import numpy as np

    rr, cc = np.nonzero(office.free)
    out = []
    for near in ((30, 30), (270, 370)):
        i = int(np.argmin((rr - near[0]) ** 2 + (cc - near[1]) ** 2))
        out.append(_map(int(rr[i]), int(cc[i])))
    return out


def test_guidance_registered(plugin):
    alg = QgsApplication.processingRegistry().algorithmById("indoortopo:guidance")
    assert alg is not None and alg.displayName() == "Route guidance"
    names = [p.name() for p in alg.parameterDefinitions()]
    assert names[:5] == ["INPUT", "BAND", "FREE_THRESHOLD", "INVERT", "PIXEL_SIZE"]
    assert {"START", "GOAL", "MAX_INSTRUCTIONS", "WEIGHTING"} <= set(names)
    outs = {p.name(): p.type() for p in alg.destinationParameterDefinitions()}
    assert outs == {"STEPS": "sink", "MAP": "fileDestination"}


@pytest.mark.parametrize("n, suffix", [(5, "png"), (2, "svg")])
def test_guidance_matches_toolkit(plugin, office_tif, ends, tmp_path, n, suffix):
    a, b = ends
    out_map = tmp_path / f"map.{suffix}"
    res = processing.run("indoortopo:guidance", {
        "INPUT": str(office_tif), "START": f"{a[0]},{a[1]} [{CRS}]",
        "GOAL": f"{b[0]},{b[1]} [{CRS}]", "MAX_INSTRUCTIONS": n,
        "STEPS": "TEMPORARY_OUTPUT", "MAP": str(out_map)})
    direct = guidance_job(tio.read_floorplan(office_tif), a, b, max_instructions=n).guidance
    steps = res["STEPS"]
    assert steps.crs().authid() == CRS
    assert {f.name() for f in steps.fields()} >= STEP_FIELDS
    feats = list(steps.getFeatures())
    assert len(feats) == direct.count == res["COUNT"] <= n
    assert [f["text"] for f in feats] == [i.text for i in direct.instructions]
    assert [f["kind"] for f in feats] == [i.kind for i in direct.instructions]
    assert all(f["unit"] == "m" for f in feats)
    assert sum(f["length"] for f in feats) == pytest.approx(res["LENGTH"], rel=1e-2)
    assert sum(f.geometry().length() for f in feats) == pytest.approx(res["LENGTH"], rel=1e-9)
    assert res["TEXT"] == direct.text and res["TEXT"].rstrip().endswith("you have arrived.")
    data = out_map.read_bytes()
    assert data[:4] == b"\x89PNG" if suffix == "png" else b"<svg" in data[:1000]


def test_single_step_and_no_map(plugin, office_tif, ends):
    a, b = ends
    res = processing.run("indoortopo:guidance", {
        "INPUT": str(office_tif), "START": f"{a[0]},{a[1]} [{CRS}]",
        "GOAL": f"{b[0]},{b[1]} [{CRS}]", "MAX_INSTRUCTIONS": 1, "STEPS": "TEMPORARY_OUTPUT"})
    assert res["COUNT"] == 1
    assert next(res["STEPS"].getFeatures())["kind"] == "go"
    assert res["TEXT"].startswith("1. Go to the destination (")


def test_facing_starts_from_the_person(plugin, office_tif, ends):
    a, b = ends
    params = {"INPUT": str(office_tif), "START": f"{a[0]},{a[1]} [{CRS}]",
              "GOAL": f"{b[0]},{b[1]} [{CRS}]", "MAX_INSTRUCTIONS": 5, "STEPS": "TEMPORARY_OUTPUT"}
    plan = tio.read_floorplan(office_tif)
    for facing in (0.0, 90.0, 180.0, 270.0):
        res = processing.run("indoortopo:guidance", {**params, "FACING": facing})
        direct = guidance_job(plan, a, b, max_instructions=5, facing=facing).guidance
        assert res["TEXT"] == direct.text
    unset = processing.run("indoortopo:guidance", params)
    assert unset["TEXT"] == guidance_job(plan, a, b, max_instructions=5).guidance.text
    texts = {processing.run("indoortopo:guidance", {**params, "FACING": f})["TEXT"].splitlines()[0]
             for f in (0.0, 90.0, 180.0, 270.0)}
    assert len(texts) >= 3  # the first step depends on where the person faces


def test_point_outside_is_a_clear_error(plugin, office_tif, ends, tmp_path):
    a, _ = ends
    with pytest.raises(QgsProcessingException, match=r"goal .* is outside the plan"):
        processing.run("indoortopo:guidance", {
            "INPUT": str(office_tif), "START": f"{a[0]},{a[1]} [{CRS}]",
            "GOAL": f"{ORIGIN[0] - 100},{ORIGIN[1]} [{CRS}]", "STEPS": str(tmp_path / "s.gpkg"),
            "MAP": str(tmp_path / "m.png")})
    assert not (tmp_path / "s.gpkg").exists() and not (tmp_path / "m.png").exists()
