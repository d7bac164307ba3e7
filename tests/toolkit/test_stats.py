"""indoortopo.stats: weights, values, Gi*, LISA, global autocorrelation, CLI, bad input."""

import json
import math
import warnings

import geopandas as gpd
import numpy as np
import pandas as pd
import pytest
from affine import Affine
from shapely.geometry import Point, box

from indoortopo import cli, io, stats
from indoortopo.stats import _pysal, autocorrelation
from indoortopo.errors import ArgumentError, FormatError, InputFileError
from indoortopo.topology.jobs import rooms_job

esda = _pysal.esda  # esda as the toolkit imports it (quietly)
CRS = "EPSG:25832"
N = 6  # 6 x 6 rooms


def grid_plan(n=N, room=20, wall=2, door=4):
    """n x n square rooms, each joined to its 4-neighbours by a door."""
    size = n * room + (n + 1) * wall
    free = np.zeros((size, size), bool)
    for i in range(n):
        for j in range(n):
            r0, c0 = wall + i * (room + wall), wall + j * (room + wall)
            free[r0:r0 + room, c0:c0 + room] = True
            mid = room // 2 - door // 2
            if j + 1 < n:
                free[r0 + mid:r0 + mid + door, c0 + room:c0 + room + wall] = True
            if i + 1 < n:
                free[r0 + room:r0 + room + wall, c0 + mid:c0 + mid + door] = True
    return free


@pytest.fixture(scope="module")
def layers():
    plan = io.floorplan_from_array(grid_plan(), transform=Affine(0.1, 0, 500000, 0, -0.1, 5700000),
                                   crs=CRS)
    out = rooms_job(plan).layers
    assert len(out["rooms"]) == N * N and len(out["adjacency"]) == 2 * N * (N - 1)
    return out


def cell_of(rooms):
    """(row, col) of every room of the grid plan, from its centroid."""
    c = rooms.geometry.centroid
    x0, y1 = 500000, 5700000
    return (np.floor((y1 - c.y) / 2.2).astype(int).to_numpy(),
            np.floor((c.x - x0) / 2.2).astype(int).to_numpy())


def events_in(rooms, per_room, rng):
    pts = []
    for g, k in zip(rooms.geometry, per_room):
        x0, y0, x1, y1 = g.bounds
        while k:
            p = Point(rng.uniform(x0, x1), rng.uniform(y0, y1))
            if g.contains(p):
                pts.append(p)
                k -= 1
    return gpd.GeoDataFrame({"weight": np.ones(len(pts))}, geometry=pts, crs=rooms.crs)


# ------------------------------------------------------------------ weights


def test_doors_weights_are_the_grid_graph_and_inputs_untouched(layers):
    rooms = layers["rooms"].copy()
    adj = layers["adjacency"].copy()
    w = stats.room_weights(layers)
    r, c = cell_of(layers["rooms"])
    where = {(a, b): rid for a, b, rid in zip(r, c, layers["rooms"]["room_id"])}
    for (a, b), rid in where.items():
        expect = {where[(a + da, b + db)] for da, db in ((1, 0), (-1, 0), (0, 1), (0, -1))
                  if (a + da, b + db) in where}
        assert set(w.neighbors[rid]) == expect
        assert w.weights[rid] == pytest.approx([1 / len(expect)] * len(expect))
    assert w.transform == "R" and list(w.id_order) == list(layers["rooms"]["room_id"])
    pd.testing.assert_frame_equal(rooms, layers["rooms"])
    pd.testing.assert_frame_equal(adj, layers["adjacency"])


def test_walls_weights_match_doors_on_the_grid_and_knn(layers):
    doors = stats.room_weights(layers, transform="b")
    walls = stats.room_weights(layers["rooms"], method="walls", distance=0.25, transform="b")  # walls 0.2, corners 0.28
    assert {k: sorted(v) for k, v in walls.neighbors.items()} == \
           {k: sorted(v) for k, v in doors.neighbors.items()}
    assert set(walls.weights[1]) == {1.0}
    knn = stats.room_weights(layers["rooms"], method="knn", k=3)
    assert all(len(v) == 3 for v in knn.neighbors.values())
    assert stats.parse_weights("knn:3") == {"method": "knn", "k": 3}


