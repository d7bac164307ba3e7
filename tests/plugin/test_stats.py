"""*Room hotspots* and *Global autocorrelation* inside real QGIS, compared with the toolkit."""

import warnings

import numpy as np
import pytest
from qgis.core import (
    QgsCategorizedSymbolRenderer,
    QgsFeature,
    QgsGeometry,
    QgsPointXY,
    QgsProcessingContext,
    QgsProcessingException,
    QgsProcessingFeedback,
    QgsProcessingOutputLayerDefinition,
    QgsProject,
    QgsVectorLayer,
)

from conftest import CRS

import processing
from indoortopo import stats

PERMUTATIONS = 199
SEED = 3


class _Messages(QgsProcessingFeedback):
    def __init__(self):
        super().__init__()
        self.errors = []

    def reportError(self, error, fatalError=False):  # noqa: N802,N803
        self.errors.append(error)
        super().reportError(error, fatalError)


def _run_error(alg, params):
    fb = _Messages()
    with pytest.raises(QgsProcessingException) as info:
        processing.run(alg, params, feedback=fb)
    return " | ".join([str(info.value)] + fb.errors)


def _frame(path):
    import geopandas as gpd

    return gpd.read_file(str(path))


@pytest.fixture(scope="module")
def plan_layers(plugin, office_tif, tmp_path_factory):
    """indoortopo:rooms run on the synthetic office: rooms and adjacency GeoPackages."""
    d = tmp_path_factory.mktemp("stats")
    res = processing.run("indoortopo:rooms", {
        "INPUT": str(office_tif), "ROOMS": str(d / "rooms.gpkg"), "DOORS": "TEMPORARY_OUTPUT",
        "ADJACENCY": str(d / "adjacency.gpkg")})
    rooms = _frame(res["ROOMS"])
    assert len(rooms) >= 5
    return {"rooms_path": res["ROOMS"], "adjacency_path": res["ADJACENCY"], "rooms": rooms,
            "adjacency": _frame(res["ADJACENCY"]), "dir": d}


def _sample_in(geom, n, rng):
    """n random points well inside ``geom`` (0.2 m from its boundary)."""
    inner = geom.buffer(-0.2)
    if inner.is_empty:
        inner = geom.representative_point().buffer(1e-3)
    x0, y0, x1, y1 = inner.bounds
    from shapely.geometry import Point

    pts = []
    while len(pts) < n:
        x, y = rng.uniform(x0, x1), rng.uniform(y0, y1)
        if inner.contains(Point(x, y)):
            pts.append((x, y))
    return pts


@pytest.fixture(scope="module")
def events(plan_layers):
    """Events planted in one room (60) over 2 per other room, as EPSG:4326 layer and frame.

    The hot room is a room with 2 doors: the hub room of the office (joined
    to every room) has the whole floor as its Gi* neighbourhood, so its z is
    undefined (NaN -> NULL).
    """
    import geopandas as gpd
    from pyproj import Transformer
    from shapely.geometry import Point

    rooms, adjacency = plan_layers["rooms"], plan_layers["adjacency"]
    degree = (adjacency["room_a"].value_counts().add(adjacency["room_b"].value_counts(),
                                                      fill_value=0))
    hot = int(min(degree[degree == 2].index))
    rng = np.random.default_rng(12345)
    xy = []
    for rid, geom in zip(rooms["room_id"], rooms.geometry):
        xy += _sample_in(geom, 60 if int(rid) == hot else 2, rng)
    xy = np.array(xy)
    lon, lat = Transformer.from_crs(CRS, "EPSG:4326", always_xy=True).transform(xy[:, 0], xy[:, 1])
    gdf = gpd.GeoDataFrame({"w": np.ones(len(xy))},
                           geometry=[Point(a, b) for a, b in zip(lon, lat)], crs="EPSG:4326")
    layer = QgsVectorLayer("Point?crs=EPSG:4326&field=w:double", "events", "memory")
    feats = []
    for a, b in zip(lon, lat):
        f = QgsFeature(layer.fields())
        f.setGeometry(QgsGeometry.fromPointXY(QgsPointXY(float(a), float(b))))
        f.setAttributes([1.0])
        feats.append(f)
    assert layer.dataProvider().addFeatures(feats)[0]
    return {"layer": layer, "gdf": gdf, "hot": hot}


