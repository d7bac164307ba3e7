"""Room-level Wi-Fi positioning: fingerprints, labels, grouped CV, models, simulator, CLI."""

import math
import warnings

import geopandas as gpd
import numpy as np
import pandas as pd
import pytest
from affine import Affine
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, box

from indoortopo import cli, io, synthetic
from indoortopo.topology import vector
from indoortopo.errors import ArgumentError, FormatError, InputFileError, OutputPathError
from indoortopo.topology.jobs import rooms_job
from indoortopo import positioning as P
from indoortopo.positioning.report import report_html, write_report
from indoortopo.positioning.simulate import count_walls, place_access_points, simulate_survey

CRS = "EPSG:25832"
T = Affine(0.05, 0, 413000, 0, -0.05, 5318000)


# ---------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def office():
    """A 30 x 40 m synthetic office floor (31 rooms) in EPSG:25832, its rooms and room layer."""
    sp = synthetic.office_floor((600, 800), seed=3)
    plan = io.floorplan_from_array(sp.free, transform=T, crs=CRS)
    result = rooms_job(plan)
    layer = P.rooms_layer(result.layers["rooms"], result.layers["adjacency"])
    return plan, result, layer


def _survey(office, wall_db, seed=1):
    plan, result, _ = office
    return simulate_survey(plan, rooms=result, wall_db=wall_db, rooms_per_ap=1, shadowing_db=3.0,
                           seed=seed)


@pytest.fixture(scope="module")
def strong(office):
    return _survey(office, 15.0)


@pytest.fixture(scope="module")
def strong_result(office, strong):
    return P.train_room_classifier(strong.fingerprints, office[2])


def _boxes():
    rooms = gpd.GeoDataFrame({"room_id": [1, 2]}, geometry=[box(0, 0, 4, 4), box(4, 0, 8, 4)])
    return P.rooms_layer(rooms, adjacency=[(2, 1)])


def _table():
    return pd.DataFrame({"x": [1, 2, 3, 5, 6, 7, 9], "y": [1, 2, 3, 1, 2, 3, 1],
                         "track": [1, 2, 3, 1, 2, 3, 3],
                         "ap_1": [-40, -42, -45, -80, -82, 100, -90],
                         "ap_2": [-85, 100, -80, -41, -44, -46, -50]})


# ---------------------------------------------------------------- walls and simulator


def test_count_walls_hand_made():
    free = np.ones((5, 9), bool)
    free[:, 3] = False
    free[:, 5:7] = False
    walls = count_walls(free, (2.5, 0.5), [[2.5, 8.5], [2.5, 2.5], [0.5, 4.5], [4.5, 8.5]])
    assert walls.tolist() == [2, 0, 1, 2]
    # a line starting inside a wall does not count that wall; leaving the raster counts as a wall
    assert count_walls(free, (2.5, 3.5), [[2.5, 4.5]]).tolist() == [0]
    assert count_walls(free, (2.5, 0.5), [[2.5, 12.0]]).tolist() == [3]


@settings(max_examples=40, deadline=None)
@given(r0=st.floats(0, 19.99), c0=st.floats(0, 9.99), r1=st.floats(0, 19.99), c1=st.floats(11, 20.99),
       thick=st.integers(1, 3))
def test_count_walls_one_wall_between_sides(r0, c0, r1, c1, thick):
    free = np.ones((20, 21), bool)
    free[:, 10:10 + thick] = False
    c1 = max(c1, 10 + thick + 0.01)
    assert count_walls(free, (r0, c0), [[r1, c1]]).tolist() == [1]
    assert count_walls(np.ones((20, 21), bool), (r0, c0), [[r1, c1]]).tolist() == [0]


def test_simulated_rssi_follows_the_path_loss_model():
    plan = synthetic.two_rooms_and_door()
    fplan = io.floorplan_from_array(plan.free, pixel_size=0.1)
    ap_rc = np.array([5.5, 10.5])  # in the left room; the wall between the rooms is at col 32-33
    ap = vector.pixel_to_map(fplan.transform, ap_rc[None])
    s = simulate_survey(fplan, access_points=ap, wall_db=7.0, shadowing_db=0.0, threshold=-200.0,
                        tx_power=-30.0, path_loss_exponent=2.0, n_tracks=3, seed=4)
    t = fplan.transform
    rc = np.column_stack([(s.fingerprints.xy[:, 1] - t.f) / t.e, (s.fingerprints.xy[:, 0] - t.c) / t.a])
    d = np.maximum(0.1 * np.hypot(*(rc - ap_rc).T), 1.0)
    expected = np.round(-30.0 - 20.0 * np.log10(d) - 7.0 * count_walls(plan.free, ap_rc, rc))
    np.testing.assert_array_equal(s.fingerprints.rssi[:, 0], expected)
    assert s.walls.max() >= 1 and s.walls.min() == 0