def test_islands_warned_and_defined():
    rooms = gpd.GeoDataFrame({"room_id": [1, 2, 3, 4, 5]},
                             geometry=[box(i, 0, i + 0.9, 1) for i in range(5)], crs=CRS)
    adj = pd.DataFrame({"room_a": [1, 2, 3], "room_b": [2, 3, 4]})
    with pytest.warns(stats.IslandWarning, match=r"1 room\(s\) have no neighbour.*islands: 5"):
        w = stats.room_weights(rooms, adjacency=adj, min_neighbours=1)  # plain path 1-2-3-4
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gi = stats.local_gi([1, 5, 9, 2, 100], w, permutations=99)
        lisa = stats.local_moran([1, 5, 9, 2, 100], w, permutations=99)
        glob = stats.global_autocorrelation([1, 5, 9, 2, 100], w, permutations=99)
    assert (gi.z[4], gi.p[4], gi.bin[4], gi.island[4]) == (0.0, 1.0, 0, True)
    assert (lisa.I[4], lisa.cluster[4], lisa.quadrant[4]) == (0.0, "island", "island")
    assert np.isfinite(gi.z).all() and np.isfinite(lisa.I).all()
    assert glob.n == 4  # the island is left out
    # the other four rooms are the path 1-2-3-4 (row-standardised): the textbook formulas
    book = textbook(np.array([1, 5, 9, 2.0]), _path_matrix(4, row_standardised=True))
    assert (glob.moran_i, glob.geary_c) == pytest.approx((book["moran_i"], book["geary_c"]))
    assert (glob.moran_z, glob.geary_z) == pytest.approx((book["moran_z"], book["geary_z"]))
    np.testing.assert_allclose(lisa.I[:4], book["local_i"])
    np.testing.assert_allclose(gi.z[:4], textbook(np.array([1, 5, 9, 2.0]), _path_matrix(4))["gi_z"])


# ------------------------------------------------------------------ textbook formulas


def _path_matrix(n, row_standardised=False):
    """Dense weights of the path 1-2-...-n (binary, or each row divided by its sum)."""
    w = np.zeros((n, n))
    i = np.arange(n - 1)
    w[i, i + 1] = w[i + 1, i] = 1.0
    return w / w.sum(axis=1, keepdims=True) if row_standardised else w


def textbook(x, w):
    """Gi*, local and global Moran's I and Geary's C from their formulas, in plain numpy.

    ``w`` is a dense (n, n) weight matrix with a zero diagonal.  Written from the
    papers, independently of esda:

    * Gi* (Getis & Ord 1992, doi:10.1111/j.1538-4632.1992.tb00261.x; Ord & Getis 1995,
      doi:10.1111/j.1538-4632.1995.tb00912.x), binary weights with the room itself
      included: G*_i = sum_j w_ij x_j / sum_j x_j, and
      z_i = (sum_j w_ij x_j - xbar W_i) / (s sqrt((n S_i - W_i^2) / (n - 1))) with
      W_i = sum_j w_ij, S_i = sum_j w_ij^2, s^2 = sum x^2 / n - xbar^2.
    * Local Moran (Anselin 1995, doi:10.1111/j.1538-4632.1995.tb00338.x) with the
      variance taken over n - 1 (as GeoDa and esda do): I_i = (n - 1) d_i sum_j w_ij d_j
      / sum_k d_k^2, d = x - xbar.
    * Moran's I = n / S0 * sum_ij w_ij d_i d_j / sum d^2 and Geary's C = (n - 1) / (2 S0)
      * sum_ij w_ij (x_i - x_j)^2 / sum d^2, with their variances under normality
      (Cliff & Ord 1981): Var(I) = (n^2 S1 - n S2 + 3 S0^2) / ((n^2 - 1) S0^2) - E(I)^2,
      E(I) = -1 / (n - 1); Var(C) = ((2 S1 + S2)(n - 1) - 4 S0^2) / (2 (n + 1) S0^2).
    """
    n = len(x)
    d = x - x.mean()
    s0 = w.sum()
    s1 = 0.5 * ((w + w.T) ** 2).sum()
    s2 = ((w.sum(axis=1) + w.sum(axis=0)) ** 2).sum()
    out = {}
    ws = (w > 0) + np.eye(n)  # binary, the room itself included
    wi, si = ws.sum(axis=1), (ws ** 2).sum(axis=1)
    s = np.sqrt((x ** 2).mean() - x.mean() ** 2)
    out["gi"] = ws @ x / x.sum()
    out["gi_z"] = (ws @ x - x.mean() * wi) / (s * np.sqrt((n * si - wi ** 2) / (n - 1)))
    out["local_i"] = (n - 1) * d * (w @ d) / (d ** 2).sum()
    out["moran_i"] = n / s0 * (d @ w @ d) / (d ** 2).sum()
    ei = -1.0 / (n - 1)
    var_i = (n ** 2 * s1 - n * s2 + 3 * s0 ** 2) / ((n ** 2 - 1) * s0 ** 2) - ei ** 2
    out["moran_z"] = (out["moran_i"] - ei) / np.sqrt(var_i)
    out["geary_c"] = (n - 1) / (2 * s0) * (w * (x[:, None] - x[None, :]) ** 2).sum() / (d ** 2).sum()
    var_c = ((2 * s1 + s2) * (n - 1) - 4 * s0 ** 2) / (2 * (n + 1) * s0 ** 2)
    out["geary_z"] = (out["geary_c"] - 1.0) / np.sqrt(var_c)
    return out