def _direct(plan_layers, events, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", stats.StatsWarning)
        return stats.hotspots({"rooms": plan_layers["rooms"], "adjacency": plan_layers["adjacency"]},
                              events["gdf"], **{"permutations": PERMUTATIONS, "seed": SEED, **kw})


def _same(got, want):
    """A QGIS attribute equals a toolkit float (NULL for NaN)."""
    if want != want:
        return got is None or (hasattr(got, "isNull") and got.isNull())
    return got == pytest.approx(want, rel=1e-9, abs=1e-12)


def _params(plan_layers, events, **kw):
    p = {"ROOMS": plan_layers["rooms_path"], "EVENTS": events["layer"],
         "ADJACENCY": plan_layers["adjacency_path"], "PERMUTATIONS": PERMUTATIONS, "SEED": SEED}
    p.update(kw)
    return p


def test_registered(plugin):
    from qgis.core import QgsApplication

    reg = QgsApplication.processingRegistry()
    hot = reg.algorithmById("indoortopo:hotspots")
    auto = reg.algorithmById("indoortopo:autocorrelation")
    assert hot.displayName() == "Room hotspots (Gi*, LISA)"
    assert auto.displayName() == "Global autocorrelation (Moran's I, Geary's C)"
    assert {p.name(): p.type() for p in hot.destinationParameterDefinitions()} == {
        "OUTPUT": "sink", "GRID_OUTPUT": "sink", "REPORT": "fileDestination"}
    assert {p.name(): p.type() for p in auto.destinationParameterDefinitions()} == {"OUTPUT": "sink"}
    names = {p.name() for p in hot.parameterDefinitions()}
    assert {"ROOMS", "EVENTS", "FIELD", "WEIGHTS", "DISTANCE", "K", "ADJACENCY", "PERMUTATIONS",
            "SEED", "FDR", "PER_AREA", "GRID", "P_VALUES", "ALPHA"} <= names
    assert hot.parameterDefinition("PERMUTATIONS").flags() & \
        hot.parameterDefinition("PERMUTATIONS").FlagOptional
    assert hot.parameterDefinition("P_VALUES").defaultValue() == 0  # normal, as ArcGIS


def test_permutation_p_values_with_fdr_in_qgis(plugin, plan_layers, events):
    res = processing.run("indoortopo:hotspots", _params(
        plan_layers, events, PERMUTATIONS=None, P_VALUES=1, FDR=True, OUTPUT="TEMPORARY_OUTPUT",
        REPORT=""))
    direct = _direct(plan_layers, events, permutations=None, p_values="permutation", fdr=True)
    assert direct.parameters["permutations"] >= stats.permutations_needed(9, 0.01)
    got = {f["room_id"]: (f["gi_p"], f["gi_bin"]) for f in res["OUTPUT"].getFeatures()}
    for rid, p, b in zip(direct.layer["room_id"], direct.layer["gi_p"], direct.layer["gi_bin"]):
        assert _same(got[rid][0], p) and got[rid][1] == b
    assert res["MORAN_P"] == pytest.approx(min(1.0, 2 * direct.global_stats.moran_p_sim))
    msg = _run_error("indoortopo:hotspots", _params(
        plan_layers, events, PERMUTATIONS=99, P_VALUES=1, FDR=True, OUTPUT="TEMPORARY_OUTPUT",
        REPORT=""))
    assert f"use at least {stats.permutations_needed(9, 0.05)} permutations" in msg


def test_hotspots_match_toolkit(plugin, plan_layers, events, tmp_path):
    html = tmp_path / "report.html"
    fb = QgsProcessingFeedback()
    res = processing.run("indoortopo:hotspots", _params(
        plan_layers, events, OUTPUT="TEMPORARY_OUTPUT", REPORT=str(html)), feedback=fb)
    direct = _direct(plan_layers, events)
    out = res["OUTPUT"]
    assert out.crs().authid() == CRS
    assert out.featureCount() == len(plan_layers["rooms"])
    got = {f["room_id"]: f for f in out.getFeatures()}
    want = direct.layer.set_index("room_id")
    for rid, row in want.iterrows():
        f = got[rid]
        assert f["n_events"] == row["n_events"]
        assert _same(f["gi_z"], row["gi_z"]) and _same(f["gi_p"], row["gi_p"])
        assert _same(f["lisa_i"], row["lisa_i"]) and _same(f["lisa_p"], row["lisa_p"])
        assert f["gi_bin"] == row["gi_bin"]
        assert f["lisa_cl"] == row["lisa_cl"]
    # every event was found in its room after the 4326 -> 25832 transformation
    assert sum(f["n_events"] for f in got.values()) == len(events["gdf"])
    assert got[events["hot"]]["n_events"] == 60
    z = direct.layer.set_index("room_id")["gi_z"]
    assert z.idxmax() == events["hot"]  # (9 rooms are too few for it to be significant)
    assert res["MORAN_I"] == pytest.approx(direct.global_stats.moran_i, rel=1e-12)
    assert res["GEARY_C"] == pytest.approx(direct.global_stats.geary_c, rel=1e-12)
    assert res["N_ROOMS"] == direct.global_stats.n
    assert res["HOT_SPOTS"] == ", ".join(map(str, direct.gi.hot()))
    assert res["REPORT"] == str(html) and html.is_file()
    text = html.read_text(encoding="utf-8")
    assert "<img" in text and "Getis-Ord" in text


def test_min_neighbours_parameter(plugin, plan_layers, events):
    """MIN_NEIGHBOURS (default 2, as the toolkit) reaches the toolkit; 1 is plain doors."""
    from qgis.core import QgsApplication

    for alg_id in ("indoortopo:hotspots", "indoortopo:autocorrelation"):
        d = QgsApplication.processingRegistry().algorithmById(alg_id).parameterDefinition(
            "MIN_NEIGHBOURS")
        assert d.defaultValue() == stats.DEFAULT_MIN_NEIGHBOURS == 2
        assert len(d.description()) + len(" [optional]") <= 54
    dead_ends = [int(r) for r in plan_layers["rooms"]["room_id"]
                 if (plan_layers["adjacency"][["room_a", "room_b"]] == r).to_numpy().sum() == 1]
    assert dead_ends  # the office has rooms with one door, whose neighbourhoods differ
    zs = {}
    for k in (1, 3):
        res = processing.run("indoortopo:hotspots", _params(
            plan_layers, events, MIN_NEIGHBOURS=k, OUTPUT="TEMPORARY_OUTPUT", REPORT=""))
        direct = _direct(plan_layers, events, min_neighbours=k)
        assert direct.parameters["min_neighbours"] == k
        got = {f["room_id"]: f for f in res["OUTPUT"].getFeatures()}
        for rid, row in direct.layer.set_index("room_id").iterrows():
            assert _same(got[rid]["gi_z"], row["gi_z"]) and got[rid]["gi_bin"] == row["gi_bin"]
        zs[k] = {rid: got[rid]["gi_z"] for rid in dead_ends}
        auto = processing.run("indoortopo:autocorrelation", {
            "ROOMS": plan_layers["rooms_path"], "EVENTS": events["layer"],
            "ADJACENCY": plan_layers["adjacency_path"], "PERMUTATIONS": PERMUTATIONS,
            "SEED": SEED, "MIN_NEIGHBOURS": k, "OUTPUT": "TEMPORARY_OUTPUT"})
        assert auto["MORAN_I"] == pytest.approx(direct.global_stats.moran_i, rel=1e-12)
    assert zs[1] != zs[3]


def test_hotspots_style_applied_on_load(plugin, plan_layers, events):
    from indoortopo_qgis.algorithms.hotspots import HotspotsAlgorithm
    from indoortopo_qgis.styles import GI_BINS

    project = QgsProject()
    context = QgsProcessingContext()
    context.setProject(project)
    fb = QgsProcessingFeedback()
    alg = HotspotsAlgorithm()
    alg.initAlgorithm()
    params = _params(plan_layers, events, PERMUTATIONS=49, REPORT="",
                     OUTPUT=QgsProcessingOutputLayerDefinition("TEMPORARY_OUTPUT", project))
    res, ok = alg.run(params, context, fb)
    assert ok
    details = context.layersToLoadOnCompletion()
    assert list(details) == [res["OUTPUT"]]
    layer = context.getMapLayer(res["OUTPUT"])
    details[res["OUTPUT"]].postProcessor().postProcessLayer(layer, context, fb)
    renderer = layer.renderer()
    assert isinstance(renderer, QgsCategorizedSymbolRenderer)
    assert renderer.classAttribute() == "gi_bin"
    cats = {c.value(): c.symbol().color().name() for c in renderer.categories()}
    assert cats == {b: colour for b, colour, _ in GI_BINS}
    assert cats[-3] == "#2166ac" and cats[3] == "#b2182b"
    assert "REPORT" not in res


def test_hotspots_knn_per_area_fdr_grid(plugin, plan_layers, events):
    res = processing.run("indoortopo:hotspots", _params(
        plan_layers, events, WEIGHTS=2, K=3, PER_AREA=True, FDR=True, GRID=1.0,
        OUTPUT="TEMPORARY_OUTPUT", GRID_OUTPUT="TEMPORARY_OUTPUT", REPORT=""))
    direct = _direct(plan_layers, events, weights="knn:3", per_area=True, fdr=True, grid=1.0)
    got = {f["room_id"]: (f["value"], f["gi_z"], f["gi_bin"]) for f in res["OUTPUT"].getFeatures()}
    for rid, v, z, b in zip(direct.layer["room_id"], direct.layer["value"], direct.layer["gi_z"],
                            direct.layer["gi_bin"]):
        assert got[rid][0] == pytest.approx(v, rel=1e-9)
        assert _same(got[rid][1], z)
        assert got[rid][2] == b
    assert res["GRID_OUTPUT"].featureCount() == len(direct.grid.layer)


def test_autocorrelation_matches_toolkit(plugin, plan_layers, events):
    res = processing.run("indoortopo:autocorrelation", _params(
        plan_layers, events, OUTPUT="TEMPORARY_OUTPUT"))
    layers = {"rooms": plan_layers["rooms"], "adjacency": plan_layers["adjacency"]}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", stats.StatsWarning)
        values = stats.room_values(layers, events["gdf"])
    g = stats.global_autocorrelation(values, stats.room_weights(layers),
                                     permutations=PERMUTATIONS, seed=SEED)
    for key, attr in (("MORAN_I", "moran_i"), ("MORAN_Z", "moran_z"), ("MORAN_P", "moran_p"),
                      ("GEARY_C", "geary_c"), ("GEARY_Z", "geary_z"), ("GEARY_P", "geary_p")):
        assert res[key] == pytest.approx(getattr(g, attr), rel=1e-12), key
    assert res["N_ROOMS"] == g.n
    rows = {f["statistic"]: f for f in res["OUTPUT"].getFeatures()}
    assert set(rows) == {"Moran's I", "Geary's C"}
    assert rows["Moran's I"]["value"] == pytest.approx(g.moran_i, rel=1e-12)
    assert rows["Geary's C"]["p_sim"] == pytest.approx(g.geary_p_sim, rel=1e-12)
    assert "Moran's I" in res["INTERPRETATION"]


def test_autocorrelation_of_a_room_field_with_walls(plugin, plan_layers):
    res = processing.run("indoortopo:autocorrelation", {
        "ROOMS": plan_layers["rooms_path"], "FIELD": "area", "WEIGHTS": 1, "DISTANCE": 0.3,
        "PERMUTATIONS": 0, "OUTPUT": "TEMPORARY_OUTPUT"})
    rooms = plan_layers["rooms"]
    g = stats.global_autocorrelation(stats.room_values(rooms, field="area"),
                                     stats.room_weights(rooms, method="walls", distance=0.3),
                                     permutations=0)
    assert res["MORAN_I"] == pytest.approx(g.moran_i, rel=1e-12)
    assert res["GEARY_Z"] == pytest.approx(g.geary_z, rel=1e-12)


def test_adjacency_found_beside_rooms_in_one_geopackage(plugin, plan_layers, events):
    from indoortopo import io as tio

    path = plan_layers["dir"] / "both.gpkg"
    tio.write_layers(path, {"rooms": plan_layers["rooms"], "adjacency": plan_layers["adjacency"]})

    class Infos(QgsProcessingFeedback):
        infos = []

        def pushInfo(self, info):  # noqa: N802
            self.infos.append(info)
            super().pushInfo(info)

    fb = Infos()
    res = processing.run("indoortopo:autocorrelation", {
        "ROOMS": f"{path}|layername=rooms", "EVENTS": events["layer"],
        "PERMUTATIONS": PERMUTATIONS, "SEED": SEED, "OUTPUT": "TEMPORARY_OUTPUT"}, feedback=fb)
    direct = _direct(plan_layers, events)
    assert res["MORAN_I"] == pytest.approx(direct.global_stats.moran_i, rel=1e-12)
    assert any("'adjacency' layer beside the rooms" in i for i in fb.infos)


def test_line_layer_as_rooms_is_refused(plugin, plan_layers, events):
    msg = _run_error("indoortopo:hotspots", _params(
        plan_layers, events, ROOMS=plan_layers["adjacency_path"], OUTPUT="TEMPORARY_OUTPUT",
        REPORT=""))
    assert "ROOMS must be a polygon layer" in msg and "line" in msg.lower()


@pytest.mark.parametrize("alg", ["indoortopo:hotspots", "indoortopo:autocorrelation"])
def test_missing_field_is_refused(plugin, plan_layers, alg):
    msg = _run_error(alg, {"ROOMS": plan_layers["rooms_path"], "FIELD": "visitors",
                           "ADJACENCY": plan_layers["adjacency_path"], "OUTPUT": "TEMPORARY_OUTPUT"})
    assert "no field 'visitors'" in msg and "room_id" in msg


def test_doors_weights_without_adjacency_explain_how_to_make_it(plugin, plan_layers, events):
    msg = _run_error("indoortopo:hotspots", _params(
        plan_layers, events, ADJACENCY=None, OUTPUT="TEMPORARY_OUTPUT", REPORT=""))
    assert "ADJACENCY" in msg and "Rooms and doors" in msg and "knn" in msg


def test_events_and_field_together_are_refused(plugin, plan_layers, events):
    msg = _run_error("indoortopo:autocorrelation", _params(
        plan_layers, events, FIELD="area", OUTPUT="TEMPORARY_OUTPUT"))
    assert "exactly one of EVENTS" in msg


def test_vector_layer_to_gdf_reprojects_and_keeps_attributes(plugin, events):
    from qgis.core import QgsCoordinateReferenceSystem, QgsCoordinateTransformContext

    from indoortopo_qgis import adapter

    layer = events["layer"]
    same = adapter.vector_layer_to_gdf(layer)
    assert same.crs.to_epsg() == 4326 and list(same.columns) == ["w", "geometry"]
    assert same["w"].dtype == np.float64 and len(same) == layer.featureCount()
    moved = adapter.vector_layer_to_gdf(layer, crs=QgsCoordinateReferenceSystem(CRS),
                                        transform_context=QgsCoordinateTransformContext())
    assert moved.crs.to_epsg() == 25832
    want = events["gdf"].to_crs(CRS)
    np.testing.assert_allclose(moved.geometry.x, want.geometry.x, atol=1e-6)
    np.testing.assert_allclose(moved.geometry.y, want.geometry.y, atol=1e-6)
