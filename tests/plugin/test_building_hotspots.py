"""*Building hotspots* inside real QGIS, compared with the toolkit called directly."""

import html
import re
import warnings

import numpy as np
import pytest
from qgis.core import (
    QgsApplication,
    QgsFeature,
    QgsGeometry,
    QgsPointXY,
    QgsProcessingException,
    QgsVectorLayer,
)

import processing
from indoortopo.building import sample as bs
from indoortopo import stats
from indoortopo.stats import report
from indoortopo.building import building_room_graph, building_rooms, load_building
from indoortopo.stats import building_hotspots

CRS = "EPSG:25832"
PERMUTATIONS = 199
SEED = 5


@pytest.fixture(scope="module")
def brooms():
    return building_rooms(load_building(bs.building_path()))


@pytest.fixture(scope="module")
def events(brooms):
    """Events in EPSG:4326 with their floor in the field ``storey``: 20 in each room a
    connector reaches and in its door neighbours, 0-2 elsewhere.  As a QGIS memory layer and
    as the toolkit's GeoDataFrame in the floors' CRS (what the algorithm transforms them to)."""
    import geopandas as gpd
    from pyproj import Transformer

    rooms, adj = building_room_graph(brooms)
    uid = {(f, int(r)): int(u) for f, r, u in zip(rooms["floor"], rooms["floor_room"], rooms["room_id"])}
    core = {uid[(v["floor_a"], v["room_a"])] for v in brooms.vertical} | {
        uid[(v["floor_b"], v["room_b"])] for v in brooms.vertical}
    busy = set(core)
    for a, b, kind in zip(adj["room_a"], adj["room_b"], adj["kind"]):
        if kind == "door" and (a in core or b in core):
            busy |= {int(a), int(b)}
    rng = np.random.default_rng(3)
    xy, floors = [], []
    for rid, fl, geom in zip(rooms["room_id"], rooms["floor"], rooms.geometry):
        n = 20 if rid in busy else int(rng.integers(0, 3))
        p = geom.representative_point()
        xy += [(p.x, p.y)] * n
        floors += [fl] * n
    xy = np.array(xy)
    lon, lat = Transformer.from_crs(CRS, "EPSG:4326", always_xy=True).transform(xy[:, 0], xy[:, 1])
    layer = QgsVectorLayer("Point?crs=EPSG:4326&field=storey:string&field=w:double", "fixes", "memory")
    feats = []
    for x, y, fl in zip(lon, lat, floors):
        f = QgsFeature(layer.fields())
        f.setGeometry(QgsGeometry.fromPointXY(QgsPointXY(float(x), float(y))))
        f.setAttributes([fl, 1.0])
        feats.append(f)
    assert layer.dataProvider().addFeatures(feats)[0]
    from shapely.geometry import Point
    gdf = gpd.GeoDataFrame({"storey": floors, "w": np.ones(len(floors))},
                           geometry=[Point(p) for p in xy], crs=CRS)
    return {"layer": layer, "gdf": gdf}