@pytest.mark.parametrize("transform", ["b", "r"])
def test_statistics_equal_the_textbook_formulas_by_hand(transform):
    """Four rooms on a path 1-2-3-4 with values x = 1, 3, 5, 7 (xbar = 4, d = -3, -1, 1, 3,
    sum d^2 = 20, s^2 = 84/4 - 16 = 5).

    Gi* (binary, self included): local sums 1+3 = 4, 1+3+5 = 9, 3+5+7 = 15, 5+7 = 12 of
    16, so G* = 4/16, 9/16, 15/16, 12/16.  W_i = S_i = 2, 3, 3, 2, hence
    z_1 = (4 - 4*2) / (sqrt5 sqrt((4*2 - 4)/3)) = -4 / sqrt(20/3) = -1.5492,
    z_2 = (9 - 12) / (sqrt5 * 1) = -1.3416, z_3 = +1.3416, z_4 = +1.5492.

    Binary weights: S0 = 6, S1 = 12, S2 = 2^2 + 4^2 + 4^2 + 2^2 = 40.  Lags of d: -1, -2, 2, 1;
    local I_i = 3 d_i lag_i / 20 = 0.45, 0.3, 0.3, 0.45.  sum_ij w d_i d_j = 2 (3 - 1 + 3) = 10:
    I = 4/6 * 10/20 = 1/3; Var(I) = (16*12 - 4*40 + 3*36) / (15*36) - 1/9 = 4/27, so
    z = (1/3 + 1/3) / sqrt(4/27) = sqrt3.  Geary: sum w (x_i - x_j)^2 = 2 * 12 = 24,
    C = 3/12 * 24/20 = 0.3; Var(C) = (64*3 - 144) / 360 = 2/15, z = -0.7 / sqrt(2/15) = -1.9170.

    Row-standardised: S0 = 4, S1 = 2.25 + 1 + 2.25 = 5.5, column sums 0.5, 1.5, 1.5, 0.5 so
    S2 = 1.5^2 + 2.5^2 + 2.5^2 + 1.5^2 = 17.  Lags: -1, -1, 1, 1; local I = 0.45, 0.15, 0.15,
    0.45.  sum w d_i d_j = 3 + 1 + 1 + 3 = 8: I = 8/20 = 0.4; Var(I) = 68/240 - 1/9,
    z = 1.7671.  Geary: sum w (x_i - x_j)^2 = 16, C = 3/8 * 16/20 = 0.3; Var(C) =
    ((11 + 17) * 3 - 64) / 160 = 0.125, z = -0.7 / sqrt(0.125) = -1.9799.
    """
    x = np.array([1, 3, 5, 7.0])
    hand = {
        "b": dict(local_i=[0.45, 0.3, 0.3, 0.45], moran_i=1 / 3, moran_z=math.sqrt(3),
                  geary_c=0.3, geary_z=-0.7 / math.sqrt(2 / 15)),
        "r": dict(local_i=[0.45, 0.15, 0.15, 0.45], moran_i=0.4,
                  moran_z=(0.4 + 1 / 3) / math.sqrt(68 / 240 - 1 / 9),
                  geary_c=0.3, geary_z=-0.7 / math.sqrt(0.125)),
    }[transform]
    gi_hand = [-4 / math.sqrt(20 / 3), -3 / math.sqrt(5), 3 / math.sqrt(5), 4 / math.sqrt(20 / 3)]
    book = textbook(x, _path_matrix(4, row_standardised=transform == "r"))
    for key, value in hand.items():  # the formulas reproduce the hand computation
        np.testing.assert_allclose(book[key], value, err_msg=key)
    np.testing.assert_allclose(book["gi_z"], gi_hand)
    np.testing.assert_allclose(book["gi"], [4 / 16, 9 / 16, 15 / 16, 12 / 16])

    rooms = gpd.GeoDataFrame({"room_id": [1, 2, 3, 4]},
                             geometry=[box(i, 0, i + 0.9, 1) for i in range(4)], crs=CRS)
    adj = pd.DataFrame({"room_a": [1, 2, 3], "room_b": [2, 3, 4]})
    w = stats.room_weights(rooms, adjacency=adj, transform=transform, min_neighbours=1)
    gi = stats.local_gi(x, w, permutations=0, p_values="normal")
    lisa = stats.local_moran(x, w, permutations=9)
    glob = stats.global_autocorrelation(x, w, permutations=0)
    np.testing.assert_allclose(gi.z, gi_hand)
    np.testing.assert_allclose(gi.g, book["gi"])
    np.testing.assert_allclose(gi.p_norm, [math.erfc(abs(z) / math.sqrt(2)) for z in gi_hand])
    np.testing.assert_allclose(lisa.I, hand["local_i"])
    assert lisa.quadrant.tolist() == ["LL", "LL", "HH", "HH"]
    assert (glob.moran_i, glob.moran_z, glob.geary_c, glob.geary_z) == pytest.approx(
        (hand["moran_i"], hand["moran_z"], hand["geary_c"], hand["geary_z"]))
    assert glob.moran_ei == pytest.approx(-1 / 3) and glob.geary_ec == 1.0