def test_simulator_is_deterministic_and_tracks_stay_in_rooms(office, strong):
    again = _survey(office, 15.0)
    np.testing.assert_array_equal(strong.fingerprints.rssi, again.fingerprints.rssi)
    np.testing.assert_array_equal(strong.fingerprints.xy, again.fingerprints.xy)
    other = _survey(office, 15.0, seed=2)
    assert not np.array_equal(other.fingerprints.xy, strong.fingerprints.xy)
    fp = strong.fingerprints
    assert len(strong.access_points) == office[1].rooms.count  # one per room
    assert np.isnan(fp.rssi).any() and not np.isnan(fp.rssi).all()
    assert np.nanmax(fp.rssi) <= -35 + 3 * 5 and np.nanmin(fp.rssi) >= -100
    # points lie in the room the simulator says (spatial join with the room layer)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        lab = P.label_fingerprints(fp, office[2])
    np.testing.assert_array_equal(lab.room, fp.attributes["sim_room"].to_numpy())
    # consecutive points of a track are one step (1 m) apart within a room visit
    seq = fp.attributes["seq"].to_numpy()
    same = (np.diff(fp.track) == 0) & (np.diff(fp.attributes["sim_room"].to_numpy()) == 0)
    steps = np.hypot(*np.diff(fp.xy, axis=0).T)[same]
    assert np.all(steps <= 1.0 + 1e-9) and np.median(steps) == pytest.approx(1.0)
    assert seq[0] == 0 and len(np.unique(fp.track)) == 62


def test_place_access_points_spreads_over_rooms(office):
    rooms = office[1].rooms
    chosen = place_access_points(rooms, rooms_per_ap=4, seed=0)
    assert len(chosen) == math.ceil(rooms.count / 4) and len(set(chosen.tolist())) == len(chosen)
    with pytest.raises(ArgumentError, match="number of access points"):
        place_access_points(rooms, n=rooms.count + 1)


@pytest.mark.parametrize("kwargs, match", [
    ({"wall_db": -1.0}, "wall_db must be between"),
    ({"seed": -1}, "seed must be an integer"),
    ({"step": 0.0}, "step must be a positive"),
    ({"access_points": [[0.0, 0.0]]}, "outside the plan"),
    ({"missing": -60}, "could be a real reading"),
    ({"n_tracks": 0}, "n_tracks must be an integer"),
])
def test_simulator_rejects_bad_arguments(office, kwargs, match):
    plan, result, _ = office
    with pytest.raises(ArgumentError, match=match):
        simulate_survey(plan, rooms=result, **kwargs)


# ---------------------------------------------------------------- accuracy (the issue's criteria)


def test_strong_walls_give_90_percent_and_zero_walls_clearly_less(office, strong_result):
    s = strong_result.scores
    assert s.accuracy >= 0.90
    assert s.balanced_accuracy >= 0.85
    assert s.door_adjacent is not None and s.door_adjacent >= 0.8  # errors land next door
    flat = P.train_room_classifier(_survey(office, 0.0).fingerprints, office[2], baselines=False)
    assert flat.scores.accuracy <= s.accuracy - 0.10
    assert set(strong_result.baselines) == {"grid", "nearest"}
    grid = strong_result.baselines["grid"]
    assert 0 < grid.accuracy < s.accuracy and grid.room_accuracy < s.accuracy
    assert 0 < strong_result.baselines["nearest"].position_error < 3.0


def test_grouped_cv_never_splits_a_track(strong, strong_result):
    tracks = np.asarray(strong_result.labelled.fingerprints.track)
    folds = strong_result.folds
    for t in np.unique(tracks):
        assert len(np.unique(folds[tracks == t])) == 1
    assert sorted(np.unique(folds).tolist()) == [0, 1, 2, 3, 4]
    groups = P.cv_groups(strong.fingerprints, "cluster", n_clusters=25)
    folds = P.grouped_folds(groups, 5)
    assert all(len(np.unique(folds[groups == g])) == 1 for g in np.unique(groups))
    assert len(np.unique(groups)) == 25