def _direct(brooms, events, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", stats.StatsWarning)
        return building_hotspots(brooms, events["gdf"] if events is not None else None,
                                 **{"permutations": PERMUTATIONS, "seed": SEED, **kw})


def _same(got, want):
    """A QGIS attribute equals a toolkit float (NULL for NaN)."""
    if want != want:
        return got is None or (hasattr(got, "isNull") and got.isNull())
    return got == pytest.approx(want, rel=1e-9, abs=1e-12)


def _compare(out, direct):
    assert out.featureCount() == len(direct.layer)
    got = {f["room_key"]: f for f in out.getFeatures()}
    assert set(got) == set(direct.layer["room_key"])
    for _, row in direct.layer.iterrows():
        f = got[row["room_key"]]
        assert f["floor"] == row["floor"] and f["room_id"] == row["room_id"]
        assert f["floor_room"] == row["floor_room"]
        assert _same(f["value"], row["value"])
        assert _same(f["gi_z"], row["gi_z"]) and _same(f["gi_p"], row["gi_p"])
        assert _same(f["lisa_i"], row["lisa_i"]) and _same(f["lisa_p"], row["lisa_p"])
        assert f["gi_bin"] == row["gi_bin"] and f["lisa_cl"] == row["lisa_cl"]
    return got


def test_registered(plugin):
    alg = QgsApplication.processingRegistry().algorithmById("indoortopo:building_hotspots")
    assert alg is not None and alg.displayName() == "Building hotspots"
    assert alg.group() == "Floorplan analysis"
    assert {p.name(): p.type() for p in alg.destinationParameterDefinitions()} == {
        "OUTPUT": "sink", "REPORT": "fileDestination"}
    names = {p.name() for p in alg.parameterDefinitions()}
    assert {"BUILDING", "FLOORS", "FLOOR_IDS", "CONNECTORS", "STOREY", "METHOD", "EVENTS",
            "FLOOR_FIELD", "EVENT_WEIGHT", "FIELD", "VERTICAL", "WEIGHTS", "PERMUTATIONS",
            "SEED", "FDR", "ALPHA", "P_VALUES"} <= names
    outs = {o.name() for o in alg.outputDefinitions()}
    assert {"MORAN_I", "MORAN_P", "VERTICAL_PAIRS", "HOT_SPOTS", "COLD_SPOTS"} <= outs


def test_fdr_alpha_and_p_values_reach_the_toolkit(plugin, brooms, events):
    base = {"BUILDING": str(bs.building_path()), "EVENTS": events["layer"],
            "FLOOR_FIELD": "storey", "SEED": SEED, "OUTPUT": "TEMPORARY_OUTPUT", "REPORT": ""}
    res = processing.run("indoortopo:building_hotspots", dict(base, FDR=True, ALPHA=0.1,
                                                             P_VALUES=1))
    direct = _direct(brooms, events, floor_field="storey", fdr=True, alpha=0.1,
                     p_values="permutation", permutations=None)
    assert direct.parameters["permutations"] > 999  # chosen for the FDR threshold
    _compare(res["OUTPUT"], direct)
    with pytest.raises(QgsProcessingException, match=r"use at least \d+ permutations"):
        processing.run("indoortopo:building_hotspots",
                       dict(base, FDR=True, P_VALUES=1, PERMUTATIONS=99))


def test_min_neighbours_reaches_the_toolkit(plugin, brooms, events):
    alg = QgsApplication.processingRegistry().algorithmById("indoortopo:building_hotspots")
    assert alg.parameterDefinition("MIN_NEIGHBOURS").defaultValue() == 2
    base = {"BUILDING": str(bs.building_path()), "EVENTS": events["layer"],
            "FLOOR_FIELD": "storey", "SEED": SEED, "OUTPUT": "TEMPORARY_OUTPUT", "REPORT": ""}
    res = processing.run("indoortopo:building_hotspots",
                         dict(base, MIN_NEIGHBOURS=1, PERMUTATIONS=PERMUTATIONS))
    direct = _direct(brooms, events, floor_field="storey", min_neighbours=1)
    assert direct.parameters["min_neighbours"] == 1
    _compare(res["OUTPUT"], direct)


def test_events_from_the_building_file_match_toolkit(plugin, brooms, events, tmp_path):
    page = tmp_path / "building.html"
    res = processing.run("indoortopo:building_hotspots", {
        "BUILDING": str(bs.building_path()), "EVENTS": events["layer"], "FLOOR_FIELD": "storey",
        "PERMUTATIONS": PERMUTATIONS, "SEED": SEED, "OUTPUT": "TEMPORARY_OUTPUT",
        "REPORT": str(page)})
    direct = _direct(brooms, events, floor_field="storey")
    out = res["OUTPUT"]
    assert out.crs().authid() == CRS
    got = _compare(out, direct)
    # every event was found in a room of its own floor after 4326 -> 25832
    assert sum(f["n_events"] for f in got.values()) == len(events["gdf"])
    for _, row in direct.layer.iterrows():
        assert got[row["room_key"]]["n_events"] == row["n_events"]
    assert res["MORAN_I"] == pytest.approx(direct.global_stats.moran_i, rel=1e-12)
    assert res["GEARY_C"] == pytest.approx(direct.global_stats.geary_c, rel=1e-12)
    assert res["N_ROOMS"] == direct.global_stats.n
    assert res["VERTICAL_PAIRS"] == 2 == int(report.neighbour_pairs(direct)["vertical"].sum())
    key = dict(zip(direct.layer["room_id"], direct.layer["room_key"]))
    assert res["HOT_SPOTS"] == ", ".join(key[i] for i in direct.gi.hot())
    assert res["HOT_SPOTS"]  # the planted cluster is found
    # the report: one section per floor and one for the building, from the same numbers
    assert res["REPORT"] == str(page) and page.is_file()
    text = page.read_text(encoding="utf-8")
    floors = re.findall(r'<section class="floor" id="[^"]+" data-floor="([^"]+)">', text)
    assert floors == ["F1", "F2"] and text.count('<section class="building"') == 1
    assert text.count("data:image/png;base64,") == 3
    assert "E1 (elevator)" in text and "S1 (stairs)" in text
    for hot in res["HOT_SPOTS"].split(", "):
        assert f"<td class=\"l\">{html.escape(hot)}</td>" in text


def test_without_vertical_adjacency(plugin, brooms, events):
    res = processing.run("indoortopo:building_hotspots", {
        "BUILDING": str(bs.building_path()), "EVENTS": events["layer"], "FLOOR_FIELD": "storey",
        "EVENT_WEIGHT": "w", "VERTICAL": False, "PERMUTATIONS": PERMUTATIONS, "SEED": SEED,
        "OUTPUT": "TEMPORARY_OUTPUT", "REPORT": ""})
    direct = _direct(brooms, events, floor_field="storey", weight="w", vertical=False)
    with_vertical = _direct(brooms, events, floor_field="storey", weight="w")
    _compare(res["OUTPUT"], direct)
    assert res["VERTICAL_PAIRS"] == 0
    assert res["MORAN_I"] == pytest.approx(direct.global_stats.moran_i, rel=1e-12)
    # the connector rooms lose their neighbour on the other floor: their Gi* changes
    rooms = set(direct.layer.loc[direct.layer["floor_room"].isin([v["room_a"] for v in brooms.vertical])
                                 & (direct.layer["floor"] == "F1"), "room_key"])
    assert rooms == {f"F1:{v['room_a']}" for v in brooms.vertical}
    flat = direct.layer.set_index("room_key")["gi_z"]
    tall = with_vertical.layer.set_index("room_key")["gi_z"]
    for key in rooms:
        assert flat[key] != pytest.approx(tall[key], rel=1e-3)
    assert "REPORT" not in res


def test_room_field_from_floor_rasters_and_connectors(plugin, brooms):
    data = bs.building_path().parent
    res = processing.run("indoortopo:building_hotspots", {
        "FLOORS": [str(data / "sample_floor.tif"), str(data / "sample_floor2.tif")],
        "FLOOR_IDS": "F1, F2", "CONNECTORS": str(data / "sample_connectors.geojson"),
        "STOREY": 3.5, "FIELD": "area", "WEIGHTS": 2, "K": 3, "PERMUTATIONS": PERMUTATIONS,
        "SEED": SEED, "OUTPUT": "TEMPORARY_OUTPUT", "REPORT": ""})
    direct = _direct(brooms, None, field="area", weights="knn:3")
    _compare(res["OUTPUT"], direct)
    assert res["VERTICAL_PAIRS"] == 0  # knn stays on one floor
    assert res["MORAN_I"] == pytest.approx(direct.global_stats.moran_i, rel=1e-12)


def test_errors(plugin, events, tmp_path):
    base = {"BUILDING": str(bs.building_path()), "PERMUTATIONS": 9, "OUTPUT": "TEMPORARY_OUTPUT",
            "REPORT": ""}
    with pytest.raises(QgsProcessingException, match="give exactly one of EVENTS"):
        processing.run("indoortopo:building_hotspots", base)
    with pytest.raises(QgsProcessingException, match="give exactly one of EVENTS .*, not both"):
        processing.run("indoortopo:building_hotspots",
                       dict(base, EVENTS=events["layer"], FLOOR_FIELD="storey", FIELD="area"))
    with pytest.raises(QgsProcessingException, match="has no field 'floor'.*storey"):
        processing.run("indoortopo:building_hotspots", dict(base, EVENTS=events["layer"]))
    with pytest.raises(QgsProcessingException, match=r"REPORT|must end in \.html or \.htm"):
        processing.run("indoortopo:building_hotspots",
                       dict(base, EVENTS=events["layer"], FLOOR_FIELD="storey",
                            REPORT=str(tmp_path / "r.txt")))
    assert not (tmp_path / "r.txt").exists()
    wrong = QgsVectorLayer("Point?crs=EPSG:25832&field=storey:string", "wrong", "memory")
    f = QgsFeature(wrong.fields())
    f.setGeometry(QgsGeometry.fromPointXY(QgsPointXY(413010.0, 5317990.0)))
    f.setAttributes(["F9"])
    assert wrong.dataProvider().addFeatures([f])[0]
    with pytest.raises(QgsProcessingException, match="not in the building: F9"):
        processing.run("indoortopo:building_hotspots",
                       dict(base, EVENTS=wrong, FLOOR_FIELD="storey"))