# ------------------------------------------------------------------ values


def test_values_counts_weights_area_outside_and_reprojection(layers):
    rooms = layers["rooms"]
    rng = np.random.default_rng(3)
    per = np.arange(len(rooms)) % 4
    ev = events_in(rooms, per, rng)
    ev["weight"] = 2.0
    ev = pd.concat([ev, gpd.GeoDataFrame({"weight": [1.0]}, geometry=[Point(0, 0)], crs=rooms.crs)],
                   ignore_index=True)
    ev4326 = ev.to_crs(4326)
    with pytest.warns(stats.StatsWarning) as rec:
        v = stats.room_values(layers, ev4326, weight="weight", per_area=True)
    msgs = " | ".join(str(r.message) for r in rec)
    assert "reprojected from EPSG:4326 to the rooms' CRS (EPSG:25832)" in msgs
    assert "1 of" in msgs and "outside every room" in msgs
    np.testing.assert_allclose(v.counts, 2.0 * per)
    np.testing.assert_allclose(v.values, 2.0 * per / rooms.area.to_numpy())
    assert v.outside.tolist() == [len(ev) - 1] and v.n_inside == per.sum()
    assert not v.values.flags.writeable
    f = stats.room_values(rooms, field="area")
    np.testing.assert_allclose(f.values, rooms["area"])


@pytest.mark.parametrize("make, exc, match", [
    (lambda r: pd.DataFrame({"x": [1.0]}), FormatError, "no geometry"),
    (lambda r: gpd.GeoDataFrame({"a": []}, geometry=[], crs=CRS), ArgumentError, "empty"),
    (lambda r: gpd.GeoDataFrame({"a": [1]}, geometry=[None], crs=CRS), FormatError,
     "none of the 1 events has a geometry"),
    (lambda r: gpd.GeoDataFrame(geometry=[box(0, 0, 1, 1)], crs=CRS), FormatError, "must be points"),
])
def test_bad_events(layers, make, exc, match):
    with pytest.raises(exc, match=match):
        stats.room_values(layers, make(layers["rooms"]))