def test_grouped_folds_need_enough_groups():
    with pytest.raises(ArgumentError, match="needs at least 5 groups"):
        P.grouped_folds([1, 1, 2, 2, 3, 3], 5)
    with pytest.raises(ArgumentError, match="n_splits must be an integer >= 2"):
        P.grouped_folds([1, 2, 3], 1)


def test_room_scores_hand_computed():
    s = P.room_scores([1, 1, 1, 2, 2, 3], [1, 1, 2, 2, 3, 1], adjacency=[(2, 1)])
    assert s.accuracy == 0.5 and s.n_errors == 3
    assert s.balanced_accuracy == pytest.approx((2 / 3 + 1 / 2 + 0) / 3)
    assert s.door_adjacent == pytest.approx(1 / 3)
    pr = s.per_room.set_index("room_id")
    assert pr.loc[1, "precision"] == pytest.approx(2 / 3) and pr.loc[2, "recall"] == 0.5
    assert P.room_scores([1, 2], [1, 2]).door_adjacent is None
    assert P.room_scores([1, 2], [2, 1]).door_adjacent is None  # no adjacency given


# ---------------------------------------------------------------- reading and labelling


def test_wide_and_long_tables_agree(tmp_path):
    wide = _table()
    wide.to_csv(tmp_path / "wide.csv", index=False)
    rows = [(i, ap, v) for i, r in wide.iterrows() for ap, v in (("ap_1", r.ap_1), ("ap_2", r.ap_2))
            if v != 100]
    long = pd.DataFrame(rows, columns=["point", "ap", "rssi"])
    long = long.merge(wide[["x", "y", "track"]], left_on="point", right_index=True)
    long.to_csv(tmp_path / "long.csv", index=False)
    a = P.read_fingerprints(tmp_path / "wide.csv")
    b = P.read_fingerprints(tmp_path / "long.csv")
    assert a.access_points == b.access_points == ("ap_1", "ap_2")
    np.testing.assert_array_equal(a.rssi, b.rssi)
    np.testing.assert_array_equal(a.xy, b.xy)
    assert np.isnan(a.rssi[5, 0]) and np.isnan(a.rssi[1, 1]) and a.rssi[0, 0] == -40
    assert b.ids.tolist() == list(range(7))


def test_sentinels_prefix_and_floor():
    t = _table().rename(columns={"ap_1": "WAP001", "ap_2": "WAP002"})
    t["WAP002"] = t["WAP002"].replace(100, -110)
    fp = P.fingerprints_from_frame(t, missing=[100, -110])
    assert fp.access_points == ("WAP001", "WAP002") and np.isnan(fp.rssi[1, 1])
    t["floor"] = [0, 0, 0, 1, 1, 1, 1]
    fp1 = P.fingerprints_from_frame(t, floor=1, missing=[100, -110])
    assert len(fp1) == 4 and fp1.xy[0].tolist() == [5.0, 1.0]
    with pytest.raises(ArgumentError, match="span the floors 0, 1"):
        P.label_fingerprints(P.fingerprints_from_frame(t, missing=[100, -110]), _boxes())
    with pytest.raises(ArgumentError, match="no fingerprint is on floor"):
        P.fingerprints_from_frame(t, floor=7)


@pytest.mark.parametrize("change, kwargs, error, match", [
    (lambda t: t.assign(ap_1=t.ap_1.replace(100, 55)), {}, FormatError, "give missing=55"),
    (lambda t: t.assign(ap_1=t.ap_1.astype(object).where(t.index != 2, "strong")), {}, FormatError,
     "non-numeric value 'strong'"),
    (lambda t: t.rename(columns={"ap_1": "s1", "ap_2": "s2"}), {}, FormatError, "ap_prefix"),
    (lambda t: t, {"ap_prefix": "bssid"}, FormatError, "no field of the .* starts with 'bssid'"),
    (lambda t: t.iloc[:0], {}, FormatError, "have no rows"),
    (lambda t: t, {"format": "tall"}, ArgumentError, "format must be one of"),
    (lambda t: t, {"missing": "x"}, ArgumentError, "missing must be a number"),
])
def test_bad_fingerprint_tables(change, kwargs, error, match):
    with pytest.raises(error, match=match):
        P.fingerprints_from_frame(change(_table()), **kwargs)