def test_read_room_layers_and_events_from_files(layers, tmp_path):
    gpkg = io.write_layers(tmp_path / "rooms.gpkg", layers)[0]
    got = stats.read_room_layers(gpkg)
    assert got["source"] == str(gpkg) and len(got["rooms"]) == N * N
    assert len(got["adjacency"]) == len(layers["adjacency"]) and len(got["doors"]) == len(layers["doors"])
    io.write_layers(tmp_path / "shp", layers)
    got = stats.read_room_layers(tmp_path / "shp")
    assert len(got["rooms"]) == N * N and len(got["adjacency"]) == len(layers["adjacency"])
    with pytest.raises(InputFileError, match=r"room layer .*nope.gpkg does not exist; make it with "
                                             r"'indoortopo rooms PLAN -o ROOMS.gpkg'"):
        stats.read_room_layers(tmp_path / "nope.gpkg")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputFileError, match="no rooms.shp in the folder"):
        stats.read_room_layers(tmp_path / "empty")
    (tmp_path / "bad.gpkg").write_bytes(b"not a GeoPackage")
    with pytest.raises(FormatError, match=r"cannot read the room layer .*bad.gpkg: "):
        stats.read_room_layers(tmp_path / "bad.gpkg")
    two = io.write_layers(tmp_path / "two.gpkg", {"a": layers["rooms"], "b": layers["rooms"]})[0]
    with pytest.raises(ArgumentError, match=r"has the layers a, b; choose the room layer "
                                            r"\(layer=\.\.\. / --rooms-layer\)"):
        stats.read_room_layers(two)
    with pytest.raises(ArgumentError, match="has no layer 'hall'; its layers are a, b"):
        stats.read_room_layers(two, layer="hall")
    assert len(stats.read_room_layers(two, layer="b")["rooms"]) == N * N
    # events: a polygon layer is read as it is and refused when counted
    polygons = stats.read_events(gpkg, layer="rooms")
    with pytest.raises(FormatError, match="events must be points, got Polygon"):
        stats.room_values(layers, polygons)
    with pytest.raises(ArgumentError, match=r"has the layers .*; choose the events layer"):
        stats.read_events(gpkg)
    with pytest.raises(InputFileError, match=r"events file .*nope.gpkg does not exist"):
        stats.read_events(tmp_path / "nope.gpkg")
    with pytest.raises(FormatError, match=r"cannot read events .*bad.gpkg: "):
        stats.read_events(tmp_path / "bad.gpkg")


def test_bad_fields_and_rooms(layers):
    rooms = layers["rooms"].assign(name="x", partly=np.r_[np.nan, np.ones(len(layers["rooms"]) - 1)])
    with pytest.raises(ArgumentError, match="no field 'nope'"):
        stats.room_values(rooms, field="nope")
    with pytest.raises(FormatError, match="must be numeric"):
        stats.room_values(rooms, field="name")
    with pytest.raises(FormatError, match="NULL/NaN"):
        stats.room_values(rooms, field="partly")
    with pytest.raises(ArgumentError, match="at least 3 rooms"):
        stats.room_weights(rooms.iloc[:2], method="knn", k=1)
    with pytest.raises(ArgumentError, match="indoortopo rooms PLAN -o ROOMS.gpkg"):
        stats.room_weights(rooms)  # doors without adjacency


# ------------------------------------------------------------------ against esda


@pytest.mark.parametrize("transform", ["r", "b"])
def test_statistics_equal_esda_on_the_same_weights(layers, transform):
    w = stats.room_weights(layers, transform=transform)
    y = np.random.default_rng(1).gamma(2.0, 3.0, len(layers["rooms"]))
    gi = stats.local_gi(y, w, permutations=99, seed=4)
    lisa = stats.local_moran(y, w, permutations=99, seed=4)
    glob = stats.global_autocorrelation(y, w, permutations=99, seed=4)
    wb = stats.room_weights(layers, transform="b")
    g = _pysal.G_Local(y, wb, transform="B", star=True, permutations=0)
    np.testing.assert_allclose(gi.z, g.Zs)
    np.testing.assert_allclose(gi.p_norm, 2 * g.p_norm)
    lm = esda.Moran_Local(y, stats.room_weights(layers, transform=transform),
                          transformation=transform, permutations=0)
    np.testing.assert_allclose(lisa.I, lm.Is)
    assert lisa.quadrant.tolist() == [autocorrelation._QUADRANTS[q] for q in lm.q]
    m = esda.Moran(y, stats.room_weights(layers, transform=transform), transformation=transform,
                   permutations=0)
    c = esda.Geary(y, stats.room_weights(layers, transform=transform), transformation=transform,
                   permutations=0)
    assert (glob.moran_i, glob.moran_z, glob.moran_p_norm) == pytest.approx((m.I, m.z_norm, m.p_norm))
    assert (glob.geary_c, glob.geary_z) == pytest.approx((c.C, c.z_norm))
    assert glob.geary_p_norm == pytest.approx(2 * c.p_norm)
    # and independently of esda: the formulas on the 6 x 6 grid graph (rook neighbours)
    r, col = cell_of(layers["rooms"])
    grid = np.abs(r[:, None] - r[None, :]) + np.abs(col[:, None] - col[None, :]) == 1
    dense = grid / grid.sum(axis=1, keepdims=True) if transform == "r" else grid * 1.0
    book = textbook(y, dense)
    np.testing.assert_allclose(gi.z, book["gi_z"])
    np.testing.assert_allclose(lisa.I, book["local_i"])
    assert (glob.moran_i, glob.moran_z, glob.geary_c, glob.geary_z) == pytest.approx(
        (book["moran_i"], book["moran_z"], book["geary_c"], book["geary_z"]))
    again = stats.local_gi(y, w, permutations=99, seed=4)
    np.testing.assert_array_equal(again.p_sim, gi.p_sim)  # seeded


def test_permutation_p_values_agree_with_esda_and_exact(layers):
    """Same conditional randomisation as esda (its numba code: p agrees within MC error)."""
    w = stats.room_weights(layers, transform="b")
    y = np.random.default_rng(2).gamma(2.0, 3.0, len(layers["rooms"]))
    gi = stats.local_gi(y, w, permutations=9999, seed=1)
    # exact conditional p of room 1 (2 neighbours): all pairs of the other 35 rooms
    first = 0
    nb = [list(w.id_order).index(j) for j in w.neighbors[w.id_order[first]]]
    others = np.delete(y, first)
    i, j = np.triu_indices(len(others), 1)
    sums = others[i] + others[j]
    obs = y[nb].sum()
    exact = (min((sums >= obs).sum(), (sums <= obs).sum()) + 1) / (len(sums) + 1)
    assert gi.p_sim[first] == pytest.approx(exact, abs=0.015)


@pytest.mark.slow
def test_permutation_p_values_agree_with_esda_crand(layers):
    """esda's own (numba) permutations: compiled per process, hence slow."""
    w = stats.room_weights(layers, transform="b")
    y = np.random.default_rng(2).gamma(2.0, 3.0, len(layers["rooms"]))
    gi = stats.local_gi(y, w, permutations=9999, seed=1)
    with _pysal._quiet_libpysal():
        g = _pysal.G_Local(y, stats.room_weights(layers, transform="b"), transform="B", star=True,
                          permutations=9999, seed=1, n_jobs=1, keep_simulations=False)
    np.testing.assert_allclose(gi.p_sim, g.p_sim, atol=0.02)


def test_fdr_cutoff_by_hand_and_resolution_warning(layers):
    # BH at 0.05, m = 5: sorted 0.001 0.015 0.025 0.04 0.9 against 0.01 0.02 0.03 0.04 0.05:
    # p_(4) = 0.04 <= 0.04 is the last one below its threshold
    assert stats.fdr_cutoff([0.04, 0.001, 0.025, 0.9, 0.015], 0.05) == 0.04
    # m = 3: 0.04 misses 0.05 * 2/3 (bin 2) but passes 0.10 * 2/3 (bin 1)
    assert stats.gi_bins([2, 2, 2], [0.001, 0.04, 0.2], fdr=True).tolist() == [3, 1, 0]
    assert stats.gi_bins([2, 2, 2], [0.001, 0.04, 0.2]).tolist() == [3, 2, 0]
    y, w = np.arange(N * N, dtype=float), stats.room_weights(layers)
    # 36 rooms: 2 / (P + 1) <= 0.05 / 36 needs P >= 1439; the 99 % class P >= 7199
    assert stats.permutations_needed(36, 0.05) == 1439
    with pytest.raises(ArgumentError, match="use at least 1439 permutations"):
        stats.local_gi(y, w, fdr=True, p_values="permutation", permutations=999)
    with pytest.warns(stats.StatsWarning, match="99 % level.*at least 7199 permutations"):
        stats.local_gi(y, w, fdr=True, p_values="permutation", permutations=1439)
    assert stats.local_gi(y, w, fdr=True, p_values="permutation").permutations == 7999
    assert stats.local_gi(y, w, fdr=True).permutations == 999  # normal p-values: no need
    with pytest.warns(stats.StatsWarning, match="LISA.*at least 1439 permutations"):
        stats.local_moran(y, w, fdr=True, permutations=999)
    assert stats.local_moran(y, w, fdr=True).permutations == 1999