def test_outside_points_are_reported_not_dropped_silently():
    fp = P.fingerprints_from_frame(_table())
    with pytest.warns(P.OutsideRoomsWarning, match=r"1 of 7 fingerprints lie outside every room \(ids 6\)"):
        lab = P.label_fingerprints(fp, _boxes())
    assert lab.room.tolist() == [1, 1, 1, 2, 2, 2] and lab.outside.ids.tolist() == [6]
    far = P.fingerprints_from_frame(_table().assign(x=lambda t: t.x + 1000))
    with pytest.raises(FormatError, match="none of the 7 fingerprints lies in a room"):
        P.label_fingerprints(far, _boxes())
    with pytest.raises(FormatError, match="have no positions"):
        P.label_fingerprints(P.fingerprints_from_frame(_table().drop(columns=["x", "y"])), _boxes())


def test_read_rooms_from_rooms_output(office, tmp_path):
    plan, result, layer = office
    io.write_layers(tmp_path / "rooms.gpkg", result.layers)
    rl = P.read_rooms(tmp_path / "rooms.gpkg")
    assert rl.room_ids.tolist() == list(range(1, result.rooms.count + 1))
    assert len(rl.adjacency) == len({tuple(sorted(p)) for p in result.rooms.adjacency[:, :2].tolist()})
    assert len(rl.checksum) == 64 and rl.rooms.crs.to_epsg() == 25832
    io.write_layers(tmp_path / "shp", result.layers)
    assert P.read_rooms(tmp_path / "shp").adjacency.tolist() == rl.adjacency.tolist()
    with pytest.raises(InputFileError, match="does not exist"):
        P.read_rooms(tmp_path / "nope.gpkg")
    with pytest.raises(FormatError, match="no field 'room'"):
        P.read_rooms(tmp_path / "rooms.gpkg", id_field="room")


def test_reading_files_bad_input(tmp_path):
    t = _table().assign(pid=range(1, 8))
    points = gpd.GeoDataFrame(t, geometry=[Point(x, y) for x, y in zip(t.x, t.y)], crs=CRS)
    gpkg = io.write_layers(tmp_path / "survey.gpkg", {"walk_a": points, "walk_b": points})[0]
    assert len(P.read_fingerprints(gpkg, layer="walk_b")) == 7
    with pytest.raises(ArgumentError, match=r"has the layers walk_a, walk_b; choose the fingerprint "
                                            r"layer \(layer=\.\.\. / --fp-layer\)"):
        P.read_fingerprints(gpkg)
    with pytest.raises(InputFileError, match=r"fingerprint file .*nope.csv does not exist"):
        P.read_fingerprints(tmp_path / "nope.csv")
    (tmp_path / "bad.gpkg").write_bytes(b"not a GeoPackage")
    with pytest.raises(FormatError, match=r"cannot read fingerprint layer .*bad.gpkg: "):
        P.read_fingerprints(tmp_path / "bad.gpkg")
    with pytest.raises(FormatError, match=r"cannot read room layer .*bad.gpkg: "):
        P.read_rooms(tmp_path / "bad.gpkg")
    (tmp_path / "empty.csv").write_bytes(b"")
    with pytest.raises(FormatError, match=r"cannot read fingerprint table .*empty.csv as CSV"):
        P.read_fingerprints(tmp_path / "empty.csv")
    # a point layer is read as it is and refused as rooms
    with pytest.raises(FormatError, match="must hold polygons, got Point"):
        P.read_rooms(gpkg, layer="walk_a", id_field="pid")


# ---------------------------------------------------------------- models and prediction


def test_model_round_trip_records_provenance(strong, strong_result, tmp_path):
    m = strong_result.model
    path = m.save(tmp_path / "model.joblib")
    loaded = P.load_model(path)
    assert loaded.access_points == strong.fingerprints.access_points
    assert loaded.rooms["checksum"] == strong_result.labelled.rooms.checksum
    assert loaded.rooms["room_ids"] == list(range(1, 32))
    assert {"indoortopo", "scikit-learn", "numpy", "python"} <= set(loaded.versions)
    assert loaded.scores["accuracy"] == strong_result.scores.accuracy
    a, b = m.predict(strong.fingerprints), loaded.predict(strong.fingerprints)
    np.testing.assert_array_equal(a.room, b.room)
    np.testing.assert_allclose(a.probability, b.probability)
    assert np.all(a.probability >= a.runner_up_probability) and np.all(a.room != a.runner_up)
    with pytest.raises(OutputPathError, match="must end in .joblib"):
        m.save(tmp_path / "model.pkl")
    (tmp_path / "junk.joblib").write_bytes(b"not a model")
    with pytest.raises(FormatError, match="cannot read .* as a model file"):
        P.load_model(tmp_path / "junk.joblib")