# ------------------------------------------------------------------ correctness on plans


def test_planted_cluster_is_the_only_hot_spot(layers):
    rooms = layers["rooms"]
    r, c = cell_of(rooms)
    center = (r == 2) & (c == 3)
    cluster = center | ((abs(r - 2) + abs(c - 3)) == 1)
    rng = np.random.default_rng(7)
    per = rng.poisson(3, len(rooms))
    per[cluster] += 25
    res = stats.hotspots(layers, events_in(rooms, per, rng), permutations=9999, seed=0, fdr=True)
    ids = rooms["room_id"].to_numpy()
    hot = set(res.gi.hot().tolist())
    assert int(ids[center][0]) in hot
    assert hot <= set(ids[cluster].tolist())
    assert res.global_stats.moran_i > 0 and res.global_stats.moran_p < 0.05
    assert set(res.layer.loc[res.layer["lisa_cl"] == "HH", "room_id"]) <= set(ids[cluster].tolist())


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_uniform_events_nothing_significant_after_fdr(layers, seed):
    rooms = layers["rooms"]
    rng = np.random.default_rng(100 + seed)
    x0, y0, x1, y1 = rooms.total_bounds
    pts = gpd.GeoDataFrame(geometry=[Point(x, y) for x, y in
                                     zip(rng.uniform(x0, x1, 1500), rng.uniform(y0, y1, 1500))],
                           crs=CRS)
    with pytest.warns(stats.StatsWarning, match="outside every room"):
        res = stats.hotspots(layers, pts, seed=seed, fdr=True, p_values="permutation")
    assert res.parameters["permutations"] == 7999  # enough for the 99 % class of 36 rooms
    assert (np.abs(res.gi.bin) < 2).all()
    assert not res.lisa.significant.any()


def test_normal_p_values_with_fdr_keep_their_false_discovery_rate(layers):
    """Under no pattern (multinomial counts) BH at 5 % flags any room in about 5 % of floors."""
    w = stats.room_weights(layers)
    rng = np.random.default_rng(11)
    trials = 400
    flagged = sum(bool((np.abs(stats.local_gi(rng.multinomial(1300, np.full(N * N, 1 / (N * N))),
                                              w, permutations=0, fdr=True).bin) >= 2).any())
                  for _ in range(trials))
    # binomial(400, 0.05): mean 20, sd 4.4; a p-value off by a factor of 2 would give ~40
    assert flagged <= 33, flagged


def test_checkerboard_moran_negative_and_significant(layers):
    rooms = layers["rooms"]
    r, c = cell_of(rooms)
    rooms = rooms.assign(checker=((r + c) % 2) * 10.0 + 1.0)
    w = stats.room_weights({"rooms": rooms, "adjacency": layers["adjacency"]})
    g = stats.global_autocorrelation(stats.room_values(rooms, field="checker"), w, seed=0)
    assert g.moran_i == pytest.approx(-1.0)
    assert g.moran_p_norm < 0.001 and g.moran_p_sim <= 0.002
    assert g.geary_c > 1 and "checkerboard" in g.interpretation()[0]


def test_result_objects_are_frozen(layers):
    y = np.arange(N * N, dtype=float)
    gi = stats.local_gi(y, stats.room_weights(layers), permutations=9)
    with pytest.raises(AttributeError):
        gi.z = None
    with pytest.raises(ValueError):
        gi.z[0] = 1.0


# ------------------------------------------------------------------ grid, outputs, CLI


def test_grid_comparison(layers):
    rooms = layers["rooms"]
    rng = np.random.default_rng(5)
    per = np.zeros(len(rooms), int)
    per[0] = 200
    gh = stats.grid_hotspots(rooms, events_in(rooms, per, rng), 1.1, permutations=99)
    assert gh.layer["n_events"].sum() == 200
    assert len(gh.layer) == gh.shape[0] * gh.shape[1] == 144
    assert gh.layer.loc[gh.layer["gi_bin"] >= 2, "n_events"].sum() > 0


@pytest.fixture(scope="module")
def files(layers, tmp_path_factory):
    d = tmp_path_factory.mktemp("hot")
    io.write_layers(d / "rooms.gpkg", layers)
    io.write_layers(d / "rooms_only.gpkg", {"rooms": layers["rooms"]})
    rooms = layers["rooms"]
    r, c = cell_of(rooms)
    per = np.where((abs(r - 2) + abs(c - 3)) <= 1, 30, 3)
    ev = events_in(rooms, per, np.random.default_rng(9)).to_crs(4326)
    ev.to_file(d / "events.gpkg", driver="GPKG")
    return d


def test_cli_hotspots_outputs(files, tmp_path, capsys):
    out = tmp_path / "hot.gpkg"
    rc = cli.main(["hotspots", str(files / "rooms.gpkg"), "--events", str(files / "events.gpkg"),
                   "--fdr", "--permutations", "1999", "-o", str(out), "--report",
                   str(tmp_path / "r.html"), "--grid", "2", "--maps", str(tmp_path / "m.pdf"), "-q"])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    assert "reprojected from EPSG:4326" in captured.err
    hot = gpd.read_file(out, layer="hotspots")
    assert {"gi_z", "gi_p", "gi_bin", "lisa_cl", "lisa_q", "value", "n_events"} <= set(hot.columns)
    assert all(len(c) <= 10 for c in hot.columns)
    assert len(gpd.read_file(out, layer="grid")) > 0
    table = pd.read_csv(tmp_path / "hot_global.csv")
    assert table["statistic"].tolist() == ["Moran's I", "Geary's C"]
    meta = json.loads((tmp_path / "hot_global.json").read_text())
    assert meta["hot_spots"] and meta["provenance"]["events"] == hot["n_events"].sum()
    assert (tmp_path / "m.pdf").read_bytes()[:4] == b"%PDF"
    assert "<img" in (tmp_path / "r.html").read_text()
    shp = tmp_path / "shp" / "hot.shp"
    shp.parent.mkdir()
    assert cli.main(["hotspots", str(files / "rooms.gpkg"), "--field", "area", "--weights",
                     "knn:4", "-o", str(shp), "-q"]) == 0
    assert len(gpd.read_file(tmp_path / "shp" / "hot_hotspots.shp")) == N * N


def test_cli_bad_input_leaves_nothing(files, tmp_path, capsys):
    out = tmp_path / "hot.gpkg"
    rc = cli.main(["hotspots", str(files / "rooms_only.gpkg"), "--field", "area", "-o", str(out), "-q"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "no 'adjacency' layer" in err and "indoortopo rooms PLAN -o ROOMS.gpkg" in err
    rc = cli.main(["hotspots", str(files / "rooms.gpkg"), "--field", "nope", "-o", str(out),
                   "--report", str(tmp_path / "r.html"), "-q"])
    assert rc == 2 and "no field 'nope'" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_gi_of_a_room_whose_neighbourhood_is_every_room_is_defined():
    from libpysal.weights import W
    # a star: room 0 opens onto every other room, so its Gi* neighbourhood is the whole floor
    w = W({0: [1, 2, 3, 4], 1: [0, 2], 2: [0, 1], 3: [0, 4], 4: [0, 3]}, silence_warnings=True)
    gi = stats.local_gi([9.0, 1.0, 1.0, 2.0, 3.0], w, permutations=99, seed=0)
    assert np.isfinite(gi.z).all() and np.isfinite(gi.p).all()
    assert gi.z[0] == 0.0 and gi.p[0] == 1.0 and gi.bin[0] == 0
    assert (gi.z[1:] != 0).any()