#: Classes of indoortopo a saved model pickles, by the path pickle stores: models saved by earlier
#: versions name them so, so these paths must keep resolving (move a class: keep its old path).
PICKLED_PATHS = {("indoortopo.positioning._features", "RSSIFeatures")}


def test_saved_model_pickles_only_stable_class_paths(strong_result, tmp_path):
    import importlib
    import pickle

    import joblib

    payload = joblib.load(strong_result.model.save(tmp_path / "model.joblib"))
    found = set()

    class Recorder(pickle.Unpickler):
        def find_class(self, module, name):
            if module.split(".")[0] == "indoortopo":
                found.add((module, name))
            return super().find_class(module, name)

    Recorder(__import__("io").BytesIO(pickle.dumps(payload))).load()
    assert found == PICKLED_PATHS
    for module, name in PICKLED_PATHS:
        assert isinstance(getattr(importlib.import_module(module), name), type)


def test_importing_positioning_does_not_load_scikit_learn():
    import subprocess
    import sys
    code = ("import sys, indoortopo.positioning as P; print(P.CV_GROUPS, 'sklearn' in sys.modules); "
            "P.train_room_classifier; print('sklearn' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["('track',", "'cluster',", "'none')", "False", "True"]


def test_different_access_point_set_is_refused(strong, strong_result):
    m, fp = strong_result.model, strong.fingerprints
    frame = fp.frame()
    with pytest.raises(P.AccessPointMismatchError, match=r"1 of the model's access points are missing \(ap_003\)"):
        m.predict(P.fingerprints_from_frame(frame.drop(columns=["ap_003"])))
    with pytest.raises(P.AccessPointMismatchError, match=r"1 are unknown to the model \(ap_999\)"):
        m.predict(P.fingerprints_from_frame(frame.rename(columns={"ap_003": "ap_999"})))
    # the same access points in another field order are aligned, not refused
    cols = [c for c in frame.columns if not c.startswith("ap_")] + sorted(
        [c for c in frame.columns if c.startswith("ap_")], reverse=True)
    shuffled = P.fingerprints_from_frame(frame[cols])
    np.testing.assert_array_equal(m.predict(shuffled).room, m.predict(fp).room)


def test_prediction_layers_and_counts(strong, strong_result):
    m = strong_result.model
    fp = P.fingerprints_from_frame(strong.fingerprints.frame().drop(columns="geometry"))
    pred = m.predict(fp.subset(np.arange(100)))
    layer = pred.layer
    assert set(layer.located) == {"room"} and layer.crs.to_epsg() == 25832
    # placed inside their predicted room
    rooms = m.rooms_frame.set_index("room_id")
    assert all(rooms.geometry[r].contains(g) for r, g in zip(layer.room_id, layer.geometry))
    counts = pred.counts
    assert counts["count"].sum() == 100 and len(counts) == 31
    assert counts["share"].sum() == pytest.approx(1.0)
    cl = pred.counts_layer
    assert len(cl) == 31 and {"room_id", "count", "mean_prob"} <= set(cl.columns)
    assert pred.layer.columns.str.len().max() <= 10  # fits a shapefile


def test_training_rejects_bad_options(strong):
    fp, rooms = strong.fingerprints, _boxes()
    with pytest.raises(ArgumentError, match="classifier must be one of"):
        P.train_room_classifier(fp, rooms, classifier="deep")
    with pytest.raises(ArgumentError, match="scaling must be one of"):
        P.train_room_classifier(fp, rooms, scaling="log")
    with pytest.raises(ArgumentError, match="not_heard must be a dBm value"):
        P.train_room_classifier(fp, rooms, not_heard=10)
    with pytest.raises(ArgumentError, match="needs a track field"):
        P.train_room_classifier(P.fingerprints_from_frame(_table().iloc[:6].drop(columns="track")), _boxes(),
                                cv="track")
    with pytest.warns(P.OutsideRoomsWarning):
        lab = P.label_fingerprints(P.fingerprints_from_frame(_table()), _boxes())
    with pytest.raises(ArgumentError, match="needs at least 5 groups"):
        P.train_room_classifier(lab)


def test_random_forest_and_cluster_cv(office, strong):
    fp = strong.fingerprints.subset(strong.fingerprints.track <= 31)
    r = P.train_room_classifier(fp, office[2], classifier="rf", options={"n_estimators": 30},
                                cv="cluster", baselines=False, seed=2)
    assert r.model.classifier == "rf" and r.scores.accuracy > 0.75
    assert r.parameters["cv"] == "cluster" and len(np.unique(r.groups)) == len(fp) // 10
    # clusters as big as rooms hold whole rooms out of training: much lower accuracy
    big = P.train_room_classifier(fp, office[2], cv="cluster", n_clusters=15, baselines=False)
    assert big.scores.accuracy < r.scores.accuracy - 0.2


def test_report_has_figures_and_baselines(strong_result, tmp_path):
    text = report_html(strong_result)
    assert text.count("data:image/png;base64,") == 3
    assert "Baselines" in text and "grid" in text and "nearest" in text
    assert "errors in a room adjacent through a door" in text
    out = write_report(strong_result, tmp_path / "r.html")
    assert out.read_text(encoding="utf-8") == text
    with pytest.raises(OutputPathError, match="must end in .html"):
        write_report(strong_result, tmp_path / "r.txt")


# ---------------------------------------------------------------- command line


def test_cli_simulate_train_predict(tmp_path, capsys):
    plan = synthetic.office_floor((300, 400), seed=5)
    tif = tmp_path / "floor.tif"
    io.write_raster(tif, plan.free.astype(np.uint8) * 255, transform=T, crs=CRS)
    run = lambda *a: cli.main([str(x) for x in a])  # noqa: E731
    assert run("positioning", "simulate", tif, "-o", tmp_path / "fp.gpkg", "--access-points", "6",
               "--seed", "3", "--rooms-output", tmp_path / "rooms.gpkg", "-q") == 0
    fp = gpd.read_file(tmp_path / "fp.gpkg", layer="fingerprints")
    assert {"fp_id", "track", "seq", "sim_room", "ap_001", "ap_006"} <= set(fp.columns)
    assert len(gpd.read_file(tmp_path / "fp.gpkg", layer="access_points")) == 6
    assert run("positioning", "train", tmp_path / "rooms.gpkg", tmp_path / "fp.gpkg", "-o",
               tmp_path / "m.joblib", "--classifier", "knn", "--report", tmp_path / "r.html",
               "--validation", tmp_path / "val.gpkg", "-q") == 0
    assert (tmp_path / "r.html").stat().st_size > 10000
    val = gpd.read_file(tmp_path / "val.gpkg", layer="validation")
    assert len(val) == len(fp) and set(val.correct) <= {0, 1}
    # predict from a CSV without positions
    fp.drop(columns="geometry").drop(columns=["ap_006"]).to_csv(tmp_path / "few.csv", index=False)
    pd.DataFrame(fp.drop(columns="geometry")).to_csv(tmp_path / "phones.csv", index=False)
    assert run("positioning", "predict", tmp_path / "m.joblib", tmp_path / "phones.csv", "-o",
               tmp_path / "pred.gpkg", "--counts", tmp_path / "counts.csv", "-q") == 0
    pred = gpd.read_file(tmp_path / "pred.gpkg", layer="predictions")
    counts = gpd.read_file(tmp_path / "pred.gpkg", layer="room_counts")
    assert len(pred) == len(fp) and counts["count"].sum() == len(fp)
    assert pd.read_csv(tmp_path / "counts.csv")["count"].sum() == len(fp)
    capsys.readouterr()
    assert run("positioning", "predict", tmp_path / "m.joblib", tmp_path / "few.csv", "-o",
               tmp_path / "p2.gpkg", "-q") == 2
    err = capsys.readouterr().err
    assert "do not have the access points the model was trained on" in err
    assert "missing (ap_006)" in err
    assert not (tmp_path / "p2.gpkg").exists()
    assert run("positioning", "train", tmp_path / "rooms.gpkg", tmp_path / "fp.gpkg", "-o",
               tmp_path / "m.pkl", "-q") == 2
    assert f"model output {tmp_path / 'm.pkl'} must end in .joblib" in capsys.readouterr().err
    assert not (tmp_path / "m.pkl").exists()


def test_cli_error_messages(tmp_path, capsys):
    assert cli.main(["positioning", "predict", str(tmp_path / "none.joblib"), str(tmp_path / "x.csv"),
                     "-o", str(tmp_path / "p.gpkg"), "-q"]) == 2
    assert "model file" in capsys.readouterr().err
